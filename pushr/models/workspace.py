"""The workspace: where reference points may be, where footprints must stay, obstacles.

The upstream scenario files bound only the reference points (robots start on
the boundary, blocks are delivered to corners), so a workspace has two
rectangles (docs/conventions.md): ``bounds`` for reference points (robot rear axles,
block centres) and ``arena`` for whole footprints, by default ``bounds`` grown
by 0.5 m on every side.  Both are axis-aligned, in world metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pushr.models.footprint import Footprint, footprints_hit_discs, footprints_overlap

DEFAULT_ARENA_MARGIN = 0.5  # m, arena = bounds grown by this on every side


@dataclass(frozen=True, slots=True)
class Rect:
    """An axis-aligned rectangle ``[xmin, xmax] x [ymin, ymax]`` (m)."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    def __post_init__(self) -> None:
        for name in ("xmin", "ymin", "xmax", "ymax"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if not (self.xmax > self.xmin and self.ymax > self.ymin):
            raise ValueError(f"rectangle {self.as_list()} must have xmax > xmin and ymax > ymin")

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        return self.ymax - self.ymin

    def as_list(self) -> list[float]:
        """``[xmin, ymin, xmax, ymax]``, the order used in files and JSON."""
        return [self.xmin, self.ymin, self.xmax, self.ymax]

    def as_array(self) -> NDArray[np.float64]:
        return np.array(self.as_list())

    def grown(self, margin: float) -> Rect:
        return Rect(self.xmin - margin, self.ymin - margin, self.xmax + margin, self.ymax + margin)

    def contains_point(self, x: float, y: float, tol: float = 1e-9) -> bool:
        return (self.xmin - tol <= x <= self.xmax + tol) and (self.ymin - tol <= y <= self.ymax + tol)

    def contains_rect(self, other: Rect, tol: float = 1e-9) -> bool:
        return self.contains_point(other.xmin, other.ymin, tol) and self.contains_point(other.xmax, other.ymax, tol)


@dataclass(frozen=True, slots=True)
class Obstacle:
    """A static obstacle: a rectangle (centre, m; size along its own axes, m; yaw, rad), or a disc of ``radius``
    (m) about its centre (CL-CBS's obstacles; :meth:`disc`), whose ``size`` is then its bounding square's."""

    id: str
    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0
    radius: float | None = None

    @classmethod
    def disc(cls, id: str, center: tuple[float, float], radius: float) -> Obstacle:
        """A disc obstacle of ``radius`` (m) about ``center`` (m)."""
        return cls(id, (float(center[0]), float(center[1])), (2.0 * radius, 2.0 * radius), 0.0, float(radius))

    @property
    def is_disc(self) -> bool:
        return self.radius is not None

    @property
    def footprint(self) -> Footprint:
        return Footprint.rectangle(self.size[0], self.size[1])

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.center[0], self.center[1], self.yaw)

    def placed(self) -> NDArray[np.float64]:
        """The obstacle as a placed footprint ``(1, 6)`` (see :mod:`pushr.models.footprint`); a disc's is its
        bounding square (conservative, for tests that take boxes only)."""
        return self.footprint.place(self.pose)


@dataclass(frozen=True, slots=True)
class Workspace:
    """Bounds for reference points, the arena for footprints, and static obstacles."""

    bounds: Rect
    arena: Rect
    obstacles: tuple[Obstacle, ...] = ()

    @classmethod
    def from_bounds(cls, bounds: Rect, arena: Rect | None = None, obstacles: tuple[Obstacle, ...] = ()) -> Workspace:
        """A workspace whose arena defaults to ``bounds`` grown by 0.5 m."""
        return cls(bounds, arena if arena is not None else bounds.grown(DEFAULT_ARENA_MARGIN), tuple(obstacles))

    def placed_obstacles(self) -> NDArray[np.float64]:
        """All obstacles as placed footprints ``(n_obstacles, 1, 6)`` (empty when none); discs as their bounding
        squares, so a test on these boxes alone is conservative (the simulators' collision test, the assignment
        grid).  The exact test of both kinds is :meth:`obstacle_hits`."""
        if not self.obstacles:
            return np.zeros((0, 1, 6))
        return np.stack([o.placed() for o in self.obstacles])

    @property
    def rectangles(self) -> tuple[Obstacle, ...]:
        return tuple(o for o in self.obstacles if not o.is_disc)

    @property
    def discs(self) -> tuple[Obstacle, ...]:
        return tuple(o for o in self.obstacles if o.is_disc)

    def placed_rectangles(self) -> NDArray[np.float64]:
        """The rectangular obstacles as placed footprints ``(n, 1, 6)``."""
        rects = self.rectangles
        return np.stack([o.placed() for o in rects]) if rects else np.zeros((0, 1, 6))

    def disc_array(self) -> NDArray[np.float64]:
        """The disc obstacles as rows ``(x, y, radius)`` (m), ``(m, 3)``."""
        return np.array([(*o.center, o.radius) for o in self.discs], dtype=float).reshape(-1, 3)

    def obstacle_hits(self, placed: NDArray[np.float64], tol: float = 1e-9) -> NDArray[np.bool_]:
        """Which obstacles each placed footprint ``(..., nb, 6)`` overlaps, exactly for both kinds: ``(...,
        n_obstacles)`` in :attr:`obstacles`' order."""
        placed = np.asarray(placed, dtype=float)
        out = np.zeros((*placed.shape[:-2], len(self.obstacles)), dtype=bool)
        is_disc = np.array([o.is_disc for o in self.obstacles], dtype=bool)
        if (~is_disc).any():
            rects = self.placed_rectangles()[:, 0]  # (n, 6)
            out[..., ~is_disc] = footprints_overlap(placed[..., None, :, :], rects[:, None, :], tol)
        if is_disc.any():
            out[..., is_disc] = footprints_hit_discs(placed, self.disc_array(), tol)
        return out
