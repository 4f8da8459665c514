"""One trial's evaluation, the same for simulation (:mod:`pushr.trial.run`) and the lab (:mod:`hardware_io.lab`).

:func:`evaluate` takes what both worlds record -- sample times ``(K,)`` s since the plan's publication, the
robots' poses ``(K, n, 3)`` (rear axles) and the blocks' ``(K, m, 3)`` (centres), world frame -- with why and how
the run ended, and gives one :class:`TrialEvaluation` by the definitions of :mod:`pushr.metrics.trial`:

- the failure reason by :func:`~pushr.metrics.trial.classify`; its detail is the end's own (a collision's pair,
  a fault's robot, a controller's message) for a run stopped for a reason of :data:`~pushr.metrics.trial.STOPPED`,
  the lost blocks' events for ``block_lost``, and the blocks off their goals for ``timeout`` and ``block_missed``
  (after the end's detail, if it has one: the simulator's deadlock);
- ``block_errors_m`` from the last state (the blocks' starts when nothing was recorded);
- ``makespan_s`` from the blocks' arrival times (successful trials);
- ``min_distance_m`` over every recorded state (None when nothing ran, or for one robot);
- ``tracking_error_m``: each robot's mean cross-track error (m) from its plan over the samples, when the plans
  are time-stamped global plans; None per robot for goal plans (no path to track), or when nothing was recorded.

The simulator also has the state after its last step (``end``, :class:`EndState`): it counts for the block
errors, the makespan and the minimum distance, not for the tracking errors, which are means per control period.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.control.reference import Reference
from pushr.metrics.tracking import cross_track_and_timing, minimum_distance
from pushr.metrics.trial import GOAL_TOLERANCE, STOPPED, arrival_times, block_errors, classify, finite_or_none
from pushr.models.scenario import Block
from pushr.planning.plan import RobotPlan
from pushr.sim.blocks import BlockEvent


@dataclass(frozen=True)
class TrialEvaluation:
    """A trial's outcome and metrics (the results store's metric columns; docs/simulation.md, "Metrics")."""

    success: bool
    failure_reason: str | None  # None or one of pushr.metrics.trial.FAILURE_REASONS
    failure_detail: str
    makespan_s: float | None
    min_distance_m: float | None
    block_errors_m: dict[str, float]  # block id -> final distance to its goal (m)
    tracking_error_m: dict[str, float | None]  # robot id -> mean cross-track error (m), None: not measured

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class EndState:
    """The state after the last sample (the simulator's, after its last step): time (s), robot poses ``(n, 3)``
    and block poses ``(m, 3)``."""

    t: float
    robot_poses: NDArray[np.float64]
    block_poses: NDArray[np.float64]


def evaluate(
    times: NDArray[np.float64],
    robot_poses: NDArray[np.float64],
    block_poses: NDArray[np.float64],
    blocks: Sequence[Block],
    *,
    plans: Sequence[RobotPlan],
    timed_plans: bool,
    end_reason: str,
    end_detail: str = "",
    lost: Sequence[BlockEvent] = (),
    end: EndState | None = None,
) -> TrialEvaluation:
    """Evaluate one run (module docstring).

    ``blocks``: the scenario's blocks (ids, starts and goals), in the order of ``block_poses``; ``plans``: the
    robots' plans, in the order of ``robot_poses`` (none for a trial that never ran); ``timed_plans``: they are
    time-stamped global plans (tracking errors are measured), not goal plans; ``end_reason``, ``end_detail``:
    why the run ended (:func:`~pushr.metrics.trial.classify`), in words; ``lost``: the events of blocks that slid
    or turned off a bumper (``block`` their index in ``blocks``).
    """
    goals = np.array([b.goal for b in blocks], dtype=float).reshape(-1, 2)
    all_times, all_robots, all_blocks = times, robot_poses, block_poses
    if end is not None:
        all_times = np.append(times, end.t)
        all_robots = np.concatenate([robot_poses, end.robot_poses[None]], axis=0)
        all_blocks = np.concatenate([block_poses, end.block_poses[None]], axis=0)
    final = all_blocks[-1] if len(all_blocks) else np.array([[*b.start, 0.0] for b in blocks]).reshape(-1, 3)
    errors = block_errors(final, goals) if len(goals) else np.zeros(0)
    success, reason = classify(end_reason, errors, {e.block for e in lost})
    ids = [b.id for b in blocks]
    detail = ""
    if reason in STOPPED:
        detail = end_detail
    elif reason == "block_lost":
        detail = "; ".join(f"block {ids[e.block]} at t = {e.t:.1f} s: {e.detail}" for e in lost)
    elif reason is not None:  # timeout, block_missed
        missed = ", ".join(
            f"block {ids[j]} {errors[j]:.2f} m from its goal" for j in np.flatnonzero(errors > GOAL_TOLERANCE)
        )
        detail = f"{end_detail}; {missed}" if end_detail else missed
    makespan = None
    if success and len(goals) and len(all_times):
        makespan = float(np.nanmax(arrival_times(all_times, all_blocks, goals)))
    tracking: dict[str, float | None] = {}
    for i, plan in enumerate(plans):
        if timed_plans and len(times):
            cte, _ = cross_track_and_timing(Reference(plan), times, robot_poses[:, i])
            tracking[plan.robot] = float(cte.mean())
        else:
            tracking[plan.robot] = None
    distance = minimum_distance(all_robots) if len(times) else math.inf
    return TrialEvaluation(
        success=success,
        failure_reason=reason,
        failure_detail=detail,
        makespan_s=makespan,
        min_distance_m=finite_or_none(distance),
        block_errors_m={b: float(errors[j]) for j, b in enumerate(ids)},
        tracking_error_m=tracking,
    )


def never_ran(blocks: Sequence[Block], reason: str, detail: str) -> TrialEvaluation:
    """The evaluation of a trial that never ran (``planning_failed``): the blocks' errors from their starts."""
    return evaluate(
        np.zeros(0),
        np.zeros((0, 0, 3)),
        np.zeros((0, len(blocks), 3)),
        blocks,
        plans=(),
        timed_plans=False,
        end_reason=reason,
        end_detail=detail,
    )


__all__ = ["EndState", "TrialEvaluation", "evaluate", "never_ran"]
