"""The coarse 4-connected grid on which task assignment plans.

Cells are squares of side ``cell`` centred on the lattice points
``(xmin + i * cell, ymin + j * cell)`` of the workspace bounds, i = 0 .. nx - 1,
j = 0 .. ny - 1 (for the 4 m x 6 m bounds at 0.5 m: 9 x 13 cells, as upstream,
which put robots and blocks on the lattice at ``scale`` = 1 / cell).  A robot or
block maps to the cell containing its reference point (nearest lattice point,
clamped to the grid).  A cell is blocked when its square overlaps an obstacle.
Cells are numbered ``i * ny + j``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from pushr.models.footprint import Footprint, footprints_overlap
from pushr.models.workspace import Workspace

UNREACHABLE = -1


@dataclass(frozen=True)
class GridMap:
    """A 4-connected grid of ``nx`` x ``ny`` cells with some cells blocked."""

    nx: int
    ny: int
    blocked: frozenset[int] = frozenset()
    cell: float = 1.0
    origin: tuple[float, float] = (0.0, 0.0)
    _dist_cache: dict[int, NDArray[np.int64]] = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def from_workspace(cls, workspace: Workspace, cell: float = 0.5) -> GridMap:
        b = workspace.bounds
        nx = int(math.floor(b.width / cell + 1e-9)) + 1
        ny = int(math.floor(b.height / cell + 1e-9)) + 1
        blocked: set[int] = set()
        obstacles = workspace.placed_obstacles()
        if len(obstacles):
            square = Footprint.square(cell)
            xs, ys = np.meshgrid(b.xmin + cell * np.arange(nx), b.ymin + cell * np.arange(ny), indexing="ij")
            poses = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=-1)
            cells = square.place(poses)  # (n_cells, 1, 6)
            hits = footprints_overlap(cells[:, None], obstacles[None, :]).any(axis=1)
            blocked = {int(k) for k in np.flatnonzero(hits)}
        return cls(nx, ny, frozenset(blocked), cell, (b.xmin, b.ymin))

    @property
    def size(self) -> int:
        return self.nx * self.ny

    def index(self, i: int, j: int) -> int:
        return i * self.ny + j

    def coords(self, c: int) -> tuple[int, int]:
        return divmod(c, self.ny)

    def cell_of(self, x: float, y: float) -> int:
        """The cell containing world point (x, y) (clamped to the grid)."""
        i = min(max(int(round((x - self.origin[0]) / self.cell)), 0), self.nx - 1)
        j = min(max(int(round((y - self.origin[1]) / self.cell)), 0), self.ny - 1)
        return self.index(i, j)

    def centre(self, c: int) -> tuple[float, float]:
        i, j = self.coords(c)
        return (self.origin[0] + i * self.cell, self.origin[1] + j * self.cell)

    @cached_property
    def neighbours(self) -> tuple[tuple[int, ...], ...]:
        """Free 4-neighbours of every cell (blocked cells have none)."""
        out: list[tuple[int, ...]] = []
        for c in range(self.size):
            if c in self.blocked:
                out.append(())
                continue
            i, j = self.coords(c)
            adj = []
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                a, b = i + di, j + dj
                if 0 <= a < self.nx and 0 <= b < self.ny and self.index(a, b) not in self.blocked:
                    adj.append(self.index(a, b))
            out.append(tuple(adj))
        return tuple(out)

    def distances_to(self, target: int) -> NDArray[np.int64]:
        """Grid distance (moves) from every cell to ``target`` (BFS; UNREACHABLE = -1); cached."""
        cached = self._dist_cache.get(target)
        if cached is not None:
            return cached
        dist = np.full(self.size, UNREACHABLE, dtype=np.int64)
        if target not in self.blocked:
            dist[target] = 0
            queue = deque([target])
            nbrs = self.neighbours
            while queue:
                c = queue.popleft()
                d = dist[c] + 1
                for n in nbrs[c]:
                    if dist[n] == UNREACHABLE:
                        dist[n] = d
                        queue.append(n)
        self._dist_cache[target] = dist
        return dist

    def distance(self, a: int, b: int) -> int:
        return int(self.distances_to(b)[a])
