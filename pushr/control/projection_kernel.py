"""The compiled core of :meth:`pushr.control.reference.Reference.project`: points onto a polyline window.

The sampling MPC projects every rollout point (39 sequences x 12 steps) onto the plan's dense path at every
call, the trackers and the tracking metrics project one point per period.  Written with numpy (one matrix
product for the nearest dense point, then the two segments around it) a call cost 60 to 150 microseconds,
mostly per-call overhead of a dozen small array operations; this loop does the same arithmetic (numba,
cached on disk after the first compilation) in a fraction of that.

Units: metres.  Frame: whatever frame the path and the points share (the world frame in pushr).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True, nogil=True)
def project_points(
    points: NDArray[np.float64],
    path: NDArray[np.float64],
    s_path: NDArray[np.float64],
    path_sq: NDArray[np.float64],
    segments: NDArray[np.float64],
    inv_len2: NDArray[np.float64],
    lo: int,
    hi: int,
    out_s: NDArray[np.float64],
    out_d: NDArray[np.float64],
) -> None:
    """Along-track position ``out_s`` and distance ``out_d`` (m) of ``points`` ``(n, 2)`` on ``path[lo:hi]``.

    ``path`` ``(P, 2)`` is the polyline with along-track positions ``s_path`` ``(P,)``, squared norms
    ``path_sq``, segment vectors ``segments`` ``(P - 1, 2)`` and their inverse squared lengths ``inv_len2``
    (0 for a degenerate segment); ``hi - lo >= 2``.  Per point: the nearest vertex ``k`` of the window (the
    first on ties, by ``|q|^2 - 2 p.q``), then the point's projection onto the segments starting at
    ``k - 1`` and ``k`` (clamped to the window), the nearer one winning (the first on ties).
    """
    for n in range(points.shape[0]):
        x, y = points[n, 0], points[n, 1]
        k = lo
        best = math.inf
        for j in range(lo, hi):
            d2 = path_sq[j] - 2.0 * (x * path[j, 0] + y * path[j, 1])
            if d2 < best:
                best = d2
                k = j
        best_dist2 = math.inf
        best_s = 0.0
        for c in (k - 1, k):
            c = min(max(c, lo), hi - 2)
            rx, ry = x - path[c, 0], y - path[c, 1]
            ax, ay = segments[c, 0], segments[c, 1]
            f = min(max((rx * ax + ry * ay) * inv_len2[c], 0.0), 1.0)
            ex, ey = rx - f * ax, ry - f * ay
            dist2 = ex * ex + ey * ey
            if dist2 < best_dist2:
                best_dist2 = dist2
                best_s = s_path[c] + f * (s_path[c + 1] - s_path[c])
        out_s[n] = best_s
        out_d[n] = math.sqrt(best_dist2)
