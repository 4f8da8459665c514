"""The compiled core of :meth:`pushr.control.reference.Reference.pose_at_s`: poses on a dense path by arc length.

Every formal-MPC call samples the reference at the N + 1 times of its horizon; written with numpy (clip,
search, interpolate, two angle wraps) that cost about 65 microseconds a call, mostly the per-call overhead of a
dozen small array operations, as much as a warm-started solve.  This loop does the same arithmetic (numba,
cached on disk after the first compilation), bit for bit.

Units: metres and radians; frame: the path's (the world frame in pushr).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

_TWO_PI = 2.0 * math.pi


@njit(cache=True, nogil=True)
def wrap(angle: float) -> float:
    """:func:`pushr.models.pose.wrap_angle` of one angle (rad), bit for bit: in range unchanged, else
    ``pi - mod(pi - angle, 2 pi)`` (numpy's floored ``mod``, which numba implements alike)."""
    if -math.pi < angle <= math.pi:
        return angle
    return math.pi - np.mod(math.pi - angle, _TWO_PI)


@njit(cache=True, nogil=True)
def interpolate_poses(
    s_query: NDArray[np.float64],
    s_path: NDArray[np.float64],
    points: NDArray[np.float64],
    headings: NDArray[np.float64],
    length: float,
    out: NDArray[np.float64],
) -> None:
    """Poses ``out`` ``(n, 3)`` (x, y m; yaw rad in (-pi, pi]) at along-track positions ``s_query`` ``(n,)`` (m)
    on the path with dense points ``points`` ``(M, 2)`` at ``s_path`` ``(M,)`` (non-decreasing) and headings
    ``headings`` ``(M,)``: clamped to ``[0, length]``, linear between the dense points around each position
    (the heading along the shorter way round)."""
    last = s_path.size - 1
    for q in range(s_query.size):
        s = min(max(s_query[q], 0.0), length)
        i = np.searchsorted(s_path, s, side="right") - 1
        i = min(max(i, 0), last)
        j = min(i + 1, last)
        span = s_path[j] - s_path[i]
        f = (s - s_path[i]) / span if span > 1e-12 else 0.0
        out[q, 0] = points[i, 0] + f * (points[j, 0] - points[i, 0])
        out[q, 1] = points[i, 1] + f * (points[j, 1] - points[i, 1])
        out[q, 2] = wrap(headings[i] + f * wrap(headings[j] - headings[i]))
