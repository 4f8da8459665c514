"""What ends a trial as a failure: robots, pushed blocks and obstacles that overlap, and footprints leaving the arena.

Checked on the true state after every control period (for any plant), with the project's one footprint module
(:mod:`pushr.footprint`): car bodies, blocks (the one on a car's bumper touches that car by design: flush contact
is not an overlap), and the workspace's obstacles.  Shapes must interpenetrate by more than ``tol`` (default
1 mm) to count, so flush contact and round-off never do.

- ``collision``: two cars; a car and a block other than the one on its bumper; two blocks; a car or a block and
  an obstacle;
- ``arena``: a car's footprint, or a block, not wholly inside the arena.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..car import CarParams
from ..footprint import Footprint, boxes_overlap, footprint_inside

COLLISION_TOL = 1e-3  # m


@dataclass(frozen=True)
class Failure:
    """A failure event: ``kind`` is ``collision`` or ``arena``; ``detail`` names who (robot and block ids)."""

    t: float
    kind: str
    detail: str


class CollisionChecker:
    """Checks one world: ``robots`` and ``blocks`` ids, the car, the block side (m), the arena
    ``[x_min, y_min, x_max, y_max]`` and the obstacles as placed footprints ``(k, 1, 6)``."""

    def __init__(
        self,
        robots: tuple[str, ...],
        blocks: tuple[str, ...],
        car: CarParams,
        block_size: float,
        arena: NDArray[np.float64],
        obstacles: NDArray[np.float64] | None = None,
        tol: float = COLLISION_TOL,
    ) -> None:
        self.robots, self.blocks = robots, blocks
        self.car_shape = Footprint.car(car)
        self.block_shape = Footprint.square(block_size)
        self.arena = np.asarray(arena, dtype=float)
        self.obstacles = np.zeros((0, 1, 6)) if obstacles is None else np.asarray(obstacles, dtype=float)
        self.tol = tol

    def check(
        self, t: float, car_poses: NDArray[np.float64], block_poses: NDArray[np.float64], contact: NDArray[np.int64]
    ) -> Failure | None:
        """The first failure in this state (or None): overlaps first, then the arena."""
        cars = self.car_shape.place(car_poses)[:, 0]  # (n, 6)
        blocks = self.block_shape.place(block_poses)[:, 0] if len(block_poses) else np.zeros((0, 6))
        n, m, tol = len(cars), len(blocks), self.tol
        if n > 1:
            hit = boxes_overlap(cars[:, None], cars[None, :], tol)
            hit[np.arange(n), np.arange(n)] = False
            if hit.any():
                i, j = np.argwhere(hit)[0]
                return Failure(t, "collision", f"{self.robots[i]} and {self.robots[j]}")
        if m:
            hit = boxes_overlap(cars[:, None], blocks[None, :], tol)  # (n, m)
            hit[contact[contact >= 0], np.flatnonzero(contact >= 0)] = False  # a block on its own bumper
            if hit.any():
                i, j = np.argwhere(hit)[0]
                return Failure(t, "collision", f"{self.robots[i]} and block {self.blocks[j]}")
            if m > 1:
                hit = boxes_overlap(blocks[:, None], blocks[None, :], tol)
                hit[np.arange(m), np.arange(m)] = False
                if hit.any():
                    i, j = np.argwhere(hit)[0]
                    return Failure(t, "collision", f"blocks {self.blocks[i]} and {self.blocks[j]}")
        if len(self.obstacles):
            obstacles = self.obstacles[:, 0]
            for shapes, names in ((cars, self.robots), (blocks, tuple(f"block {b}" for b in self.blocks))):
                if len(shapes):
                    hit = boxes_overlap(shapes[:, None], obstacles[None, :], tol)
                    if hit.any():
                        i, j = np.argwhere(hit)[0]
                        return Failure(t, "collision", f"{names[i]} and obstacle {j}")
        inside = footprint_inside(cars[:, None], self.arena, tol)
        if not inside.all():
            return Failure(t, "arena", f"{self.robots[int(np.argmin(inside))]} left the arena")
        if m:
            inside = footprint_inside(blocks[:, None], self.arena, tol)
            if not inside.all():
                return Failure(t, "arena", f"block {self.blocks[int(np.argmin(inside))]} left the arena")
        return None
