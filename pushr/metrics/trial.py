"""Trial metrics as docs/simulation.md defines them: success (with a failure reason), makespan, minimum distance.

- success: every block within ``GOAL_TOLERANCE`` (0.1 m, the paper's) of its goal at the end, and no robot-robot,
  robot-block or robot-arena collision (:mod:`pushr.sim.collisions`).  Otherwise the reason is, in this order:
  ``planning_failed`` (no plan: nothing ran), ``collision``, ``arena``, ``fault`` (the lab: a robot stopped for a
  fault) or ``controller_error`` (a controller raised; the detail is its message): the trial was stopped there;
  ``block_lost`` (a block off its goal had slid or turned off a bumper), ``timeout`` (the time limit came with
  robots still working), ``block_missed`` (the robots finished, a block is not on its goal);
- makespan: from the plan's publication (t = 0) until the last block arrived for good: the last time it
  entered its goal tolerance and stayed there to the end (successful trials);
- minimum distance: the least distance between any two robots' reference points (rear axles) over the trial.
"""

from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np
from numpy.typing import NDArray

GOAL_TOLERANCE = 0.1  # m
# "fault": the lab only (a robot stopped for a fault, e.g. a stale pose or a lost VESC link; hardware_io.lab);
# "controller_error": a controller raised (a programming error, not a solver failure; pushr.sim.executor, and a
# robot's node in the lab)
FAILURE_REASONS = (
    "collision",
    "block_lost",
    "block_missed",
    "timeout",
    "arena",
    "planning_failed",
    "fault",
    "controller_error",
)
# Run end reasons that are the failure itself, whatever the blocks' errors: the run was stopped there (or, for
# planning_failed, never started).
STOPPED = ("collision", "arena", "planning_failed", "fault", "controller_error")


def block_errors(block_poses: NDArray[np.float64], goals: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance (m) of each block's centre ``(m, 3)`` from its goal ``(m, 2)``."""
    return np.hypot(*(np.asarray(block_poses)[:, :2] - np.asarray(goals)).T)


def arrival_times(
    times: NDArray[np.float64],
    block_poses: NDArray[np.float64],
    goals: NDArray[np.float64],
    tol: float = GOAL_TOLERANCE,
) -> NDArray[np.float64]:
    """Per block, the time (s) from which it stays within ``tol`` of its goal to the end of ``block_poses``
    ``(K, m, 3)`` sampled at ``times`` ``(K,)``; NaN for a block not within ``tol`` at the end."""
    inside = np.hypot(*(block_poses[..., :2] - goals[None]).transpose(2, 0, 1)) <= tol  # (K, m)
    out = np.full(inside.shape[1], np.nan)
    for j in range(inside.shape[1]):
        if inside[-1, j]:
            outside = np.flatnonzero(~inside[:, j])
            out[j] = times[outside[-1] + 1] if len(outside) else times[0]
    return out


def classify(
    end_reason: str, errors: NDArray[np.float64], lost: Collection[int], tol: float = GOAL_TOLERANCE
) -> tuple[bool, str | None]:
    """(success, failure reason) of an executed trial.

    ``end_reason``: why the run stopped (``collision``, ``arena``, ``fault``, ``controller_error``, ``finished``,
    ``stalled``, ``time limit``; ``planning_failed`` when it never ran): one of :data:`STOPPED` is the failure
    reason itself; ``errors``: the blocks' final distances to their goals; ``lost``: indices of blocks that slid
    or turned off a bumper.
    """
    if end_reason in STOPPED:
        return False, end_reason
    missed = np.flatnonzero(np.asarray(errors) > tol)
    if len(missed) == 0:
        return True, None
    if any(int(j) in lost for j in missed):
        return False, "block_lost"
    if end_reason in ("time limit", "stalled"):  # stalled: nothing could move any more before the limit
        return False, "timeout"
    return False, "block_missed"


def finite_or_none(value: float) -> float | None:
    """``value`` as a float, or None where it is infinite or NaN: JSON (the store, ``--json``) has neither, and a
    metric without a value (one robot's minimum distance, an empty run's solve time) is reported as null."""
    return float(value) if math.isfinite(value) else None
