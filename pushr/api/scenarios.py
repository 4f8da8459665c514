"""Scenarios: list the built-in ones, load and validate one, draw one (``pushr scenario list|validate|show``).

A scenario is given as a built-in name (``S2.a`` ... ``S4.c``), a path to a scenario YAML in the project's format
or an upstream PuSHR benchmark file (docs/scenarios.md), or an already loaded
:class:`~pushr.models.scenario.Scenario` (passed through).  Units: m and rad, world frame (docs/conventions.md).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from pushr.models.scenario import Scenario


@dataclass(frozen=True)
class ScenarioInfo:
    """One built-in scenario as ``pushr scenario list`` shows it: its name, robot and block counts, description."""

    name: str
    robots: int
    blocks: int
    description: str

    def to_dict(self) -> dict[str, Any]:
        """The ``pushr scenario list --json`` row: ``name``, ``robots``, ``blocks``, ``description``."""
        return {"name": self.name, "robots": self.robots, "blocks": self.blocks, "description": self.description}


@dataclass(frozen=True)
class ValidatedScenario:
    """A scenario that loaded and passed every check (docs/scenarios.md): the object, its one-line summary, and
    :meth:`to_dict`, the normalized document ``pushr scenario validate --json`` prints."""

    scenario: Scenario
    summary: str

    def to_dict(self) -> dict[str, Any]:
        """The normalized scenario (positions in m, headings in rad, rounded as in the files)."""
        return self.scenario.to_dict()


def list_scenarios() -> list[ScenarioInfo]:
    """The built-in scenarios (the paper's eight, S2.a ... S4.c), in order."""
    from pushr.models.scenario_io import builtin_names
    from pushr.models.scenario_io import load_scenario as _load

    out = []
    for name in builtin_names():
        s = _load(name)
        out.append(ScenarioInfo(s.name, len(s.robots), len(s.blocks), s.description))
    return out


def load_scenario(scenario: str | os.PathLike[str] | Scenario) -> Scenario:
    """Load and validate a scenario: a built-in name, a file (the project's YAML or an upstream benchmark file),
    or a :class:`~pushr.models.scenario.Scenario` (returned as it is).

    Raises :class:`~pushr.util.errors.ScenarioError` (a ``FieldError``) naming what is wrong: ``SCENARIO`` for a
    name that is neither built in nor a file, the field inside the file (``robots[1].start``) for bad content."""
    from pushr.models.scenario import Scenario as _Scenario
    from pushr.models.scenario_io import load_scenario as _load

    if isinstance(scenario, _Scenario):
        return scenario
    return _load(scenario)


def summary(scenario: Scenario) -> str:
    """One line: name, robot and block counts, bounds (m), obstacles, whether the assignment is fixed."""
    b = scenario.workspace.bounds
    assigned = "fixed assignment" if scenario.assignment is not None else "no fixed assignment"
    return (
        f"{scenario.name}: {len(scenario.robots)} robots, {len(scenario.blocks)} blocks, "
        f"bounds {b.width:g} m x {b.height:g} m, {len(scenario.workspace.obstacles)} obstacles, {assigned}"
    )


def validate_scenario(scenario: str | os.PathLike[str] | Scenario) -> ValidatedScenario:
    """Load and check a scenario (as :func:`load_scenario`, which raises when it is invalid); the result carries
    its summary line and its normalized document."""
    loaded = load_scenario(scenario)
    return ValidatedScenario(loaded, summary(loaded))


def draw_scenario(scenario: str | os.PathLike[str] | Scenario, path: str | os.PathLike[str] | None = None) -> Figure:
    """The scenario's picture (``pushr scenario show``): cars at their starts, blocks as squares, goals as circles;
    written to ``path`` too when given (``.png``, ``.pdf`` or ``.svg``, atomically; a bad suffix or an unwritable
    path is a ``FieldError`` on ``path``)."""
    loaded = load_scenario(scenario)
    from pushr.viz.scene import save_figure, scenario_figure  # matplotlib only once the input is known to be good

    fig = scenario_figure(loaded)
    if path is not None:
        save_figure(fig, path, field="path")
    return fig
