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

from pushr.models.footprint import Footprint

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
    """A static rectangular obstacle: centre (m), size along its own axes (m), yaw (rad)."""

    id: str
    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0

    @property
    def footprint(self) -> Footprint:
        return Footprint.rectangle(self.size[0], self.size[1])

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.center[0], self.center[1], self.yaw)

    def placed(self) -> NDArray[np.float64]:
        """The obstacle as a placed footprint ``(1, 6)`` (see :mod:`pushr.models.footprint`)."""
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
        """All obstacles as placed footprints ``(n_obstacles, 1, 6)`` (empty when none)."""
        if not self.obstacles:
            return np.zeros((0, 1, 6))
        return np.stack([o.placed() for o in self.obstacles])
