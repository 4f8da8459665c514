"""The layers import downward only (docs/architecture.md): every import of every module, including those inside
functions and under ``TYPE_CHECKING``, goes to its own layer or one below, never to a peer beside it."""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("pushr", "pushing_mechanics", "experiments", "hardware_io", "paper_figures")

# Lowest first.  A module belongs to the longest prefix listed.  Same-numbered groups are peers: neither imports
# the other (pushr.sim and the robots' hardware_io are the two worlds a controller runs in).
LAYERS: tuple[tuple[int, str, tuple[str, ...]], ...] = (
    (0, "plumbing", ("pushr.util",)),
    (1, "mechanics", ("pushing_mechanics",)),
    (2, "models", ("pushr.models",)),
    (3, "search", ("pushr.search",)),
    (4, "assignment and planning", ("pushr.assignment", "pushr.planning")),
    (5, "control", ("pushr.control",)),
    (6, "simulation", ("pushr.sim",)),
    (
        6,
        "robots",
        (
            "hardware_io.vesc",
            "hardware_io.mocap",
            "hardware_io.messages",
            "hardware_io.onboard",
            "hardware_io.node",
            "hardware_io",
        ),
    ),
    (7, "trial and metrics", ("pushr.trial", "pushr.metrics", "hardware_io.lab")),
    (8, "experiments", ("experiments",)),
    (9, "pictures", ("pushr.viz", "paper_figures")),
    (10, "public API", ("pushr.api",)),
    (11, "command line", ("pushr.cli", "pushr.__main__")),
)
# Narrower than the layers: the simulator knows controllers only by their interface.
ONLY = {"pushr.sim": ("pushr.control.base",)}
# The package ``pushr`` itself is two things: its version, which any layer may read (importing ``pushr`` is
# plumbing), and the lazy re-export of the public API (its own imports are the API's: ``pushr.api`` and below).
CHECKED_AS = {"pushr": "pushr.api"}


def _module_name(path: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    is_package = parts[-1] == "__init__"
    return ".".join(parts[:-1] if is_package else parts), is_package


def _group(module: str) -> tuple[int, str] | None:
    if module == "pushr":  # the package itself holds only its version
        return (0, "plumbing")
    best: tuple[int, int, str] | None = None
    for level, name, prefixes in LAYERS:
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and (best is None or len(prefix) > best[0]):
                best = (len(prefix), level, name)
    return None if best is None else (best[1], best[2])


def _imports(path: Path, name: tuple[str, bool] | None = None) -> list[tuple[int, str]]:
    """(line, module imported) of every import of a package of this repo in ``path`` (``name``: the module's name
    and whether it is a package; default from its place in the repo)."""
    module, is_package = name or _module_name(path)
    parts = module.split(".")
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = parts if is_package else parts[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            # "from pkg import mod" imports pkg.mod when it is a module
            for alias in node.names:
                full = f"{target}.{alias.name}"
                sub = REPO / Path(*full.split("."))
                found.append((node.lineno, full if sub.with_suffix(".py").exists() or sub.is_dir() else target))
        elif isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name) for alias in node.names)
    return sorted({(line, name) for line, name in found if name.split(".")[0] in PACKAGES})


def _file_violations(path: Path, module: str, is_package: bool, shown: str) -> list[str]:
    mine = _group(module)
    assert mine is not None, f"{module} is in no layer: add it to LAYERS (and docs/architecture.md)"
    out = []
    for line, target in _imports(path, (module, is_package)):
        theirs = _group(target)
        assert theirs is not None, f"{module} imports {target}, which is in no layer"
        where = f"{shown}:{line}: {module} ({mine[1]}) imports {target} ({theirs[1]})"
        if theirs[0] > mine[0] or (theirs[0] == mine[0] and theirs[1] != mine[1]):
            out.append(where)
        for scope, allowed in ONLY.items():
            inside = module == scope or module.startswith(scope + ".")
            if (
                inside
                and theirs[0] == mine[0] - 1
                and not any(target == a or target.startswith(a + ".") for a in allowed)
            ):
                out.append(where + f" (only {', '.join(allowed)} of that layer)")
    return out


def _violations() -> list[str]:
    out = []
    for package in PACKAGES:
        for path in sorted((REPO / package).rglob("*.py")):
            module, is_package = _module_name(path)
            out += _file_violations(path, CHECKED_AS.get(module, module), is_package, str(path.relative_to(REPO)))
    return out


def test_no_module_imports_a_layer_above_it_or_beside_it() -> None:
    assert _violations() == []


def test_the_walker_catches_upward_and_sideways_imports_even_inside_functions(tmp_path: Path) -> None:
    """The checker itself, on a probe module placed (by name) in the simulator."""
    probe = tmp_path / "probe.py"
    probe.write_text(
        "from pushr.control.base import Controller\n"  # allowed: the controllers' interface
        "from pushr.models.car import CarParams\n"  # allowed: below
        "from ..metrics import trial\n"  # up, relative
        "def f():\n"
        "    from pushr.trial.run import run_trial\n"  # up, inside a function
        "    import hardware_io.node\n"  # beside
        "    from pushr.control.factory import make_controller\n"  # below, but not the interface
    )
    found = _file_violations(probe, "pushr.sim.probe", False, "probe.py")
    assert found == [
        "probe.py:3: pushr.sim.probe (simulation) imports pushr.metrics.trial (trial and metrics)",
        "probe.py:5: pushr.sim.probe (simulation) imports pushr.trial.run (trial and metrics)",
        "probe.py:6: pushr.sim.probe (simulation) imports hardware_io.node (robots)",
        "probe.py:7: pushr.sim.probe (simulation) imports pushr.control.factory (control)"
        " (only pushr.control.base of that layer)",
    ]


def test_the_package_may_import_the_api_and_nothing_above_it(tmp_path: Path) -> None:
    """``pushr/__init__.py`` re-exports the API (checked as the API's imports); the CLI is still above it."""
    probe = tmp_path / "probe.py"
    probe.write_text("from pushr.api import run_trial\nfrom pushr.cli.main import main\n")
    found = _file_violations(probe, CHECKED_AS["pushr"], True, "probe.py")
    assert found == ["probe.py:2: pushr.api (public API) imports pushr.cli.main (command line)"]
    assert _group("pushr") == (0, "plumbing")  # what others import of it: its version


def test_pushing_mechanics_imports_nothing_of_pushr() -> None:
    for path in sorted((REPO / "pushing_mechanics").rglob("*.py")):
        assert [t for _, t in _imports(path) if not t.startswith("pushing_mechanics")] == [], path
