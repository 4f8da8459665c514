"""The compiled cost pass of the sampling MPC: every candidate sequence's rollout placed, projected and scored.

:meth:`pushr.control.sampling_mpc.SamplingMPC.__call__` scores 39 sequences of 12 steps at every control call
(50 Hz per robot).  With numpy the pass (place the cached body-frame rollouts at the measured pose, project
them onto the plan, sum the cross-track, timing and collision terms) cost about 300 microseconds, mostly
per-call overhead of small array operations; this kernel (numba, cached on disk) does the same arithmetic in
one loop.  The cost terms are those of the module docstring of :mod:`pushr.control.sampling_mpc`.

Frames and units: world frame, m, s; ``body`` is in the robot's frame at its measured pose.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from pushr.control.projection_kernel import project_points


@njit(cache=True, nogil=True)
def sequence_costs(
    pose: NDArray[np.float64],
    body: NDArray[np.float64],
    path: NDArray[np.float64],
    s_path: NDArray[np.float64],
    path_sq: NDArray[np.float64],
    segments: NDArray[np.float64],
    inv_len2: NDArray[np.float64],
    lo: int,
    hi: int,
    s_ref: NDArray[np.float64],
    others_x: NDArray[np.float64],
    others_y: NDArray[np.float64],
    weights: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """Fill ``out`` ``(4, n)`` with (total, J_cte, J_time, J_col) of the ``n`` rollouts ``body`` ``(n, T, 2)``.

    ``body``: positions after each step in the frame of ``pose`` ``(3,)``; the path arrays, ``lo`` and ``hi``
    as :func:`pushr.control.projection_kernel.project_points`; ``s_ref`` ``(T,)`` where the plan's timing puts
    the robot after each step; ``others_x``, ``others_y`` ``(T, m)`` the neighbours predicted at constant
    velocity; ``weights`` = (a_cte, a_time, a_col, d_thr).  J_col is skipped (0) when a_col is 0.
    """
    n, steps = body.shape[0], body.shape[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    a_cte, a_time, a_col, d_thr = weights[0], weights[1], weights[2], weights[3]
    xy = np.empty((steps, 2))
    along = np.empty(steps)
    cross = np.empty(steps)
    for i in range(n):
        for k in range(steps):
            bx, by = body[i, k, 0], body[i, k, 1]
            xy[k, 0] = pose[0] + c * bx - s * by
            xy[k, 1] = pose[1] + s * bx + c * by
        project_points(xy, path, s_path, path_sq, segments, inv_len2, lo, hi, along, cross)
        j_cte = 0.0
        j_time = 0.0
        for k in range(steps):
            j_cte += cross[k]
            j_time += abs(along[k] - s_ref[k])
        j_col = 0.0
        if a_col > 0.0:
            for k in range(steps):
                for o in range(others_x.shape[1]):
                    dx = xy[k, 0] - others_x[k, o]
                    dy = xy[k, 1] - others_y[k, o]
                    gap = d_thr - math.sqrt(dx * dx + dy * dy)
                    if gap > 0.0:
                        j_col += gap
        out[0, i] = a_cte * j_cte + a_time * j_time + a_col * j_col
        out[1, i] = j_cte
        out[2, i] = j_time
        out[3, i] = j_col
