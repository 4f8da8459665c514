"""Footprints as unions of oriented rectangles, and fast collision tests.

A :class:`Footprint` is a union of boxes given in the body frame of a pose
(origin at the rear-axle centre for a car, at the centre for a block).
:meth:`Footprint.place` puts it at world poses and returns *placed boxes*:
arrays of shape ``(..., n_boxes, 6)`` whose last axis is

    [cx, cy, cos(yaw), sin(yaw), half_length, half_width]

(the box centre in the world, its orientation, and its half-extents along its
own axes, metres).  The tests below work on placed boxes and broadcast over any
leading dimensions, so a planner checks a whole batch of candidate states
against all other robots, or a checker all pairs of robots, in one numpy call.

The overlap test is the separating-axis theorem specialised to two oriented
rectangles: on each of the four edge normals the centre distance is compared
with the sum of the projected half-extents, which costs a few elementwise
operations per pair (no corner projections).

Semantics of contact: two shapes *overlap* only if they interpenetrate by more
than ``tol`` metres along every separating axis; shapes that merely touch (a
bumper flush against a block face) do not overlap.  Containment in a rectangle
allows the boundary, with the same tolerance.

This module is the project's single footprint primitive: the scenario
validator, the planners, the plan checker and the simulators all use it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from pushr.models.car import CarParams

DEFAULT_TOL = 1e-9

Box = tuple[float, float, float, float]  # (x_min, x_max, y_min, y_max), body frame, metres

# Columns of a placed box.
CX, CY, COS, SIN, HX, HY = range(6)


@dataclass(frozen=True)
class Footprint:
    """A union of body-frame boxes ``(x_min, x_max, y_min, y_max)`` in metres."""

    boxes: tuple[Box, ...]
    _centres: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _halves: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        boxes: list[Box] = []
        for raw in self.boxes:
            if len(raw) != 4:
                raise ValueError(f"footprint box {raw!r} must be (x_min, x_max, y_min, y_max)")
            x0, x1, y0, y1 = (float(v) for v in raw)
            if not (x1 > x0 and y1 > y0):
                raise ValueError(f"footprint box {raw!r} must have positive size")
            boxes.append((x0, x1, y0, y1))
        if not boxes:
            raise ValueError("a footprint needs at least one box")
        arr = np.array(boxes)
        object.__setattr__(self, "boxes", tuple(boxes))
        object.__setattr__(self, "_centres", np.stack([arr[:, 0] + arr[:, 1], arr[:, 2] + arr[:, 3]], -1) / 2)
        object.__setattr__(self, "_halves", np.stack([arr[:, 1] - arr[:, 0], arr[:, 3] - arr[:, 2]], -1) / 2)

    # ---- constructors -------------------------------------------------
    @classmethod
    def car(cls, car: CarParams | None = None) -> Footprint:
        """The car body: ``[-rear_overhang, front] x [-width/2, width/2]``."""
        car = car or CarParams()
        half = 0.5 * car.width
        return cls(((-car.rear_overhang, car.front, -half, half),))

    @classmethod
    def car_pushing(
        cls, car: CarParams | None = None, block_size: float = 0.1, lateral_offset: float = 0.0
    ) -> Footprint:
        """The car body plus a cube of side ``block_size`` flush on its bumper.

        ``lateral_offset`` (m) shifts the block's centre along the bumper, +y = left.
        """
        car = car or CarParams()
        half = 0.5 * block_size
        block = (car.front, car.front + block_size, lateral_offset - half, lateral_offset + half)
        return cls(cls.car(car).boxes + (block,))

    @classmethod
    def rectangle(cls, length: float, width: float) -> Footprint:
        """A rectangle centred on the pose's origin, ``length`` along body x."""
        return cls(((-0.5 * length, 0.5 * length, -0.5 * width, 0.5 * width),))

    @classmethod
    def square(cls, size: float) -> Footprint:
        """A square of side ``size`` centred on the pose's origin (a block)."""
        return cls.rectangle(size, size)

    # ---- placement ------------------------------------------------------
    @property
    def bounding_radius(self) -> float:
        """Largest distance (m) of any corner from the body origin."""
        return float(np.max(np.linalg.norm(np.abs(self._centres) + self._halves, axis=-1)))

    def place(self, poses: ArrayLike) -> NDArray[np.float64]:
        """Placed boxes ``(..., n_boxes, 6)`` of the footprint at world poses ``(..., 3)``."""
        poses = np.asarray(poses, dtype=float)[..., None, :]
        c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
        bx, by = self._centres[:, 0], self._centres[:, 1]
        shape = np.broadcast_shapes(c.shape, bx.shape)
        out = np.empty(shape + (6,))
        out[..., CX] = poses[..., 0] + c * bx - s * by
        out[..., CY] = poses[..., 1] + s * bx + c * by
        out[..., COS] = c
        out[..., SIN] = s
        out[..., HX] = self._halves[:, 0]
        out[..., HY] = self._halves[:, 1]
        return out

    def corners(self, poses: ArrayLike) -> NDArray[np.float64]:
        """World corners ``(..., n_boxes, 4, 2)`` at poses ``(..., 3)``, counter-clockwise (for drawing)."""
        return box_corners(self.place(poses))


