"""The holonomic-with-obstacles heuristic: shortest 8-connected grid distances around the scenario's obstacles.

A Dijkstra grid over the arena (``resolution`` m cells; a cell is blocked when
it lies wholly inside an obstacle (a rectangle or a disc), where the rear axle can never be) from
each goal, computed once per goal with ``scipy.sparse.csgraph.dijkstra``.  The
value is kept admissible: the grid distance exceeds the true shortest distance
by at most the octile factor (8-connected moves; 1.0824) plus a cell on each
end, so it is shrunk accordingly.  (Upstream truncated it to whole metres.)
Only used when the scenario has obstacles: without them the Dubins /
Reeds-Shepp length is never below it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from pushr.models.footprint import CX, CY
from pushr.models.workspace import Workspace

OCTILE = 1.0 / math.cos(math.pi / 8)  # worst ratio of an 8-connected grid path to the straight line: 1.0824


class HolonomicHeuristic:
    """Grid distances (m) from goals to every point of the arena, around the scenario's obstacles."""

    def __init__(self, workspace: Workspace, resolution: float = 0.1) -> None:
        a = workspace.arena
        self.res = resolution
        self.origin = (a.xmin, a.ymin)
        self.nx = int(math.ceil(a.width / resolution)) + 1
        self.ny = int(math.ceil(a.height / resolution)) + 1
        xs = a.xmin + resolution * np.arange(self.nx)
        ys = a.ymin + resolution * np.arange(self.ny)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        # A cell is blocked only when the whole cell lies inside one obstacle (its four corners do: obstacles are
        # convex), so no rear-axle position in a free cell's square is ever ruled out.
        half = 0.5 * resolution
        corners = [(gx + sx * half, gy + sy * half) for sx in (-1, 1) for sy in (-1, 1)]
        free = np.ones((self.nx, self.ny), dtype=bool)
        for box in workspace.placed_rectangles().reshape(-1, 6):
            c, s = box[2], box[3]
            inside = np.ones_like(free)
            for cx, cy in corners:
                dx, dy = cx - box[CX], cy - box[CY]
                u, v = c * dx + s * dy, -s * dx + c * dy
                inside &= (np.abs(u) < box[4]) & (np.abs(v) < box[5])
            free &= ~inside
        for x, y, radius in workspace.disc_array():
            inside = np.ones_like(free)
            for cx, cy in corners:
                inside &= np.hypot(cx - x, cy - y) < radius
            free &= ~inside
        self.free = free
        self.graph = self._graph(free)
        self._fields: dict[tuple[float, float], NDArray[np.float64]] = {}

    def _graph(self, free: NDArray[np.bool_]):
        idx = np.arange(self.nx * self.ny).reshape(self.nx, self.ny)
        rows, cols, weights = [], [], []
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            j0, j1 = (0, self.ny - dj) if dj >= 0 else (-dj, self.ny)
            a = idx[0 : self.nx - di, j0:j1].ravel()
            b = idx[di : self.nx, j0 + dj : j1 + dj].ravel()
            ok = free.ravel()[a] & free.ravel()[b]
            w = self.res * math.hypot(di, dj)
            rows += [a[ok], b[ok]]
            cols += [b[ok], a[ok]]
            weights += [np.full(int(ok.sum()), w)] * 2
        n = self.nx * self.ny
        return coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()

    def _cell(self, x: float, y: float) -> int:
        i = min(max(int(round((x - self.origin[0]) / self.res)), 0), self.nx - 1)
        j = min(max(int(round((y - self.origin[1]) / self.res)), 0), self.ny - 1)
        return i * self.ny + j

    def field(self, goal: tuple[float, ...]) -> NDArray[np.float64]:
        key = (round(float(goal[0]), 9), round(float(goal[1]), 9))
        cached = self._fields.get(key)
        if cached is None:
            cached = dijkstra(self.graph, indices=self._cell(goal[0], goal[1]))
            self._fields[key] = cached
        return cached

    def distance(self, goal: tuple[float, ...], pose: tuple[float, ...] | NDArray[np.float64]) -> float:
        """An admissible lower bound (m) on the rear axle's path length from ``pose`` to ``goal``."""
        d = self.field(goal)[self._cell(float(pose[0]), float(pose[1]))]
        if not math.isfinite(d):
            return math.inf
        return max(0.0, (d - 2.0 * self.res) / OCTILE)
