"""The low-level search's collision queries in compiled loops: the static world, and the CBS constraints.

The search asks them at every expansion: are these few dozen footprints inside the arena and clear of the
resting blocks and obstacles (:meth:`pushr.planning.hybrid_astar.AgentPlanner._free`), and which of them violate
one of the robot's constraint rows (:class:`pushr.planning.constraints.ConstraintSet`).  With numpy each query
was a dozen small array operations -- cell keys, binary searches, gathers, the separating-axis test -- and their
per-call overhead was most of the cost (a generated 8-robot pushing instance: 4.5 s of 13 s in the constraint
queries).  These loops do the same tests one footprint at a time (numba, cached on disk), with the same
arithmetic and the same conservative bounding-circle filters, so they give the same answers (tests compare them
with the numpy tests of :mod:`pushr.models.footprint` and with brute force).

Constraint rows: those of the footprint's own sample in the cells around it, found by binary search on the
(sample, cell) keys; the rows with longer windows; the rows the robot's delivered blocks overlap.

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


@njit(cache=True, nogil=True, inline="always")
def _cell(coordinate: float, cell: float) -> int:
    """The (offset, non-negative) index of the cell of side ``cell`` (m) holding ``coordinate`` (m)."""
    return int(math.floor(coordinate / cell)) + CELL_OFFSET


@njit(cache=True, nogil=True)
def _hits_a_sample_row(
    footprints: NDArray[np.float64],
    e: int,
    qe: int,
    reach: float,
    boxes: NDArray[np.float64],
    radii: NDArray[np.float64],
    single_key: NDArray[np.int64],
    single_rows: NDArray[np.int64],
    cell: float,
    reach_cells: int,
) -> bool:
    """Whether footprint ``e`` overlaps a one-sample row of its own sample ``qe`` in the cells around its own."""
    cx, cy = _cell(footprints[e, 0, 0], cell), _cell(footprints[e, 0, 1], cell)
    for dx in range(-reach_cells, reach_cells + 1):
        for dy in range(-reach_cells, reach_cells + 1):
            key = (qe * CELL_SPAN + cx + dx) * CELL_SPAN + cy + dy
            k = np.searchsorted(single_key, key)
            while k < len(single_key) and single_key[k] == key:
                r = single_rows[k]
                if _footprint_hits_row(footprints, e, boxes, r, reach, radii[r]):
                    return True
                k += 1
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
    for e in range(footprints.shape[0]):
        qe = q[e]
        hit = False
        for r in delivered_rows:
            if q_from[r] <= qe <= q_to[r]:
                hit = True
                break
        if not hit and len(single_key):
            hit = _hits_a_sample_row(footprints, e, qe, reach, boxes, radii, single_key, single_rows, cell, reach_cells)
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
    pairs = np.empty((64, 2), dtype=np.int64)
    count = 0
    for e in range(footprints.shape[0]):
        cx, cy = _cell(footprints[e, 0, 0], cell), _cell(footprints[e, 0, 1], cell)
        for dx in range(-reach_cells, reach_cells + 1):
            for dy in range(-reach_cells, reach_cells + 1):
                key = (cx + dx) * CELL_SPAN + cy + dy
                k = np.searchsorted(cell_key, key)
                while k < len(cell_key) and cell_key[k] == key:
                    r = by_cell[k]
                    if _footprint_hits_row(footprints, e, boxes, r, reach, radii[r]):
                        pairs, count = _append(pairs, count, e, r)
                    k += 1
        for r in delivered_rows:
            pairs, count = _append(pairs, count, e, r)
    return pairs[:count, 0].copy(), pairs[:count, 1].copy()


@njit(cache=True, nogil=True, inline="always")
def _append(pairs: NDArray[np.int64], count: int, e: int, r: int) -> tuple[NDArray[np.int64], int]:
    """``pairs`` ``(capacity, 2)`` with (e, r) in row ``count`` (doubled when full), and the new count."""
    if count == len(pairs):
        grown = np.empty((2 * len(pairs), 2), dtype=np.int64)
        grown[:count] = pairs
        pairs = grown
    pairs[count, 0] = e
    pairs[count, 1] = r
    return pairs, count + 1


@njit(cache=True, nogil=True)
def static_free(
    footprints: NDArray[np.float64],
    poses: NDArray[np.float64],
    reach: float,
    arena: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    obstacle_radii: NDArray[np.float64],
    discs: NDArray[np.float64],
    bounds: NDArray[np.float64],
    out: NDArray[np.bool_],
) -> None:
    """Fill ``out`` ``(K,)``: whether footprint ``k`` ``(K, nb, 6)`` (the first box the car's, ``reach`` its
    bounding radius about that box's centre) lies inside ``arena`` ``[xmin, ymin, xmax, ymax]`` (corners up to
    1e-9 m outside count as inside), overlaps none of ``obstacles`` ``(n, 6)`` (``obstacle_radii`` their
    half-diagonals) and none of ``discs`` ``(m, 3)`` (x, y, radius), and, where ``bounds`` has 4 values, has its
    pose ``poses[k]`` (the rear axle) inside them too."""
    x0, y0, x1, y1 = arena[0], arena[1], arena[2], arena[3]
    n_boxes = footprints.shape[1]
    for k in range(footprints.shape[0]):
        cx, cy = footprints[k, 0, 0], footprints[k, 0, 1]
        ok = True
        if min(min(cx - x0, x1 - cx), min(cy - y0, y1 - cy)) <= reach:  # near an edge: the exact test
            for b in range(n_boxes):
                bx, by = footprints[k, b, 0], footprints[k, b, 1]
                ac, as_ = abs(footprints[k, b, 2]), abs(footprints[k, b, 3])
                ex = ac * footprints[k, b, 4] + as_ * footprints[k, b, 5]
                ey = as_ * footprints[k, b, 4] + ac * footprints[k, b, 5]
                if not (
                    bx - ex >= x0 - OVERLAP_TOL
                    and bx + ex <= x1 + OVERLAP_TOL
                    and by - ey >= y0 - OVERLAP_TOL
                    and by + ey <= y1 + OVERLAP_TOL
                ):
                    ok = False
                    break
        if ok:
            for r in range(obstacles.shape[0]):
                if _footprint_hits_row(footprints, k, obstacles, r, reach, obstacle_radii[r]):
                    ok = False
                    break
        if ok:
            for d in range(discs.shape[0]):
                px, py, radius = discs[d, 0], discs[d, 1], discs[d, 2]
                if (cx - px) ** 2 + (cy - py) ** 2 >= (reach + radius) ** 2:
                    continue
                for b in range(n_boxes):
                    if math.isnan(footprints[k, b, 0]):
                        continue  # a block not on the bumper overlaps nothing
                    dx, dy = px - footprints[k, b, 0], py - footprints[k, b, 1]
                    c, s = footprints[k, b, 2], footprints[k, b, 3]
                    u = max(abs(c * dx + s * dy) - footprints[k, b, 4], 0.0)
                    v = max(abs(-s * dx + c * dy) - footprints[k, b, 5], 0.0)
                    if math.hypot(u, v) < radius - OVERLAP_TOL:
                        ok = False
                        break
                if not ok:
                    break
        if ok and len(bounds) == 4:
            px, py = poses[k, 0], poses[k, 1]
            ok = bounds[0] <= px <= bounds[2] and bounds[1] <= py <= bounds[3]
        out[k] = ok
