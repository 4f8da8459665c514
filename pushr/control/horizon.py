"""What the formal MPCs (:mod:`~pushr.control.nmpc`, :mod:`~pushr.control.ltv_mpc`) need per call over a horizon.

The time-indexed reference (poses, signed speeds, feed-forward steering), the per-step steering and speed
bounds by plan phase, and the neighbours' body centres predicted at constant velocity.  World frame, metres,
seconds, radians; step k of a horizon of N steps of ``dt`` seconds spans ``[t + k dt, t + (k+1) dt]``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pushr.control.base import Observation
from pushr.control.horizon_kernel import predict_centres, reference_along, step_bounds
from pushr.control.reference import LIMIT_LOOKAHEAD, Reference
from pushr.planning.plan import RobotPlan

FloatArray = NDArray[np.float64]
FAR = 1.0e3  # m: where unused neighbour slots are parked (their constraints are also switched off)


def horizon_reference(
    ref: Reference, t: float, horizon: int, dt: float, s_now: float | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Reference poses ``(N+1, 3)`` at ``t + k dt`` (world frame, m, m, rad wrapped), signed speeds ``(N,)`` (m/s)
    and feed-forward steering angles ``(N,)`` (rad) per interval, shared by the formal MPCs.

    ``s_now`` (m): the robot's projected along-track position.  Where the robot is in a phase that may not
    reverse (a push) and the plan's timing has already moved on past the end of that forward stretch (the robot
    is late), the reference waits at the stretch's end (:func:`forward_stretch_end`) until the robot gets there:
    a time-indexed reference would back away while reversing is still forbidden, and the robot would stop short
    of the push's end for good."""
    times = t + dt * np.arange(horizon + 1)
    s = ref.s_at(times)
    if s_now is not None:
        end = forward_stretch_end(ref, s_now)
        if end is not None and s_now < end:
            s = np.minimum(s, end)
    poses = np.empty((horizon + 1, 3))
    v_ref, steer_ff = np.empty(horizon), np.empty(horizon)
    reference_along(
        s,
        ref.s,
        ref.points,
        ref.headings,
        ref.directions,
        ref.length,
        dt,
        ref.plan.car.wheelbase,
        poses,
        v_ref,
        steer_ff,
    )
    return poses, v_ref, steer_ff


def forward_stretch_end(ref: Reference, s_now: float) -> float | None:
    """The along-track position (m) where the stretch of path the robot is on ends, if it is in a phase that may
    not reverse and a reversing part of the path follows; else None."""
    lim = ref.plan.limits.get(ref.phase_at_s(s_now))
    if lim is None or lim.reverse:
        return None
    i = int(np.searchsorted(ref.s, s_now, side="right"))
    later = np.flatnonzero(ref.directions[i:] < 0)
    if not len(later):
        return None
    return float(ref.s[i + int(later[0]) - 1])


def plan_step_limits(plan: RobotPlan) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Per plan step: its phase's steering limit (rad) and whether reversing is allowed."""
    lims = [plan.limits.get(p) for p in plan.phases]
    steer = np.array([plan.car.steer_max if lim is None else lim.steer_limit for lim in lims], dtype=float)
    reverse = np.array([True if lim is None else lim.reverse for lim in lims], dtype=bool)
    return steer, reverse


def horizon_limits(
    ref: Reference,
    step_steer: FloatArray,
    step_reverse: NDArray[np.bool_],
    t: float,
    s_now: float,
    horizon: int,
    dt: float,
) -> tuple[FloatArray, FloatArray]:
    """Per interval k (at ``t + k dt``): steering limit (rad) and minimum speed (m/s).

    ``limit_k = min(limit now, limit of the plan phase at t + k dt)``, "now" being the tighter of
    :meth:`Reference.steer_limit` at the projected along-track position ``s_now`` (m) and at time ``t``; the
    minimum speed is 0 where reversing is forbidden
    (at that step, now, or where the robot is along the path), else ``-v_max``.
    """
    plan, car = ref.plan, ref.plan.car
    point_steer, point_reverse = ref.point_limits()
    steer, v_min = np.empty(horizon), np.empty(horizon)
    step_bounds(
        t,
        s_now,
        dt,
        plan.dt,
        step_steer,
        step_reverse,
        ref.s,
        point_steer,
        point_reverse,
        car.steer_max,
        car.v_max,
        LIMIT_LOOKAHEAD,
        steer,
        v_min,
    )
    return steer, v_min


def predict_neighbours(
    obs: Observation, horizon: int, dt: float, max_neighbours: int, centre_offset: float
) -> tuple[FloatArray, FloatArray]:
    """Body centres (world frame, m) of the ``max_neighbours`` nearest other robots at ``t + (k+1) dt``, predicted
    at their measured constant velocity: ``(N, m, 2)`` (unused slots parked far away), and the slot mask ``(m,)``.

    ``centre_offset`` (m): the body centre's distance ahead of the rear axle.
    """
    n, m = horizon, max_neighbours
    pred = np.full((n, m, 2), FAR)
    mask = np.zeros(m)
    others = np.asarray(obs.others, dtype=float).reshape(-1, 3)
    if m == 0 or len(others) == 0:
        return pred, mask
    vel = np.asarray(obs.others_velocity, dtype=float).reshape(-1, 2)
    if vel.shape[0] != others.shape[0]:
        vel = np.zeros((others.shape[0], 2))
    vel = np.where(np.isfinite(vel), vel, 0.0)
    own = np.asarray(obs.pose, dtype=float)[:2]  # the nearest to the own rear axle
    predict_centres(np.ascontiguousarray(others), np.ascontiguousarray(vel), own, dt, centre_offset, pred, mask)
    return pred, mask
