"""Navigation-only planning (robots from start poses to goal poses, no blocks) with CL-CBS's semantics, and
CL-CBS's output: its statistics in its own units and its ``schedule`` YAML (docs/navigation.md).

:func:`planner_config` turns CL-CBS's car config into the planner's settings: the same car, primitive
(``r * deltat`` m, one per time step of 1 s), search cells (``mapResolution``, ``2 pi / deltat`` yaw bins),
constraint length (``constraintWaitTime`` steps), obstacles touched but not entered (no clearance), and the rear
axle kept in the map.  CL-CBS multiplies a step's cost by its penalties; pushr's costs add (``1 + penalty - 1``
per step), the same for a step with one penalty.

:func:`clcbs_statistics` reports a plan as CL-CBS's output does, in metres of primitive length: per agent,
until it reaches its goal, every step counts one primitive length ``r * deltat`` (a wait too) except a moving
step shorter than a primitive, which counts its length; ``makespan`` is the largest agent's sum, ``flowtime``
the sum over agents, ``cost`` the same steps with CL-CBS's multipliers (turning, reversing, change of
direction).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from pushr.models.clcbs_io import ClcbsConfig
from pushr.models.curves import robust_curve
from pushr.models.pose import wrap_angle
from pushr.models.scenario import Scenario
from pushr.planning.batches import DEFAULT_BATCH, arrival, plan_in_batches, refine_last_arrivals
from pushr.planning.clcbs import PlanResult, plan_scenario
from pushr.planning.model import PlannerConfig
from pushr.util.strict_yaml import dump_yaml

MODES = ("joint", "batched")
REFINE_SHARE = 1.0  # the makespan refinement of a plan may take this times its planning time
STEP_TOL = 1e-6  # m: a step this much shorter than a primitive is a partial step


@dataclass(frozen=True)
class Guarantee:
    """What a planning mode promises: ``complete`` (finds a plan whenever one exists in its search space, given
    time) and ``bounded`` (its cost within ``w`` of the optimum in that space; None: no bound)."""

    complete: bool
    suboptimality: float | None


def planner_config(config: ClcbsConfig, heuristic_weight: float = 2.0) -> PlannerConfig:
    """The planner's settings for CL-CBS's car config (module docstring).  The low level's heuristic weight is 2.0
    (pushing plans use 1.5): on the 75 instances of the benchmark both planners solve, 1.5 planned 3.5x slower
    than the C++ (median), 2.0 1.2x, with makespans and flowtimes 4-6 % shorter than at 1.5 (BENCHMARKS.md)."""
    return PlannerConfig(
        car=config.car(),
        dt=1.0,
        xy_resolution=config.mapResolution,
        yaw_bins=max(4, round(2 * math.pi / config.deltat)),
        heuristic_weight=heuristic_weight,
        high_level_weight=1.0,  # CL-CBS's: the benchmark's makespans and flowtimes (BENCHMARKS.md) were measured so
        reverse_penalty=config.penaltyReversing - 1.0,
        turn_penalty=config.penaltyTurning - 1.0,
        switch_penalty=config.penaltyCOD - 1.0,
        constraint_window=float(config.constraintWaitTime),
        steer_margin=0.0,
        clearance=0.0,
        shot_every=4,
        shot_distance=config.step,  # a shot from every node within a primitive of the goal (5 steps: 1.9x slower)
        max_delay=160,
        max_expansions=10_000,
        max_steps=800,
        bound_reference_point=True,
        time_pruning=True,
    )


def plan_navigation(
    scenario: Scenario,
    config: PlannerConfig,
    time_limit: float = 60.0,
    mode: str = "batched",
    batch_size: int = DEFAULT_BATCH,
) -> tuple[PlanResult, Guarantee, str]:
    """Plan every robot of ``scenario`` to its goal pose: the result, what its mode guarantees, and the mode that
    solved it.  :class:`~pushr.planning.clcbs.PlanningFailed` when there is no plan within ``time_limit`` s.

    ``joint``: one conflict-based search over every robot (CL-CBS with every agent in one batch): complete
    within its limits, its sum of costs within the heuristic weight of the optimum.  ``batched``
    (:func:`plan_in_batches`): ``batch_size`` robots at a time with the earlier ones as moving obstacles,
    batches merged and searched jointly where one fails -- complete as ``joint`` is (the last resort is every
    robot in one search) but with no bound on the cost once batches are fixed; its last arrivals are then
    brought forward where they can be (:func:`~pushr.planning.batches.refine_last_arrivals`, the result's
    ``refined``), for at most ``REFINE_SHARE`` times the batches' planning time; ``joint`` plans are refined the
    same way but only with arrivals that cost no more, which keeps their bound.  The reported mode is
    ``joint`` when the robots fit in one batch, ``batched`` when every batch planned alone, and
    ``batched+joint-repair`` when some were merged."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    deadline = time.monotonic() + time_limit
    if mode == "joint" or len(scenario.robots) <= batch_size:
        result = plan_scenario(scenario, {}, config, "joint", time_limit)
        # the bound is on the sum of costs: an earlier arrival is taken only where it costs no more
        result = refine_last_arrivals(result, config, REFINE_SHARE * result.runtime_s, deadline, keep_cost=True)
        return result, Guarantee(True, config.heuristic_weight * config.high_level_weight), "joint"
    result, merged = plan_in_batches(scenario, {}, config, time_limit, batch_size)
    # The last arrival brought forward, for at most as long again as the batches took (anytime: what it finds
    # by then is kept).
    result = refine_last_arrivals(result, config, REFINE_SHARE * result.runtime_s, deadline)
    return result, Guarantee(True, None), "batched+joint-repair" if merged else "batched"


