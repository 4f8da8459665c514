"""The compiled queries of :class:`pushr.planning.constraints.ConstraintSet`: which footprints violate a constraint.

The low-level search asks them at every expansion (a few dozen footprints against the robot's constraint rows).
With numpy each query was a dozen small array operations -- cell keys, binary searches, gathers, the
separating-axis test -- and their per-call overhead was most of the cost (a generated 8-robot pushing instance:
4.5 s of 13 s).  These loops do the same tests one footprint at a time (numba, cached on disk): the rows of the
footprint's own sample in the cells around it, found by binary search on the (sample, cell) keys; the rows with
longer windows; the rows the robot's delivered blocks overlap.  The results are the same as the numpy version's
(tests/test_navigation.py compares both with brute force).

Boxes are placed boxes ``(cx, cy, cos, sin, hx, hy)`` (m, world frame); samples are quarter-step indices.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

CELL_SPAN = 1 << 20  # cells per axis in a row's key (and the offset that keeps cell indices positive below)
CELL_OFFSET = 1 << 19
OVERLAP_TOL = 1e-9  # interpenetration (m) that counts as overlap: pushr.models.footprint's default tolerance


@njit(cache=True, nogil=True, inline="always")
def _footprint_hits_row(
    footprints: NDArray[np.float64], e: int, boxes: NDArray[np.float64], r: int, reach: float, radius: float
) -> bool:
    """Whether footprint ``e`` (``(nb, 6)`` boxes, the first the car's) overlaps row box ``r``: a bounding-circle
    test on the first box's centre (``reach`` + ``radius``), then the separating axes of each box (NaN boxes, a
    block not on the bumper, never overlap)."""
    bx, by, cb, sb, hxb, hyb = boxes[r, 0], boxes[r, 1], boxes[r, 2], boxes[r, 3], boxes[r, 4], boxes[r, 5]
    if math.hypot(footprints[e, 0, 0] - bx, footprints[e, 0, 1] - by) >= reach + radius:
        return False
    for k in range(footprints.shape[1]):
        cxa, cya, ca, sa = footprints[e, k, 0], footprints[e, k, 1], footprints[e, k, 2], footprints[e, k, 3]
        hxa, hya = footprints[e, k, 4], footprints[e, k, 5]
        dx, dy = bx - cxa, by - cya
        cos_d = abs(ca * cb + sa * sb)
        sin_d = abs(ca * sb - sa * cb)
        if (
            abs(dx * ca + dy * sa) < hxa + hxb * cos_d + hyb * sin_d - OVERLAP_TOL
            and abs(-dx * sa + dy * ca) < hya + hxb * sin_d + hyb * cos_d - OVERLAP_TOL
            and abs(dx * cb + dy * sb) < hxb + hxa * cos_d + hya * sin_d - OVERLAP_TOL
            and abs(-dx * sb + dy * cb) < hyb + hxa * sin_d + hya * cos_d - OVERLAP_TOL
        ):
            return True
    return False


@njit(cache=True, nogil=True)
def violated_rows(
    footprints: NDArray[np.float64],
    q: NDArray[np.int64],
    reach: float,
    boxes: NDArray[np.float64],
    radii: NDArray[np.float64],
    q_from: NDArray[np.int64],
    q_to: NDArray[np.int64],
    single_key: NDArray[np.int64],
    single_rows: NDArray[np.int64],
    window_rows: NDArray[np.int64],
    delivered_rows: NDArray[np.int64],
    cell: float,
    reach_cells: int,
    out: NDArray[np.bool_],
) -> None:
    """Fill ``out`` ``(E,)``: whether footprint ``e`` ``(E, nb, 6)`` at sample ``q[e]`` violates a row.

    ``single_key``/``single_rows``: the one-sample rows sorted by their (sample, cell) key; ``window_rows``: the
    others; ``delivered_rows``: rows a delivered block overlaps (violated by any footprint inside their window);
    ``reach_cells``: how many cells around a footprint's own may hold a row it overlaps."""
    n_single = len(single_key)
    for e in range(footprints.shape[0]):
        qe = q[e]
        hit = False
        for r in delivered_rows:
            if q_from[r] <= qe <= q_to[r]:
                hit = True
                break
        if not hit and n_single:
            cx = np.int64(math.floor(footprints[e, 0, 0] / cell)) + CELL_OFFSET
            cy = np.int64(math.floor(footprints[e, 0, 1] / cell)) + CELL_OFFSET
            for dx in range(-reach_cells, reach_cells + 1):
                for dy in range(-reach_cells, reach_cells + 1):
                    key = (qe * CELL_SPAN + cx + dx) * CELL_SPAN + cy + dy
                    k = np.searchsorted(single_key, key)
                    while k < n_single and single_key[k] == key:
                        r = single_rows[k]
                        if _footprint_hits_row(footprints, e, boxes, r, reach, radii[r]):
                            hit = True
                            break
                        k += 1
                    if hit:
                        break
                if hit:
                    break
        if not hit:
            for r in window_rows:
                if q_from[r] <= qe <= q_to[r] and _footprint_hits_row(footprints, e, boxes, r, reach, radii[r]):
                    hit = True
                    break
        out[e] = hit


@njit(cache=True, nogil=True)
def overlapping_rows(
    footprints: NDArray[np.float64],
    reach: float,
    boxes: NDArray[np.float64],
    radii: NDArray[np.float64],
    cell_key: NDArray[np.int64],
    by_cell: NDArray[np.int64],
    delivered_rows: NDArray[np.int64],
    cell: float,
    reach_cells: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every (footprint, row) pair that overlaps whatever the time -- rows found by cell alone (``cell_key``,
    every row's time-free key, sorted; ``by_cell`` the rows in that order) -- and every footprint paired with each
    of ``delivered_rows``: ``(footprint indices, row indices)``."""
    n = len(cell_key)
    size = 64
    e_out = np.empty(size, dtype=np.int64)
    r_out = np.empty(size, dtype=np.int64)
    count = 0
    for e in range(footprints.shape[0]):
        cx = np.int64(math.floor(footprints[e, 0, 0] / cell)) + CELL_OFFSET
        cy = np.int64(math.floor(footprints[e, 0, 1] / cell)) + CELL_OFFSET
        for dx in range(-reach_cells, reach_cells + 1):
            for dy in range(-reach_cells, reach_cells + 1):
                key = (cx + dx) * CELL_SPAN + cy + dy
                k = np.searchsorted(cell_key, key)
                while k < n and cell_key[k] == key:
                    r = by_cell[k]
                    if _footprint_hits_row(footprints, e, boxes, r, reach, radii[r]):
                        if count == size:
                            size *= 2
                            e_out = np.concatenate((e_out, np.empty(size - count, dtype=np.int64)))
                            r_out = np.concatenate((r_out, np.empty(size - count, dtype=np.int64)))
                        e_out[count] = e
                        r_out[count] = r
                        count += 1
                    k += 1
        for r in delivered_rows:
            if count == size:
                size *= 2
                e_out = np.concatenate((e_out, np.empty(size - count, dtype=np.int64)))
                r_out = np.concatenate((r_out, np.empty(size - count, dtype=np.int64)))
            e_out[count] = e
            r_out[count] = r
            count += 1
    return e_out[:count], r_out[:count]