def box_corners(placed: ArrayLike) -> NDArray[np.float64]:
    """Corners ``(..., 4, 2)`` of placed boxes ``(..., 6)``, counter-clockwise from (-hx, -hy)."""
    p = np.asarray(placed, dtype=float)
    signs = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    lx = signs[:, 0] * p[..., HX, None]
    ly = signs[:, 1] * p[..., HY, None]
    c, s = p[..., COS, None], p[..., SIN, None]
    return np.stack([p[..., CX, None] + c * lx - s * ly, p[..., CY, None] + s * lx + c * ly], axis=-1)


def inflate(placed: ArrayLike, margin: float) -> NDArray[np.float64]:
    """Placed boxes ``(..., 6)`` grown by ``margin`` (m) on every side (NaN pads stay NaN)."""
    out = np.array(placed, dtype=float)
    out[..., HX] += margin
    out[..., HY] += margin
    return out


# ---- tests on placed boxes -----------------------------------------------------------
def _separating_axes(a: ArrayLike, b: ArrayLike) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Per separating axis of placed boxes ``a`` and ``b`` (``(..., 6)``, broadcasting) -- the two edge normals of
    each -- the centres' distance along it and the sum of the boxes' half-extents on it (see :func:`boxes_overlap`).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    dx, dy = b[..., CX] - a[..., CX], b[..., CY] - a[..., CY]
    ca, sa, cb, sb = a[..., COS], a[..., SIN], b[..., COS], b[..., SIN]
    cos_d = np.abs(ca * cb + sa * sb)
    sin_d = np.abs(ca * sb - sa * cb)
    hxa, hya, hxb, hyb = a[..., HX], a[..., HY], b[..., HX], b[..., HY]
    return [
        (np.abs(dx * ca + dy * sa), hxa + hxb * cos_d + hyb * sin_d),
        (np.abs(-dx * sa + dy * ca), hya + hxb * sin_d + hyb * cos_d),
        (np.abs(dx * cb + dy * sb), hxb + hxa * cos_d + hya * sin_d),
        (np.abs(-dx * sb + dy * cb), hyb + hxa * sin_d + hya * cos_d),
    ]