def clcbs_statistics(result: PlanResult, config: ClcbsConfig) -> dict[str, float]:
    """``cost``, ``makespan`` and ``flowtime`` in CL-CBS's units (module docstring)."""
    step = config.step
    per_agent = []
    cost = 0.0
    for traj in result.trajectories.values():
        n = arrival(traj)
        travel = 0.0
        reversing = False
        for k in range(n):
            p, q = traj.poses[k], traj.poses[k + 1]
            if np.all(np.abs(q - p) <= 1e-12):  # a wait: one primitive's time
                travel += step
                cost += step
                continue
            length = robust_curve(p, q, config.r, True)[0]
            counted = length if length < step - STEP_TOL else step
            forward = math.cos(p[2]) * (q[0] - p[0]) + math.sin(p[2]) * (q[1] - p[1])
            rev = forward < -1e-12
            turning = abs(wrap_angle(q[2] - p[2])) > 1e-6
            g = counted
            g *= config.penaltyTurning if turning else 1.0
            g *= config.penaltyCOD if rev != reversing else 1.0
            g *= config.penaltyReversing if rev else 1.0
            reversing = rev
            travel += counted
            cost += g
        per_agent.append(travel)
    return {"cost": cost, "makespan": max(per_agent, default=0.0), "flowtime": float(sum(per_agent))}


def schedule_document(result: PlanResult, statistics: dict[str, Any]) -> dict[str, Any]:
    """CL-CBS's output: ``statistics`` and ``schedule: {agentK: [{x, y, yaw, t}]}`` (K: the agent's index in the
    instance; its states until it arrives, yaw clockwise, t in steps)."""
    schedule = {}
    for i, traj in enumerate(result.trajectories.values()):
        schedule[f"agent{i}"] = [
            {"x": float(p[0]), "y": float(p[1]), "yaw": float(wrap_angle(-p[2])), "t": k}
            for k, p in enumerate(traj.poses[: arrival(traj) + 1])
        ]
    return {"statistics": dict(statistics), "schedule": schedule}


def schedule_yaml_text(result: PlanResult, statistics: dict[str, Any]) -> str:
    header = "# agents in instance order: " + ", ".join(f"agent{i} = {r}" for i, r in enumerate(result.trajectories))
    return header + "\n" + dump_yaml(schedule_document(result, statistics))
