"""What ends a trial as a failure: robots, pushed blocks and obstacles that overlap, and footprints leaving the arena.

Checked on the true state after every control period (for any plant), with the project's one footprint module
(:mod:`pushr.models.footprint`): car bodies, blocks (the one on a car's bumper touches that car by design: flush contact
is not an overlap), and the workspace's obstacles.  Shapes must interpenetrate by more than ``tol`` (default
1 mm) to count, so flush contact and round-off never do.

- ``collision``: two cars; a car and a block other than the one on its bumper; two blocks; a car or a block and
  an obstacle;
- ``arena``: a car's footprint, or a block, not wholly inside the arena.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushr.models.car import CarParams
from pushr.models.footprint import HX, HY, Footprint, footprint_inside, overlap_matrix
from pushr.models.scenario import Scenario

COLLISION_TOL = 1e-3  # m
_UNIT_SQUARE = Footprint.square(1.0)  # placed, then given each block's half side


@dataclass(frozen=True)
class Failure:
    """A failure event: ``kind`` is ``collision`` or ``arena``; ``detail`` names who (robot and block ids)."""

    t: float
    kind: str
    detail: str


class CollisionChecker:
    """Checks one world: ``robots`` and ``blocks`` ids, the car, the blocks' sides (m: one for all, or one per
    block ``(m,)``), the arena ``[x_min, y_min, x_max, y_max]`` and the obstacles as placed footprints ``(k, 1, 6)``."""

    def __init__(
        self,
        robots: tuple[str, ...],
        blocks: tuple[str, ...],
        car: CarParams,
        block_size: float | ArrayLike,
        arena: NDArray[np.float64],
        obstacles: NDArray[np.float64] | None = None,
        tol: float = COLLISION_TOL,
    ) -> None:
        self.robots, self.blocks = robots, blocks
        self.car_shape = Footprint.car(car)
        sizes = np.broadcast_to(np.asarray(block_size, dtype=float), (len(blocks),))
        self.block_halves = 0.5 * sizes  # (m,) m: each block's square, half side
        self.arena = np.asarray(arena, dtype=float)
        self.obstacles = np.zeros((0, 1, 6)) if obstacles is None else np.asarray(obstacles, dtype=float)
        self.tol = tol
        self.block_names = tuple(f"block {b}" for b in blocks)

    @classmethod
    def for_scenario(cls, scenario: Scenario, car: CarParams, tol: float = COLLISION_TOL) -> CollisionChecker:
        """The checker of a scenario's world: its robots, blocks (each at its size), arena and obstacles."""
        return cls(
            tuple(scenario.robot_ids),
            tuple(scenario.block_ids),
            car,
            np.array([b.size for b in scenario.blocks], dtype=float),
            scenario.workspace.arena.as_array(),
            scenario.workspace.placed_obstacles(),
            tol,
        )

    def check(
        self, t: float, car_poses: NDArray[np.float64], block_poses: NDArray[np.float64], contact: NDArray[np.int64]
    ) -> Failure | None:
        """The first failure in this state (or None): overlaps first, then the arena."""
        cars = self.car_shape.place(car_poses)[:, 0]  # (n, 6)
        blocks = _UNIT_SQUARE.place(block_poses)[:, 0] if len(block_poses) else np.zeros((0, 6))
        blocks[:, HX] = blocks[:, HY] = self.block_halves  # each block's square at its own size
        obstacles = self.obstacles[:, 0] if len(self.obstacles) else np.zeros((0, 6))
        n, m, k = len(cars), len(blocks), len(obstacles)
        # Every pair in one vectorized test (this runs every control period), then the first failure in the
        # order cars-cars, cars-blocks, blocks-blocks, cars-obstacles, blocks-obstacles.
        shapes = np.concatenate([cars, blocks, obstacles])
        hit = overlap_matrix(shapes, self.tol)
        if hit.any():
            pushed = np.flatnonzero(contact >= 0)
            hit[contact[pushed], n + pushed] = False  # a block on its own bumper touches it by design
            cc, cb, bb = hit[:n, :n], hit[:n, n : n + m], hit[n : n + m, n : n + m]
            np.fill_diagonal(cc, False)
            np.fill_diagonal(bb, False)
            if cc.any():
                i, j = np.argwhere(cc)[0]
                return Failure(t, "collision", f"{self.robots[i]} and {self.robots[j]}")
            if cb.any():
                i, j = np.argwhere(cb)[0]
                return Failure(t, "collision", f"{self.robots[i]} and block {self.blocks[j]}")
            if bb.any():
                i, j = np.argwhere(bb)[0]
                return Failure(t, "collision", f"blocks {self.blocks[i]} and {self.blocks[j]}")
            if k:
                for rows, names in ((hit[:n, n + m :], self.robots), (hit[n : n + m, n + m :], self.block_names)):
                    if rows.any():
                        i, j = np.argwhere(rows)[0]
                        return Failure(t, "collision", f"{names[i]} and obstacle {j}")
        inside = footprint_inside(shapes[: n + m, None], self.arena, self.tol)
        if not inside.all():
            i = int(np.argmin(inside))
            if i < n:
                return Failure(t, "arena", f"{self.robots[i]} left the arena")
            return Failure(t, "arena", f"block {self.blocks[i - n]} left the arena")
        return None
