"""Scenario -> assignment -> CL-CBS plan: the offline, centralized part of the pipeline in one call."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from pushr.models.car import CarParams
from pushr.models.scenario import Scenario
from pushr.planning.model import PlannerConfig
from pushr.planning.plan import Plan
from pushr.util.errors import FieldError

if TYPE_CHECKING:
    from pushr.planning.clcbs import PlanResult


def assignment_for(
    scenario: Scenario, method: str, car: CarParams | None = None, steer_push: float | None = None
) -> tuple[dict[str, list[str]], float]:
    """(robot -> ordered block ids, runtime s) by ``method``: ``ecbs-ta``, ``manual`` or ``fixed`` (the scenario's)."""
    if method == "fixed":
        if scenario.assignment is None:
            raise FieldError("assignment", f"scenario '{scenario.name}' has no fixed assignment; use ecbs-ta or manual")
        return {k: list(v) for k, v in scenario.assignment.items()}, 0.0
    from pushr.assignment.solve import assign

    result = assign(scenario, method=method, car=car, steer_push=steer_push)
    return result.assignment, result.runtime_s


def plan_for(
    scenario: Scenario,
    method: str = "ecbs-ta",
    config: PlannerConfig | None = None,
    staging: str = "joint",
    time_limit: float = 60.0,
) -> Plan:
    """Assign and plan ``scenario``: the :class:`Plan`, its statistics with the task assignment's time in
    ``runtime_s`` and the method as ``assignment_method``."""
    from pushr.planning.plan_file import plan_from_result

    config = config or PlannerConfig()
    assignment, ta_seconds = assignment_for(scenario, method, config.car, config.steer_push)
    result = plan_with_clearance(scenario, assignment, config, staging, time_limit)
    return with_assignment_time(plan_from_result(result), result.runtime_s + ta_seconds, method)


def with_assignment_time(plan: Plan, runtime_s: float, method: str) -> Plan:
    """``plan`` with ``runtime_s`` (planning and task assignment, s) and the ``assignment_method`` in its
    statistics, as ``pushr plan`` writes them."""
    return replace(plan, statistics={**(plan.statistics or {}), "runtime_s": runtime_s, "assignment_method": method})


def plan_document(scenario: Scenario, **plan_options: Any) -> dict[str, Any]:
    """:func:`plan_for`'s plan (same options) as its ``pushr-plan/1`` document."""
    return plan_for(scenario, **plan_options).to_dict()


def plan_with_clearance(
    scenario: Scenario,
    assignment: dict[str, list[str]],
    config: PlannerConfig,
    staging: str = "joint",
    time_limit: float = 60.0,
) -> PlanResult:
    """CL-CBS with ``config.clearance``; where no plan keeps that clearance (blocks closer together than a car
    and its margins need, as in S4.b), the plan without it (touching allowed).  The result's config says which.

    The attempt with the clearance gives its low-level searches ``config.clearance_expansions`` (3,000 instead
    of 10,000): where the clearance cannot be kept they would otherwise spend seconds proving it (S4.b: 2.9 s
    to fail with 10,000, 0.9 s with 3,000), and every scenario that can keep it does within 3,000.  The second
    attempt is searched with ``config.fallback_heuristic_weight`` (2.0, upstream's): at 1.5 S4.b with the manual
    assignment took 20 s (22 high-level iterations), at 2.0 1.1 s with the same 25.5 s makespan.

    The attempt with the clearance may take ``config.clearance_time_share`` of ``time_limit`` (half); the
    second has what is left.  Given all of it, a crowded instance spent the whole limit on the first attempt
    (a generated 8-robot instance: 60 s) when the second plans in 5 s."""
    from pushr.planning.clcbs import PlanningFailed, plan_scenario

    if config.clearance <= 0.0:
        return plan_scenario(scenario, assignment, config, staging, time_limit)
    started = time.perf_counter()
    attempt = replace(config, max_expansions=min(config.max_expansions, config.clearance_expansions))
    try:
        result = plan_scenario(scenario, assignment, attempt, staging, time_limit * config.clearance_time_share)
        return replace(result, config=config)
    except PlanningFailed:
        if config.clearance <= 0.0:
            raise
    spent = time.perf_counter() - started
    fallback = replace(
        config, clearance=0.0, heuristic_weight=max(config.heuristic_weight, config.fallback_heuristic_weight)
    )
    result = plan_scenario(scenario, assignment, fallback, staging, max(time_limit - spent, 1e-3))
    return replace(result, runtime_s=result.runtime_s + spent)  # the failed attempt counts