def boxes_overlap(a: ArrayLike, b: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Whether placed boxes ``a`` and ``b`` (``(..., 6)``, broadcasting) interpenetrate by more than ``tol``.

    Separating axes: the two edge normals of each box.  With ``d`` the centre
    offset and ``cos_d``, ``sin_d`` the relative orientation, box ``b``'s
    half-extents project onto ``a``'s axes as ``hx_b|cos_d| + hy_b|sin_d|`` and
    ``hx_b|sin_d| + hy_b|cos_d|`` (and symmetrically), so each axis is one
    comparison.
    """
    axes = _separating_axes(a, b)
    ok = axes[0][0] < axes[0][1] - tol
    for distance, extent in axes[1:]:
        ok &= distance < extent - tol
    return ok


def boxes_gap(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """The separating-axis gap (m) between placed boxes ``a`` and ``b`` (``(..., 6)``, broadcasting): over the
    four edge normals (as :func:`boxes_overlap`), the largest distance between the boxes' projections.

    Positive: the boxes are apart, by at least this much (exactly this where the nearest features are faces or
    parallel edges); negative: they interpenetrate, minus the depth along the axis of least penetration.  So
    ``boxes_overlap(a, b, tol)`` is ``boxes_gap(a, b) < -tol``: a gap that shrinks is a pair closing in.
    """
    axes = _separating_axes(a, b)
    gap = axes[0][0] - axes[0][1]
    for distance, extent in axes[1:]:
        gap = np.maximum(gap, distance - extent)
    return np.asarray(gap, dtype=np.float64)


@njit(cache=True, nogil=True)
def _overlap_matrix(boxes: NDArray[np.float64], tol: float, out: NDArray[np.bool_]) -> None:
    n = boxes.shape[0]
    for i in range(n):
        out[i, i] = False
        cxa, cya, ca, sa, hxa, hya = boxes[i, 0], boxes[i, 1], boxes[i, 2], boxes[i, 3], boxes[i, 4], boxes[i, 5]
        for j in range(i + 1, n):
            dx, dy = boxes[j, 0] - cxa, boxes[j, 1] - cya
            cb, sb, hxb, hyb = boxes[j, 2], boxes[j, 3], boxes[j, 4], boxes[j, 5]
            cos_d = abs(ca * cb + sa * sb)
            sin_d = abs(ca * sb - sa * cb)
            hit = (
                abs(dx * ca + dy * sa) < hxa + hxb * cos_d + hyb * sin_d - tol
                and abs(-dx * sa + dy * ca) < hya + hxb * sin_d + hyb * cos_d - tol
                and abs(dx * cb + dy * sb) < hxb + hxa * cos_d + hya * sin_d - tol
                and abs(-dx * sb + dy * cb) < hyb + hxa * sin_d + hya * cos_d - tol
            )
            out[i, j] = hit
            out[j, i] = hit


def overlap_matrix(boxes: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Symmetric ``(n, n)`` matrix of :func:`boxes_overlap` among ``n`` placed boxes ``(n, 6)``; False diagonal.

    The same test pair by pair in a compiled loop (numba): a simulator checks its whole world every control
    period, and for a dozen boxes numpy's per-call overhead is most of the cost.
    """
    placed = np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 6)
    out = np.empty((len(placed), len(placed)), dtype=np.bool_)
    _overlap_matrix(placed, float(tol), out)
    return out


