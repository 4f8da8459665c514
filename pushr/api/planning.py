"""Task assignment, global planning and the plan checker (``pushr assign``, ``pushr plan``, ``pushr plan check``).

Units: m, s, rad; poses are rear-axle centres in the world frame, yaw counter-clockwise (docs/conventions.md).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from pushr.api._fields import keyword_fields, mechanics_fields, positive
from pushr.api.scenarios import load_scenario
from pushr.util.errors import FieldError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from pushr.assignment.solve import AssignmentResult
    from pushr.models.scenario import Scenario
    from pushr.planning.check import Violation
    from pushr.planning.clcbs import PlanResult
    from pushr.planning.plan import Plan

PLAN_ASSIGNMENTS = ("ecbs-ta", "manual", "fixed")  # how plan() assigns: as pushr plan --assignment
STAGINGS = ("joint", "two-stage")


def _push_steer(mu: float | None, car: Any) -> float | None:
    """The usable pushing steering limit (rad) derived for friction ``mu`` (None: None, the paper's limit)."""
    if mu is None:
        return None
    from pushr.models.push_steering import usable_push_steer

    with mechanics_fields():
        return usable_push_steer(mu, car)


def assign(
    scenario: str | os.PathLike[str] | Scenario,
    method: str = "ecbs-ta",
    cost: str = "grid",
    w: float = 1.3,
    cell: float | None = None,
    mu: float | None = None,
    time_limit: float = 60.0,
) -> AssignmentResult:
    """Which robot pushes which blocks, in order (``pushr assign``).

    ``method``: ``ecbs-ta`` (PuSHR's), ``manual`` (the baselines' median assignment) or ``exhaustive``; ``cost``:
    ``grid`` moves (the paper's) or ``kinematic`` (Dubins/Reeds-Shepp leg lengths, m); ``w``: ECBS's
    suboptimality bound (>= 1); ``cell``: the grid cell in m (default: the scenario's, else 0.5 m); ``mu``: with
    the kinematic cost, derive the pushing radius from this bumper-block friction (default: the paper's
    0.17 rad limit); ``time_limit``: the search's, s.  The result's ``assignment`` maps every robot id to its
    block ids; ``to_dict()`` is the ``pushr assign --json`` document (without ``scenario``).

    Raises ``FieldError`` on the argument at fault; ``AssignmentTimeout`` (exit code 3 on the command line) when
    the search runs out of time."""
    from pushr.assignment.solve import assign as _assign
    from pushr.models.car import CarParams

    loaded = load_scenario(scenario)
    car = CarParams()
    steer_push = _push_steer(mu, car)
    positive(time_limit, "time_limit", " s")
    return _assign(loaded, method, cost, w, cell, car, steer_push, time_limit)


@dataclass(frozen=True)
class ScenarioPlan:
    """A scenario's CL-CBS plan and how it was made (:func:`plan`).

    ``plan``: the one :class:`~pushr.planning.plan.Plan` (its file: :meth:`save`); ``assignment``: robot id ->
    its block ids in order; ``statistics``: the plan's (``makespan_s``, ``runtime_s`` -- planning and task
    assignment, s --, ``cost``, the searches' expansions, ``staging``, ``clearance_m``, ``assignment_method``);
    ``kernel_load_s``: loading the planner's compiled kernels (s, the program starting, not planning);
    ``search``: the planner's own result (its trajectories on the time grid)."""

    scenario: Scenario
    plan: Plan
    assignment: dict[str, list[str]]
    kernel_load_s: float
    search: PlanResult = field(repr=False)

    @property
    def statistics(self) -> dict[str, Any]:
        return dict(self.plan.statistics or {})

    @property
    def makespan_s(self) -> float:
        """When the last robot's plan ends (s)."""
        return float(self.statistics["makespan_s"])

    def to_dict(self) -> dict[str, Any]:
        """The ``pushr plan --json`` record without its ``outputs``: ``scenario`` (name), ``assignment``, the
        statistics, ``kernel_load_s``."""
        return {
            "scenario": self.scenario.name,
            "assignment": self.assignment,
            **self.statistics,
            "kernel_load_s": self.kernel_load_s,
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the plan file (``pushr-plan/1`` JSON, docs/plan-format.md) atomically."""
        self.plan.save(path, field="path")

    def schedule_yaml(self) -> str:
        """The plan in the upstream CL-CBS schedule format (time in steps, yaw clockwise: CL-CBS's convention)."""
        from pushr.planning.plan_file import schedule_yaml

        return schedule_yaml(self.search)

    def figure(self) -> Figure:
        """The scenario with each robot's planned path (pushes solid, approaches dashed, backing off dotted)."""
        from pushr.viz.scene import plan_figure

        return plan_figure(self.scenario, self.search.trajectories, self.search.config.car)


def plan(
    scenario: str | os.PathLike[str] | Scenario,
    assignment: str = "ecbs-ta",
    *,
    mu: float | None = None,
    steer_push: float | None = None,
    staging: str = "joint",
    approach_reverse: bool = True,
    time_limit: float = 60.0,
) -> ScenarioPlan:
    """Assign and plan every robot's pushes with CL-CBS (``pushr plan``).

    ``assignment``: ``ecbs-ta`` (default), ``manual`` (the baselines' median) or ``fixed`` (the scenario's own);
    the pushing steering limit is ``steer_push`` (rad, in (0, 1.5); default the paper's 0.17 rad) or derived for
    the bumper-block friction ``mu`` (not both); ``staging``: ``joint`` (whole sequences) or ``two-stage`` (the
    paper's: approaches, then pushes); ``approach_reverse``: may reverse while approaching; ``time_limit`` (s).

    Raises ``FieldError`` on the argument at fault; ``PlanningFailed`` (exit code 3 on the command line) when no
    plan is found within the limits."""
    from pushr.models.car import CarParams
    from pushr.planning.kernels import load_kernels
    from pushr.planning.model import PlannerConfig
    from pushr.planning.pipeline import assignment_for, plan_with_clearance, with_assignment_time
    from pushr.planning.plan_file import plan_from_result

    positive(time_limit, "time_limit", " s")
    if mu is not None and steer_push is not None:
        raise FieldError("steer_push", "give mu or steer_push, not both")
    if staging not in STAGINGS:
        raise FieldError("staging", f"unknown staging {staging!r}; choose from {', '.join(STAGINGS)}")
    if assignment not in PLAN_ASSIGNMENTS:
        raise FieldError("assignment", f"unknown assignment {assignment!r}; choose from {', '.join(PLAN_ASSIGNMENTS)}")
    loaded = load_scenario(scenario)
    car = loaded.car or CarParams()
    if mu is not None:
        steer_push = _push_steer(mu, car)
    if steer_push is not None and not (0 < steer_push < 1.5):
        raise FieldError("steer_push", f"must be in (0, 1.5) rad, got {steer_push:g}")
    config = PlannerConfig(car=car, steer_push=steer_push, approach_reverse=approach_reverse)
    kernel_load_s = load_kernels()  # the program starting, not planning: reported on its own
    assigned, ta_seconds = assignment_for(loaded, assignment, car, steer_push)
    result = plan_with_clearance(loaded, assigned, config, staging, time_limit)
    # task assignment included in the runtime
    made = with_assignment_time(plan_from_result(result), result.runtime_s + ta_seconds, assignment)
    return ScenarioPlan(loaded, made, assigned, kernel_load_s, result)


def load_plan(path: str | os.PathLike[str]) -> Plan:
    """A plan file (``pushr-plan/1``), its format checked; a one-line ``FieldError`` when it is broken."""
    from pushr.planning.plan import load_plan as _load

    return _load(path)


@dataclass(frozen=True)
class PlanCheck:
    """What the independent plan checker found (:func:`check_plan`): ``violations`` (each with ``kind``,
    ``robot``, ``t`` in s and a one-line ``message``), none when the plan is ``valid``; ``document``: the plan's
    JSON object as checked."""

    violations: tuple[Violation, ...]
    document: dict[str, Any] = field(repr=False)

    @property
    def valid(self) -> bool:
        return not self.violations

    def to_dict(self) -> dict[str, Any]:
        """``valid`` and the ``violations`` (as ``pushr plan check --json``, without ``plan``)."""
        return {
            "valid": self.valid,
            "violations": [{"kind": v.kind, "robot": v.robot, "t": v.t, "message": v.message} for v in self.violations],
        }

    def summary(self) -> str:
        """One line per violation, ``kind [robot] t=T s: message`` (empty when valid)."""
        from pushr.planning.check import summarize

        return summarize(self.violations)


def check_plan(plan: Plan | ScenarioPlan | Mapping[str, Any] | str | os.PathLike[str]) -> PlanCheck:
    """Check a plan independently of the planner (``pushr plan check``): a plan file's path, its JSON object, a
    :class:`~pushr.planning.plan.Plan` or :func:`plan`'s result.  A file that cannot be read, is not JSON or not a
    ``pushr-plan/1`` file is a ``FieldError`` on ``PLAN``; anything wrong inside it is a violation."""
    from pushr.planning.check import check_plan as _check
    from pushr.planning.plan import Plan as _Plan
    from pushr.planning.plan import read_document

    if isinstance(plan, ScenarioPlan):
        plan = plan.plan
    if isinstance(plan, _Plan):
        document = json.loads(plan.to_json())  # what a reader of its file gets
    elif isinstance(plan, Mapping):
        document = dict(plan)
    else:
        with keyword_fields():
            document = read_document(plan)
    return PlanCheck(tuple(_check(document)), document)
