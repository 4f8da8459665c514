"""The compiled cores of :mod:`pushr.control.horizon`: what a formal MPC needs per call over its horizon.

The reference's speeds and feed-forward steering, the per-step bounds and the neighbours' predicted centres
are a few small array operations each; with numpy the per-call overhead of those operations (about 50
microseconds per function; the bounds' 40) was as large as a warm-started SQP solve.  These loops do the same
arithmetic (numba, cached on disk after the first compilation).

World frame, metres, seconds, radians; step k of a horizon of N steps of ``dt`` seconds spans
``[t + k dt, t + (k+1) dt]``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from pushr.control.path_kernel import interpolate_poses, wrap


@njit(cache=True, nogil=True)
def reference_along(
    s: NDArray[np.float64],
    s_path: NDArray[np.float64],
    points: NDArray[np.float64],
    headings: NDArray[np.float64],
    directions: NDArray[np.int64],
    length: float,
    dt: float,
    wheelbase: float,
    poses: NDArray[np.float64],
    v_ref: NDArray[np.float64],
    steer_ff: NDArray[np.float64],
) -> None:
    """At the along-track positions ``s`` ``(N+1,)`` (m) of a horizon: the path's ``poses`` ``(N+1, 3)``, and per
    interval the signed speed ``v_ref`` ``(N,)`` (m/s; the driving direction of the path at the interval's
    midpoint) and the feed-forward steering ``steer_ff`` ``(N,)`` (rad, ``atan(L kappa)`` of the interval's
    mean curvature; 0 where the reference stands, ``ds <= 1e-6`` m)."""
    interpolate_poses(s, s_path, points, headings, length, poses)
    last = directions.size - 1
    for k in range(s.size - 1):
        ds = s[k + 1] - s[k]
        idx = min(np.searchsorted(s_path, 0.5 * (s[k] + s[k + 1]), side="right"), last)
        direction = float(directions[idx])
        v_ref[k] = direction * ds / dt
        kappa = wrap(poses[k + 1, 2] - poses[k, 2]) / (direction * ds) if ds > 1e-6 else 0.0
        steer_ff[k] = math.atan(wheelbase * kappa)


@njit(cache=True, nogil=True)
def step_bounds(
    t: float,
    s_now: float,
    dt: float,
    plan_dt: float,
    step_steer: NDArray[np.float64],
    step_reverse: NDArray[np.bool_],
    s_path: NDArray[np.float64],
    point_steer: NDArray[np.float64],
    point_reverse: NDArray[np.bool_],
    steer_max: float,
    v_max: float,
    lookahead: float,
    steer: NDArray[np.float64],
    v_min: NDArray[np.float64],
) -> None:
    """Per interval k of a horizon (at ``t + k dt``, s): the steering limit ``steer[k]`` (rad) and the lowest
    speed ``v_min[k]`` (m/s) of :func:`pushr.control.horizon.horizon_limits`.

    ``step_steer``, ``step_reverse``: per plan step (of ``plan_dt`` s) its phase's limit and whether it may
    reverse; ``point_steer``, ``point_reverse``: the same per dense path point at ``s_path``
    (:meth:`pushr.control.reference.Reference.point_limits`); ``s_now`` (m) the robot's along-track position.
    The limit now is the least of the phase's where the robot is, ``lookahead`` m ahead, at time ``t``, and
    ``steer_max``; reversing needs the plan step, the step at ``t`` and the phase where the robot is to allow it.
    """
    last_step = step_steer.size - 1
    last_point = s_path.size - 1
    here = min(int(np.searchsorted(s_path, s_now, side="right")), last_point)
    ahead = min(int(np.searchsorted(s_path, s_now + lookahead, side="right")), last_point)
    first = min(max(int(math.floor(t / plan_dt + 1e-9)), 0), last_step)
    now = min(point_steer[here], point_steer[ahead], step_steer[first], steer_max)
    reverse_now = step_reverse[first] and point_reverse[here]
    for k in range(steer.size):
        step = min(max(int(math.floor((t + dt * k) / plan_dt + 1e-9)), 0), last_step)
        steer[k] = min(step_steer[step], now)
        v_min[k] = -v_max if step_reverse[step] and reverse_now else 0.0


@njit(cache=True, nogil=True)
def predict_centres(
    others: NDArray[np.float64],
    velocity: NDArray[np.float64],
    own_xy: NDArray[np.float64],
    dt: float,
    centre_offset: float,
    pred: NDArray[np.float64],
    mask: NDArray[np.float64],
) -> None:
    """Fill ``pred`` ``(N, m, 2)`` with the body centres of the ``m`` other robots nearest to ``own_xy`` (the
    nearest first, the first listed on ties; non-finite ones skipped) at ``t + (k+1) dt``, moved at their
    ``velocity`` ``(K, 2)`` (m/s, finite); ``others`` ``(K, 3)`` are their rear-axle poses and the body centre is
    ``centre_offset`` m ahead.  ``mask[slot]`` is set to 1 for every filled slot; the others are left as given."""
    count = others.shape[0]
    cx = np.empty(count)
    cy = np.empty(count)
    dist = np.empty(count)
    for i in range(count):
        cx[i] = others[i, 0] + centre_offset * math.cos(others[i, 2])
        cy[i] = others[i, 1] + centre_offset * math.sin(others[i, 2])
        dist[i] = math.hypot(cx[i] - own_xy[0], cy[i] - own_xy[1])
    taken = np.zeros(count, dtype=np.bool_)
    for slot in range(pred.shape[1]):
        best = -1
        for i in range(count):  # the nearest not yet taken, the first on ties (a stable sort's order)
            if not taken[i] and np.isfinite(dist[i]) and (best < 0 or dist[i] < dist[best]):
                best = i
        if best < 0:
            return
        taken[best] = True
        mask[slot] = 1.0
        for k in range(pred.shape[0]):
            step = dt * (k + 1)
            pred[k, slot, 0] = cx[best] + step * velocity[best, 0]
            pred[k, slot, 1] = cy[best] + step * velocity[best, 1]


@njit(cache=True, nogil=True)
def resample_states(shift: float, states: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """A previous solution's ``states`` ``(N+1, c)`` re-sampled ``shift`` old steps later (``0 <= shift``):
    ``out[k]`` linear between the old states around ``shift + k``, the last one beyond it (``np.interp``'s
    arithmetic, bit for bit)."""
    last = states.shape[0] - 1
    for k in range(last + 1):
        tau = shift + k
        j = int(math.floor(tau))
        for c in range(states.shape[1]):
            if j >= last:
                out[k, c] = states[last, c]
            else:
                slope = (states[j + 1, c] - states[j, c]) / 1.0  # np.interp's slope over a unit step
                out[k, c] = slope * (tau - j) + states[j, c]


@njit(cache=True, nogil=True)
def resample_steps(shift: float, per_step: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """A previous solution's per-step rows ``per_step`` ``(N, d)`` (controls, slacks, their multipliers)
    re-sampled ``shift`` old steps later: ``out[k]`` is the row of the old interval containing ``shift + k``
    (the last one beyond the horizon)."""
    last = per_step.shape[0] - 1
    for k in range(last + 1):
        j = min(int(math.floor(shift + k + 1e-9)), last)
        for c in range(per_step.shape[1]):
            out[k, c] = per_step[j, c]