def footprints_overlap(a: ArrayLike, b: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Whether placed footprints overlap: any box of ``a`` with any box of ``b``.

    ``a`` is ``(..., na, 6)`` and ``b`` is ``(..., nb, 6)`` (from
    :meth:`Footprint.place`); returns a boolean array of the broadcast leading shape.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    pairs = boxes_overlap(a[..., :, None, :], b[..., None, :, :], tol)
    return np.any(pairs, axis=(-2, -1))


@njit(inline="always")
def _max_or_nan(x: float, y: float) -> float:
    return x if x > y or x != x else y  # np.maximum's: a NaN wins


@njit(inline="always")
def _min_or_nan(x: float, y: float) -> float:
    return x if x < y or x != x else y  # np.minimum's: a NaN wins


@njit(cache=True, nogil=True)
def _footprints_gap(a: NDArray[np.float64], b: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """``out[k]``: :func:`boxes_gap`'s arithmetic, in its order, minimised over the pairs of ``a[k]`` ``(na, 6)``
    and ``b[k]`` ``(nb, 6)`` (so equal to the numpy expression bit for bit)."""
    for k in range(a.shape[0]):
        best = np.inf
        for i in range(a.shape[1]):
            cxa, cya, ca, sa, hxa, hya = a[k, i, 0], a[k, i, 1], a[k, i, 2], a[k, i, 3], a[k, i, 4], a[k, i, 5]
            for j in range(b.shape[1]):
                dx, dy = b[k, j, 0] - cxa, b[k, j, 1] - cya
                cb, sb, hxb, hyb = b[k, j, 2], b[k, j, 3], b[k, j, 4], b[k, j, 5]
                cos_d = abs(ca * cb + sa * sb)
                sin_d = abs(ca * sb - sa * cb)
                gap = abs(dx * ca + dy * sa) - (hxa + hxb * cos_d + hyb * sin_d)
                gap = _max_or_nan(gap, abs(-dx * sa + dy * ca) - (hya + hxb * sin_d + hyb * cos_d))
                gap = _max_or_nan(gap, abs(dx * cb + dy * sb) - (hxb + hxa * cos_d + hya * sin_d))
                gap = _max_or_nan(gap, abs(-dx * sb + dy * cb) - (hyb + hxa * sin_d + hya * cos_d))
                best = _min_or_nan(best, gap)
        out[k] = best


def footprints_gap(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """The separating-axis gap (m, :func:`boxes_gap`) between placed footprints: the smallest over their boxes'
    pairs.  ``a`` ``(..., na, 6)``, ``b`` ``(..., nb, 6)``; returns the broadcast leading shape.

    Equal bit for bit to ``np.min(boxes_gap(a[..., :, None, :], b[..., None, :, :]), axis=(-2, -1))``, in a
    compiled loop (numba): the collision guard asks it four times per car and control period for a handful of
    boxes, where numpy's per-operation overhead was a fifth of a trial's time."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape[-2] == 0 or b.shape[-2] == 0:
        raise ValueError("footprints_gap: a footprint without boxes has no gap")
    lead = np.broadcast_shapes(a.shape[:-2], b.shape[:-2])
    # fresh C-contiguous, writeable copies: one signature for the kernel (a read-only view would compile another)
    full_a, full_b = np.empty(lead + a.shape[-2:]), np.empty(lead + b.shape[-2:])
    full_a[...], full_b[...] = a, b
    out = np.empty(int(np.prod(lead, dtype=np.int64)))
    _footprints_gap(full_a.reshape(-1, a.shape[-2], 6), full_b.reshape(-1, b.shape[-2], 6), out)
    return out.reshape(lead)


def bounding_circles(placed: ArrayLike) -> NDArray[np.float64]:
    """A circle ``(x, y, radius)`` (m) holding each placed footprint ``(..., nb, 6)``: centred on its boxes' mean
    centre, out to its farthest corner.  Boxes that are all NaN (a block not on the bumper) are left out."""
    placed = np.asarray(placed, dtype=float)
    real = ~np.isnan(placed[..., CX])
    count = np.maximum(real.sum(axis=-1), 1)
    cx = np.where(real, placed[..., CX], 0.0).sum(axis=-1) / count
    cy = np.where(real, placed[..., CY], 0.0).sum(axis=-1) / count
    reach = np.hypot(placed[..., CX] - cx[..., None], placed[..., CY] - cy[..., None])
    reach = reach + np.hypot(placed[..., HX], placed[..., HY])
    return np.stack([cx, cy, np.where(real, reach, 0.0).max(axis=-1)], axis=-1)


def could_overlap(a: ArrayLike, b: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Whether footprints in :func:`bounding_circles` ``a`` and ``b`` ``(..., 3)`` may overlap at ``tol`` in
    :func:`footprints_overlap`'s sense; False only where they cannot, so a pre-filter on it changes no result.

    The separating-axis gap is a lower bound on the distance, not the distance: along each of a box's two axes
    the circles' gap is at least their centres' distance projected on it less both radii, and one of two
    perpendicular axes takes at least ``1/sqrt(2)`` of any distance.  So the boxes' gap is at least
    ``d / sqrt(2) - r_a - r_b``, and they cannot overlap (gap < -tol) where that is at least ``-tol``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    d = np.hypot(b[..., 0] - a[..., 0], b[..., 1] - a[..., 1])
    return d / math.sqrt(2.0) - a[..., 2] - b[..., 2] < -tol + 1e-9  # 1e-9: round-off on the safe side


def footprints_hit_discs(placed: ArrayLike, discs: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Whether placed footprints ``(..., nb, 6)`` overlap discs ``(m, 3)`` (centre x, y and radius, m): ``(..., m)``.

    A box and a disc overlap when the disc's centre is nearer the box than its radius less ``tol`` (the exact
    test, in the box's frame: the centre clamped onto the box).  Boxes that are all NaN (a block not on the
    bumper) overlap nothing.  Discs are CL-CBS's obstacles (points grown by ``obsRadius``).
    """
    p = np.asarray(placed, dtype=float)[..., :, None, :]  # (..., nb, 1, 6)
    d = np.asarray(discs, dtype=float).reshape(-1, 3)
    dx, dy = d[:, 0] - p[..., CX], d[:, 1] - p[..., CY]  # (..., nb, m)
    u = np.abs(p[..., COS] * dx + p[..., SIN] * dy) - p[..., HX]
    v = np.abs(-p[..., SIN] * dx + p[..., COS] * dy) - p[..., HY]
    gap = np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0))
    with np.errstate(invalid="ignore"):
        hits = gap < d[:, 2] - tol
    return np.any(hits, axis=-2)


def pairwise_overlap(placed: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Symmetric ``(n, n)`` matrix of overlaps among ``n`` placed footprints ``(n, nb, 6)``; False diagonal."""
    placed = np.asarray(placed, dtype=float)
    hits = footprints_overlap(placed[:, None], placed[None, :], tol)
    np.fill_diagonal(hits, False)
    return hits


def footprint_inside(placed: ArrayLike, rect: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Whether placed footprints ``(..., nb, 6)`` lie wholly inside the axis-aligned ``rect``.

    ``rect`` is ``[x_min, y_min, x_max, y_max]``; corners up to ``tol`` outside
    the boundary count as inside.
    """
    cx, cy, ex, ey = _world_extents(placed)
    x0, y0, x1, y1 = (float(v) for v in np.asarray(rect, dtype=float).reshape(4))
    ok = (cx - ex >= x0 - tol) & (cx + ex <= x1 + tol) & (cy - ey >= y0 - tol) & (cy + ey <= y1 + tol)
    return np.all(ok, axis=-1)


def arena_clearance(placed: ArrayLike, rect: ArrayLike) -> NDArray[np.float64]:
    """How far placed footprints ``(..., nb, 6)`` are inside the axis-aligned ``rect`` ``[x_min, y_min, x_max,
    y_max]`` (m): the least distance of any of their boxes' corners to an edge, ``(...)``; negative outside."""
    cx, cy, ex, ey = _world_extents(placed)
    x0, y0, x1, y1 = (float(v) for v in np.asarray(rect, dtype=float).reshape(4))
    sides = np.stack([cx - ex - x0, x1 - (cx + ex), cy - ey - y0, y1 - (cy + ey)], axis=-1)
    return np.asarray(sides.min(axis=(-2, -1)), dtype=np.float64)


def _world_extents(
    placed: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Placed boxes' centres and the half-extents of their world-axis bounding boxes: ``cx, cy, ex, ey``."""
    p = np.asarray(placed, dtype=float)
    ac, as_ = np.abs(p[..., COS]), np.abs(p[..., SIN])
    ex = ac * p[..., HX] + as_ * p[..., HY]
    ey = as_ * p[..., HX] + ac * p[..., HY]
    return p[..., CX], p[..., CY], ex, ey
