"""What a user gets from ``pip install .`` (not editable): the CLI run from a directory outside the checkout.

Tests that import ``pushr`` from the checkout cannot see a data file the wheel does not carry (the checkout's
``experiments/`` shadows the installed package).  Here the project is built into a wheel, the wheel is
unpacked into a temporary ``site`` folder, and the CLI runs as ``python -m pushr`` from another temporary
folder with only that ``site`` folder on the path (the third-party dependencies come from this interpreter's
environment), so every file a command looks up must come from the wheel.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pushr", "pushing_mechanics", "experiments", "hardware_io", "paper_figures")


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The project's wheel, built from the checkout and unpacked (what ``pip install .`` puts in site-packages)."""
    wheels = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q", "-w", str(wheels)],
        check=True,
        capture_output=True,
        timeout=600,
    )
    (wheel,) = wheels.glob("pushr-*.whl")
    site = tmp_path_factory.mktemp("site")
    with zipfile.ZipFile(wheel) as archive:
        archive.extractall(site)
    return site


def _pushr(site: Path, cwd: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(PYTHONPATH=str(site), MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run(
        [sys.executable, "-m", "pushr", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )


def test_the_wheel_carries_every_tracked_package_file(installed: Path) -> None:
    tracked = subprocess.run(
        ["git", "ls-files", *PACKAGES], cwd=ROOT, capture_output=True, text=True, check=False
    ).stdout.split()
    if not tracked:
        pytest.skip("not a git checkout")
    data = [f for f in tracked if not f.endswith(".py")]
    assert "experiments/configs/ablation-quick.yaml" in data
    missing = [f for f in data if not (installed / f).is_file()]
    assert missing == []


def test_the_cli_runs_from_the_installed_package(installed: Path, tmp_path: Path) -> None:
    where = _pushr(installed, tmp_path, "--version")
    assert where.returncode == 0, where.stderr
    probe = subprocess.run(
        [sys.executable, "-c", "import experiments, pushr; print(pushr.__file__); print(experiments.__file__)"],
        cwd=tmp_path,
        env={**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, "PYTHONPATH": str(installed)},
        capture_output=True,
        text=True,
        check=True,
    )
    for line in probe.stdout.split():
        assert Path(line).is_relative_to(installed), line  # not the checkout


def test_built_in_scenarios_and_configs_resolve_outside_the_checkout(installed: Path, tmp_path: Path) -> None:
    listed = _pushr(installed, tmp_path, "scenario", "list", "--json")
    assert listed.returncode == 0, listed.stderr
    assert len(json.loads(listed.stdout)) == 8
    # A built-in config that does not exist: the error lists the built-ins (empty before they were shipped).
    wrong = _pushr(installed, tmp_path, "experiment", "run", "no-such-config", "--db", "x.sqlite")
    assert wrong.returncode == 2
    assert wrong.stderr.count("\n") == 1 and "built-in: ablation, ablation-quick" in wrong.stderr
    assert not (tmp_path / "x.sqlite").exists()


def test_a_clcbs_instance_plans_from_the_installed_package(installed: Path, tmp_path: Path) -> None:
    """``pushr plan INSTANCE --clcbs-config CONFIG``: the navigation planner and CL-CBS's output from the wheel."""
    instance = {
        "map": {"dimensions": [30, 30], "obstacles": [[15, 15]]},
        "agents": [
            {"name": "agent0", "start": [3, 15, 0], "goal": [27, 15, 0]},
            {"name": "agent1", "start": [27, 16, 3.14159], "goal": [3, 16, 3.14159]},
        ],
    }
    config = {"r": 3, "deltat": 0.706, "penaltyTurning": 1.5, "penaltyReversing": 2.0, "penaltyCOD": 2.0}
    config |= {"mapResolution": 2.0, "carWidth": 2.0, "LF": 2.0, "LB": 1.0, "obsRadius": 0.8}
    (tmp_path / "i.yaml").write_text(json.dumps(instance))  # JSON is YAML
    (tmp_path / "c.yaml").write_text(json.dumps(config))
    done = _pushr(
        installed, tmp_path, "plan", "i.yaml", "--clcbs-config", "c.yaml", "--schedule-yaml", "o.yaml", "--json"
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["success"] is True
    assert "schedule:" in (tmp_path / "o.yaml").read_text()


@pytest.mark.slow
def test_the_readme_jobs_from_the_installed_package(installed: Path, tmp_path: Path) -> None:
    """The built-in quick ablation (one trial of two cells), its tables by built-in config name, and ``pushr demo``."""
    run = _pushr(
        installed,
        tmp_path,
        "experiment",
        "run",
        "ablation-quick",
        "--trials",
        "1",
        "--systems",
        "pushr,gp",
        "--scenarios",
        "S2.b",
        "--workers",
        "1",
        "--db",
        "q.sqlite",
        "--json",
    )
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)
    assert summary["ran"] == 2 and summary["total"] == 2  # 2 systems x 1 scenario x 1 trial
    tables = _pushr(installed, tmp_path, "experiment", "tables", "--db", "q.sqlite", "--config", "ablation", "--json")
    assert tables.returncode == 0, tables.stderr
    assert json.loads(tables.stdout)  # the trials of the quick run are the full ablation's first seeds
    demo = _pushr(installed, tmp_path, "demo", "--out", "demo")
    assert demo.returncode == 0, demo.stderr
    for name in ("S4.a-scenario.png", "S4.a-trial.png", "S4.a-trial.gif"):
        assert (tmp_path / "demo" / name).stat().st_size > 1000


def test_a_missing_optional_dependency_is_one_line_naming_its_extra(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hardware_io.mocap.sources import open_source
    from pushr.cli import main as cli
    from pushr.util.errors import PushrError

    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails as if it were not installed
    db = tmp_path / "r.sqlite"
    assert cli.main(["experiment", "run", "ablation-quick", "--trials", "1", "--backend", "ray", "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'ray' extra" in err and "Traceback" not in err
    assert not db.exists()

    monkeypatch.setitem(sys.modules, "motioncapture", None)
    with pytest.raises(PushrError, match="'lab' extra"):
        open_source("optitrack://127.0.0.1")

    # Any command that meets a missing optional module ends with the same kind of line ...
    from pushr.cli import scenario_cmd

    def needs_motioncapture(args: object) -> int:
        import motioncapture  # noqa: F401

        return 0

    monkeypatch.setattr(scenario_cmd, "cmd_list", needs_motioncapture)  # bound when main() builds its parser
    assert cli.main(["scenario", "list"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "motioncapture" in err and "'lab' extra" in err
    # ... while a module missing from a broken install is a bug and keeps its traceback.
    monkeypatch.setitem(sys.modules, "numpy_missing_for_test", None)

    def broken(args: object) -> int:
        import numpy_missing_for_test  # noqa: F401

        return 0

    monkeypatch.setattr(scenario_cmd, "cmd_list", broken)
    with pytest.raises(ModuleNotFoundError):
        cli.main(["scenario", "list"])


def test_the_fake_lab_needs_no_extra() -> None:
    """pyzmq and pyserial are core dependencies and no extra brings them, so the fake-lab tests (tests/test_lab.py,
    run by CI on ``pip install '.[test]'``) run on what the core install provides."""
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]

    def names(requirements: list[str]) -> set[str]:
        return {r.split(">")[0].split("=")[0].split("[")[0].strip().lower() for r in requirements}

    core = names(project["dependencies"])
    assert {"pyzmq", "pyserial"} <= core
    for extra, requirements in project["optional-dependencies"].items():
        assert not {"pyzmq", "pyserial"} & names(requirements), extra
