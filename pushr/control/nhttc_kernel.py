"""The compiled cost kernel of the NH-TTC controller: one candidate batch's arcs, heading, effort and TTC terms.

:meth:`pushr.control.nhttc.NHTTCController._evaluate` runs about 50 times per control call on batches of
2 to 30 candidates.  Written with numpy (:func:`pushr.control.nhttc.arc_poses` and
:func:`pushr.control.nhttc.time_to_collision`, kept as the readable reference and the oracle of the tests),
each evaluation cost about 200 microseconds, nearly all of it per-call overhead of some 40 ufuncs on
arrays of a few hundred elements, and the ``lc`` / ``ta-lc`` baselines spent 90 % of a trial there.  This
kernel computes the same quantities in one compiled loop (numba, cached on disk after the first
compilation), skips disc pairs too far apart to meet within the horizon and stops each remaining pair's
scan over the sampled times at its first overlap.

Frames and units as :mod:`pushr.control.nhttc`: world frame, m, s, rad; ``v`` the rear-axle speed (m/s),
``steer`` the front-wheel angle (rad).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

# Layout of the ``scalars`` vector (one array instead of a dozen arguments: numba's dispatch checks each
# argument's type on every call).
WHEELBASE, GOAL_YAW, HEADING_WEIGHT, PREV_V, PREV_STEER, V_MAX, STEER_MAX = range(7)
EFFORT_WEIGHT, SMOOTHNESS_WEIGHT, SPEED_WEIGHT, TTC_WEIGHT, TAU_FLOOR, MAX_TTC = range(7, 13)
N_SCALARS = 13


@njit(cache=True, nogil=True)
def evaluate_candidates(
    pose: NDArray[np.float64],
    u: NDArray[np.float64],
    scalars: NDArray[np.float64],
    arc_times: NDArray[np.float64],
    disc_offsets: NDArray[np.float64],
    obstacle_centres: NDArray[np.float64],
    radius_sum: NDArray[np.float64],
    disc_starts: NDArray[np.intp],
    out: NDArray[np.float64],
) -> None:
    """Fill ``out`` ``(7, N)`` for the N candidate controls ``u`` ``(N, 2)`` (m/s, rad) from ``pose`` ``(3,)``.

    Rows of ``out``: the rear-axle ``x``, ``y`` (m) and unwrapped yaw (rad) after ``arc_times[0]`` s (the goal
    horizon), the heading cost, the effort cost, the TTC cost (s) and the minimum time to collision over the
    obstacles (s, inf = none).  ``arc_times[1:]`` are the sampled collision times (starting at 0);
    ``obstacle_centres`` ``(D, M, 2)`` the obstacle discs' centres at those times, ``radius_sum`` ``(D,)``
    their collision distances, ``disc_starts`` ``(n,)`` each obstacle's first disc.  The arithmetic follows
    :func:`pushr.control.nhttc.arc_poses` and :func:`pushr.control.nhttc.time_to_collision` operation by
    operation (numpy's ``sinc`` included), so the two agree to rounding.
    """
    n_arc = arc_times.shape[0]
    n_times = n_arc - 1
    n_discs = obstacle_centres.shape[0]
    n_obstacles = disc_starts.shape[0]
    wheelbase = scalars[WHEELBASE]
    v_max, steer_max = scalars[V_MAX], scalars[STEER_MAX]
    xs = np.empty(n_arc)
    ys = np.empty(n_arc)
    cos_yaw = np.empty(n_arc)
    sin_yaw = np.empty(n_arc)
    per_disc = np.empty(n_discs)
    for i in range(u.shape[0]):
        v, steer = u[i, 0], u[i, 1]
        kappa = math.tan(steer) / wheelbase
        yaw0 = 0.0
        for j in range(n_arc):
            s = v * arc_times[j]
            half = 0.5 * s * kappa
            xq = half / math.pi
            y = math.pi * (xq if xq != 0.0 else 1.0e-20)  # numpy's sinc(xq) = sin(pi xq) / (pi xq)
            chord = s * (math.sin(y) / y)
            xs[j] = pose[0] + chord * math.cos(pose[2] + half)
            ys[j] = pose[1] + chord * math.sin(pose[2] + half)
            yaw = pose[2] + 2.0 * half
            if j == 0:
                yaw0 = yaw
            cos_yaw[j] = math.cos(yaw)
            sin_yaw[j] = math.sin(yaw)
        out[0, i] = xs[0]
        out[1, i] = ys[0]
        out[2, i] = yaw0
        error = yaw0 - scalars[GOAL_YAW]
        out[3, i] = scalars[HEADING_WEIGHT] * abs(math.atan2(math.sin(error), math.cos(error)))
        dv = (v - scalars[PREV_V]) / v_max
        ds = (steer - scalars[PREV_STEER]) / steer_max
        out[4, i] = (
            scalars[EFFORT_WEIGHT] * (steer / steer_max) ** 2
            + scalars[SMOOTHNESS_WEIGHT] * (dv**2 + ds**2)
            + scalars[SPEED_WEIGHT] * (1.0 - abs(v) / v_max)
        )
        if n_discs == 0 or n_obstacles == 0:
            out[5, i] = 0.0
            out[6, i] = math.inf
            continue
        for d in range(n_discs):
            per_disc[d] = math.inf
        horizon = arc_times[n_arc - 1]
        for k in range(disc_offsets.shape[0]):
            offset = disc_offsets[k]
            # The disc's path length over the horizon (its speed is |v| sqrt(1 + (offset kappa)^2)).
            reach = abs(v) * horizon * math.sqrt(1.0 + (offset * kappa) ** 2)
            for d in range(n_discs):
                r = radius_sum[d]
                # The first sample decides the already-overlapping case (see time_to_collision).
                g0 = (
                    math.hypot(
                        xs[1] + offset * cos_yaw[1] - obstacle_centres[d, 0, 0],
                        ys[1] + offset * sin_yaw[1] - obstacle_centres[d, 0, 1],
                    )
                    - r
                )
                # An exact shortcut: the gap cannot close within the horizon if it exceeds both discs' travel
                # (an obstacle disc moves in a straight line at constant speed, or not at all): tau is inf.
                moved = math.hypot(
                    obstacle_centres[d, n_times - 1, 0] - obstacle_centres[d, 0, 0],
                    obstacle_centres[d, n_times - 1, 1] - obstacle_centres[d, 0, 1],
                )
                if g0 > reach + moved + 1e-9:
                    continue
                tau = math.inf
                if g0 < 0.0:
                    g1 = (
                        math.hypot(
                            xs[2] + offset * cos_yaw[2] - obstacle_centres[d, 1, 0],
                            ys[2] + offset * sin_yaw[2] - obstacle_centres[d, 1, 1],
                        )
                        - r
                    )
                    tau = 0.0 if g1 < g0 else math.inf
                else:
                    before = g0
                    for m in range(1, n_times):
                        gap = (
                            math.hypot(
                                xs[m + 1] + offset * cos_yaw[m + 1] - obstacle_centres[d, m, 0],
                                ys[m + 1] + offset * sin_yaw[m + 1] - obstacle_centres[d, m, 1],
                            )
                            - r
                        )
                        if gap < 0.0:
                            fraction = min(max(before / max(before - gap, 1e-12), 0.0), 1.0)
                            t0 = arc_times[m]  # times[m - 1]
                            tau = t0 + fraction * (arc_times[m + 1] - t0)
                            break
                        before = gap
                if tau < per_disc[d]:
                    per_disc[d] = tau
        ttc = 0.0
        tau_min = math.inf
        inv_max = 1.0 / scalars[MAX_TTC]
        for o in range(n_obstacles):
            stop = disc_starts[o + 1] if o + 1 < n_obstacles else n_discs
            tau = per_disc[disc_starts[o]]
            for d in range(disc_starts[o] + 1, stop):
                if per_disc[d] < tau:
                    tau = per_disc[d]
            excess = 1.0 / max(tau, scalars[TAU_FLOOR]) - inv_max
            if excess > 0.0:
                ttc += excess
            if tau < tau_min:
                tau_min = tau
        out[5, i] = scalars[TTC_WEIGHT] * ttc
        out[6, i] = tau_min
