"""Tracking metrics of a closed-loop run against the robots' plans (``pushr mpc compare``).

Per robot and control period: the cross-track error (m) to the planned path and the timing error (s): how far
the robot is behind (+) or ahead of (-) where the plan's timing puts it, along the path, in seconds of driving
at the plan's speed ``v_max`` (an along-track error in metres divided by ``v_max``: robust at the plan's
waits, where a robot a centimetre short of a waiting point is 0.025 s late, not "late by the whole wait").
Over the team: the minimum distance between any two robots' reference points (rear axles, m; docs/conventions.md), and
whether each contact pose (the planned pose where a push starts, :meth:`pushr.control.reference.Reference.goals`)
was reached within ``position_tol`` m and ``yaw_tol`` rad at some instant: the push would start with the block on
the bumper (the block's 0.1 m face is then within 5 cm of the bumper's centre, well inside its 0.25 m width).

"Contact" is the contact pose, not the pre-contact pose 0.5 m before it: the pre-contact pose is only a waypoint
of the run-in, which a tracker may pass 0.1 rad off and straighten out before the bumper reaches the block (the
sampling MPC does so on S3.b, then delivers every block in ``pushr run``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pushr.control.reference import Reference
from pushr.models.pose import wrap_angle

CONTACT_POSITION_TOL = 0.05  # m
CONTACT_YAW_TOL = 0.1  # rad


@dataclass(frozen=True)
class TrackingMetrics:
    """One run's tracking quality (see the module docstring for the definitions)."""

    cte_mean_m: float
    cte_max_m: float
    time_err_mean_s: float
    time_err_max_s: float
    min_dist_m: float
    contacts_reached: int
    contacts_total: int


def cross_track_and_timing(
    reference: Reference, times: NDArray[np.float64], poses: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Cross-track errors (m) and signed timing errors (s, positive = late) of one robot's poses ``(K, 3)`` at
    ``times`` ``(K,)`` s.

    The along-track position is followed sequentially (each projection searches a window around the last one),
    as a tracker would, so a path that crosses itself is not confused.
    """
    s_hint = 0.0
    s = np.empty(len(poses))
    cte = np.empty(len(poses))
    for k, pose in enumerate(poses):
        sk, dk = reference.project(pose[:2], s_hint, back=0.5, ahead=1.0)
        s[k], cte[k] = float(sk), float(dk)
        s_hint = s[k]
    return cte, (reference.s_at(times) - s) / reference.plan.car.v_max


def contacts_reached(
    reference: Reference,
    poses: NDArray[np.float64],
    position_tol: float = CONTACT_POSITION_TOL,
    yaw_tol: float = CONTACT_YAW_TOL,
) -> tuple[int, int]:
    """(reached, total) contact poses of one robot's plan, reached by its poses ``(K, 3)`` at some instant."""
    goals = reference.goals()[1::3]  # per block: pre-contact, contact, delivery
    reached = 0
    for goal in goals:
        gx, gy, gyaw = goal.pose
        near = np.hypot(poses[:, 0] - gx, poses[:, 1] - gy) <= position_tol
        aligned = np.abs(wrap_angle(poses[:, 2] - gyaw)) <= yaw_tol
        reached += bool(np.any(near & aligned))
    return reached, len(goals)


def minimum_distance(poses: NDArray[np.float64]) -> float:
    """Least distance (m) between any two robots' reference points over poses ``(K, n, 3)``; inf for one robot."""
    n = poses.shape[1]
    if n < 2:
        return float("inf")
    i, j = np.triu_indices(n, 1)
    return float(np.hypot(*(poses[:, i, :2] - poses[:, j, :2]).transpose(2, 0, 1)).min())


def tracking_metrics(
    references: Sequence[Reference], times: NDArray[np.float64], poses: NDArray[np.float64]
) -> TrackingMetrics:
    """All tracking metrics of one run: ``references`` per robot, ``poses`` ``(K, n, 3)`` at ``times`` ``(K,)``."""
    ctes, timing = [], []
    reached = total = 0
    for i, reference in enumerate(references):
        cte, err = cross_track_and_timing(reference, times, poses[:, i])
        ctes.append(cte)
        timing.append(np.abs(err))
        r, t = contacts_reached(reference, poses[:, i])
        reached += r
        total += t
    cte_all, time_all = np.concatenate(ctes), np.concatenate(timing)
    return TrackingMetrics(
        cte_mean_m=float(cte_all.mean()),
        cte_max_m=float(cte_all.max()),
        time_err_mean_s=float(time_all.mean()),
        time_err_max_s=float(time_all.max()),
        min_dist_m=minimum_distance(poses),
        contacts_reached=reached,
        contacts_total=total,
    )
