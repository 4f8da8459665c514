"""Footprints as unions of oriented rectangles, and fast collision tests.

A :class:`Footprint` is a union of boxes given in the body frame of a pose
(origin at the rear-axle centre for a car, at the centre for a block).  Placed
at world poses it yields corner arrays of shape ``(..., n_boxes, 4, 2)``,
corners ordered counter-clockwise.  The tests below work on such arrays and
broadcast over any leading dimensions, so a planner can check a whole batch of
candidate states, or all pairs of robots, in one numpy call.

Semantics of contact: two shapes *overlap* only if they interpenetrate by more
than ``tol`` metres along every separating-axis direction; shapes that merely
touch (a bumper flush against a block face) do not overlap.  Containment in a
rectangle allows the boundary, with the same tolerance.

This module is the project's single footprint primitive: the scenario
validator, the planners, the plan checker and the simulators all use it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .car import CarParams
from .pose import transform_points

DEFAULT_TOL = 1e-9

Box = tuple[float, float, float, float]  # (x_min, x_max, y_min, y_max), body frame, metres


def box_corners(box: Box) -> NDArray[np.float64]:
    """Corners ``(4, 2)`` of a body-frame box, counter-clockwise from (x_min, y_min)."""
    x0, x1, y0, y1 = box
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


@dataclass(frozen=True)
class Footprint:
    """A union of body-frame boxes ``(x_min, x_max, y_min, y_max)`` in metres."""

    boxes: tuple[Box, ...]
    _body_corners: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        boxes = tuple(tuple(float(v) for v in b) for b in self.boxes)
        if not boxes:
            raise ValueError("a footprint needs at least one box")
        for b in boxes:
            if len(b) != 4 or not (b[1] > b[0] and b[3] > b[2]):
                raise ValueError(f"footprint box {b!r} must be (x_min, x_max, y_min, y_max) with positive size")
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "_body_corners", np.stack([box_corners(b) for b in boxes]))

    # ---- constructors -------------------------------------------------
    @classmethod
    def car(cls, car: CarParams | None = None) -> "Footprint":
        """The car body: ``[-rear_overhang, front] x [-width/2, width/2]``."""
        car = car or CarParams()
        half = 0.5 * car.width
        return cls(((-car.rear_overhang, car.front, -half, half),))

    @classmethod
    def car_pushing(cls, car: CarParams | None = None, block_size: float = 0.1, lateral_offset: float = 0.0) -> "Footprint":
        """The car body plus a cube of side ``block_size`` flush on its bumper.

        ``lateral_offset`` (m) shifts the block's centre along the bumper, +y = left.
        """
        car = car or CarParams()
        half = 0.5 * block_size
        block = (car.front, car.front + block_size, lateral_offset - half, lateral_offset + half)
        return cls(cls.car(car).boxes + (block,))

    @classmethod
    def rectangle(cls, length: float, width: float) -> "Footprint":
        """A rectangle centred on the pose's origin, ``length`` along body x."""
        return cls(((-0.5 * length, 0.5 * length, -0.5 * width, 0.5 * width),))

    @classmethod
    def square(cls, size: float) -> "Footprint":
        """A square of side ``size`` centred on the pose's origin (a block)."""
        return cls.rectangle(size, size)

    # ---- placement ------------------------------------------------------
    @property
    def body_corners(self) -> NDArray[np.float64]:
        """Body-frame corners ``(n_boxes, 4, 2)``."""
        return self._body_corners

    @property
    def bounding_radius(self) -> float:
        """Largest distance (m) of any corner from the body origin."""
        return float(np.max(np.linalg.norm(self._body_corners, axis=-1)))

    def corners(self, poses: ArrayLike) -> NDArray[np.float64]:
        """World corners ``(..., n_boxes, 4, 2)`` of the footprint at poses ``(..., 3)``."""
        poses = np.asarray(poses, dtype=float)
        return transform_points(poses[..., None, :], self._body_corners)


# ---- rectangle primitives ------------------------------------------------------
def _axes(corners: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit edge normals ``(..., 2, 2)`` of rectangles ``(..., 4, 2)``.

    For a rectangle the two edge directions are each other's normals, so the
    edge directions themselves are the separating-axis candidates.
    """
    edges = np.stack([corners[..., 1, :] - corners[..., 0, :], corners[..., 3, :] - corners[..., 0, :]], axis=-2)
    return edges / np.linalg.norm(edges, axis=-1, keepdims=True)


def rectangles_overlap(a: ArrayLike, b: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Whether rectangles ``a`` and ``b`` (``(..., 4, 2)`` corners) interpenetrate by more than ``tol``.

    Separating-axis test on the four edge normals; leading dimensions broadcast.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a, b = np.broadcast_arrays(a, b)
    axes = np.concatenate([_axes(a), _axes(b)], axis=-2)  # (..., 4, 2)
    proj_a = np.einsum("...kd,...cd->...kc", axes, a)  # (..., 4 axes, 4 corners)
    proj_b = np.einsum("...kd,...cd->...kc", axes, b)
    depth = np.minimum(proj_a.max(-1), proj_b.max(-1)) - np.maximum(proj_a.min(-1), proj_b.min(-1))
    return np.all(depth > tol, axis=-1)


def footprints_overlap(a: ArrayLike, b: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Whether placed footprints overlap: any box of ``a`` with any box of ``b``.

    ``a`` is ``(..., na, 4, 2)`` and ``b`` is ``(..., nb, 4, 2)`` (from
    :meth:`Footprint.corners`); returns a boolean array of the broadcast
    leading shape.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    pairs = rectangles_overlap(a[..., :, None, :, :], b[..., None, :, :, :], tol)
    return np.any(pairs, axis=(-2, -1))


def pairwise_overlap(corners: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Symmetric ``(n, n)`` matrix of overlaps among ``n`` placed footprints ``(n, nb, 4, 2)``.

    The diagonal is False.
    """
    corners = np.asarray(corners, dtype=float)
    hits = footprints_overlap(corners[:, None], corners[None, :], tol)
    np.fill_diagonal(hits, False)
    return hits


def inside_rect(corners: ArrayLike, rect: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Whether every corner of ``(..., k, 2)`` lies in the axis-aligned ``rect``.

    ``rect`` is ``[x_min, y_min, x_max, y_max]``; points up to ``tol`` outside
    the boundary count as inside.  Pass footprint corners reshaped to
    ``(..., n_boxes * 4, 2)``, or use :func:`footprint_inside`.
    """
    corners = np.asarray(corners, dtype=float)
    x0, y0, x1, y1 = (float(v) for v in np.asarray(rect, dtype=float).reshape(4))
    x, y = corners[..., 0], corners[..., 1]
    ok = (x >= x0 - tol) & (x <= x1 + tol) & (y >= y0 - tol) & (y <= y1 + tol)
    return np.all(ok, axis=-1)


def footprint_inside(corners: ArrayLike, rect: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
    """Whether placed footprints ``(..., nb, 4, 2)`` lie wholly inside ``rect``."""
    corners = np.asarray(corners, dtype=float)
    flat = corners.reshape(corners.shape[:-3] + (-1, 2))
    return inside_rect(flat, rect, tol)
