"""CL-CBS body constraints, and their evaluation in the low-level search.

Times are sample indices q (time = q * dt / SAMPLES_PER_STEP): the planner
checks every state and the quarter steps in between.  Two kinds:

- ``("moving", ((q, boxes), ...))``: do not overlap these placed boxes at these
  samples -- the other robot's occupancy along its trajectory during a window
  after the conflict.  (CL-CBS forbids the other robot's pose *at the conflict
  time* for the whole window; the constrained robot then slides along by a few
  centimetres per iteration while the other keeps moving into it.  Forbidding
  the other robot's actual motion makes waiting or passing behind it the
  resolution, usually in one iteration.  Neither form is a complete CBS
  constraint -- both depend on the other robot's current path -- which CL-CBS
  accepts for speed, and so does this.)
- ``("static", q_from, q_to, boxes)``: do not overlap these boxes from q_from
  to q_to -- a robot that has finished and stays, or a delivered block.

Boxes are stored as tuples so constraints are hashable.  :class:`ConstraintSet`
answers "which of these footprints at these samples violate a constraint" for
many queries at once with one vectorized overlap test.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.models.footprint import footprints_overlap
from pushr.planning.collision_kernel import CELL_OFFSET, CELL_SPAN, overlapping_rows, violated_rows

FOREVER = 10**9  # a sample index meaning "from then on"
_NO_ROWS = np.zeros(0, dtype=np.int64)

Constraint = tuple[Any, ...]


def as_tuple(boxes: NDArray[np.float64]) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in boxes)


def moving(entries: Iterable[tuple[int, NDArray[np.float64]]]) -> Constraint:
    return ("moving", tuple((int(q), as_tuple(b)) for q, b in entries if len(b)))


def static(q_from: int, q_to: int, boxes: NDArray[np.float64]) -> Constraint:
    return ("static", int(q_from), int(q_to), as_tuple(boxes))


def _radius(boxes: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.hypot(boxes[..., 4], boxes[..., 5])


class ConstraintSet:
    """A robot's constraints arranged for vectorized queries.

    Every constraint box becomes a row with its sample window [q_from, q_to]
    (a moving entry's window is its single sample).
    """

    def __init__(self, constraints: Iterable[Constraint]) -> None:
        rows: list[tuple[int, int, tuple[float, ...]]] = []
        for c in sorted(constraints):
            if c[0] == "static":
                rows += [(c[1], c[2], box) for box in c[3]]
            else:
                rows += [(q, q, box) for q, boxes in c[1] for box in boxes]
        self.q_from = np.array([r[0] for r in rows], dtype=np.int64)
        self.q_to = np.array([r[1] for r in rows], dtype=np.int64)
        self.boxes = np.array([r[2] for r in rows], dtype=float).reshape(-1, 6)
        self.radii = _radius(self.boxes)
        self.last_q = int(self.q_to.max()) if len(rows) else -1
        ending = self.q_to[self.q_to < FOREVER]
        self.last_change_q = int(ending.max()) if len(ending) else -1  # after this sample nothing goes away
        # Rows of one sample (the moving constraints' entries, most rows at scale) are bucketed by sample and by a
        # square cell of their box's centre, and found by binary search on that key: a query looks only at its own
        # sample's rows in the cells near it.  Rows with longer windows are few, and compared with every query.
        single = self.q_from == self.q_to
        self._cell = max(2.0 * float(self.radii.max()) if len(rows) else 1.0, 1e-3)  # m
        keys = self._keys(self.q_from[single], self.boxes[single, :2], 0, 0)
        order = np.argsort(keys, kind="stable")
        self._single = np.flatnonzero(single)[order].astype(np.int64)
        self._single_key = keys[order]
        self._windows = np.flatnonzero(~single).astype(np.int64)
        # Every row by its cell alone (whatever its time), for the questions of where, not when.
        cell_keys = self._keys(np.zeros(len(rows), dtype=np.int64), self.boxes[:, :2], 0, 0)
        self._by_cell = np.argsort(cell_keys, kind="stable").astype(np.int64)
        self._delivered: dict[bytes, NDArray[np.int64]] = {}
        self._cell_key = cell_keys[self._by_cell]

    def _keys(self, q: NDArray[np.int64], xy: NDArray[np.float64], dx: int, dy: int) -> NDArray[np.int64]:
        """The (sample, cell) key of points ``xy`` ``(n, 2)`` at samples ``q``, their cell moved by (dx, dy)."""
        c = np.floor(np.asarray(xy, dtype=float) / self._cell).astype(np.int64) + CELL_OFFSET
        return (np.asarray(q, dtype=np.int64) * CELL_SPAN + c[:, 0] + dx) * CELL_SPAN + c[:, 1] + dy

    def __bool__(self) -> bool:
        return len(self.boxes) > 0

    def _reach_cells(self, reach: float) -> int:
        """How many cells around a footprint's own may hold a row it overlaps (footprint ``reach`` m)."""
        return int(math.ceil((reach + float(self.radii.max())) / self._cell))

    def _delivered_rows(self, delivered: NDArray[np.float64] | None) -> NDArray[np.int64]:
        """The rows that a robot's delivered blocks ``(k, 6)`` overlap (remembered per set of blocks: a search asks
        with the same few sets at every expansion)."""
        if delivered is None or not len(delivered):
            return _NO_ROWS
        key = delivered.tobytes()
        rows = self._delivered.get(key)
        if rows is None:
            rows = self._delivered[key] = np.flatnonzero(footprints_overlap(delivered, self.boxes[:, None, :]))
        return rows

    def violated(
        self,
        footprints: NDArray[np.float64],
        q: NDArray[np.int64],
        reach: float,
        delivered: NDArray[np.float64] | None = None,
    ) -> NDArray[np.bool_]:
        """Which queries violate a constraint.

        ``footprints`` ``(E, nb, 6)``: a robot's placed footprint per query; ``q`` ``(E,)`` their samples;
        ``reach``: the footprint's bounding radius about its first box's centre; ``delivered`` ``(k, 6)``:
        the robot's delivered blocks (static, part of its occupancy at every query).
        """
        out = np.zeros(len(q), dtype=bool)
        if not len(self.boxes) or not len(q):
            return out
        violated_rows(
            np.ascontiguousarray(footprints, dtype=np.float64),
            np.ascontiguousarray(q, dtype=np.int64),
            float(reach),
            self.boxes,
            self.radii,
            self.q_from,
            self.q_to,
            self._single_key,
            self._single,
            self._windows,
            self._delivered_rows(delivered),
            self._cell,
            self._reach_cells(reach),
            out,
        )
        return out

    def overlapping_windows(
        self, footprints: NDArray[np.float64], reach: float, delivered: NDArray[np.float64] | None = None
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """Where, whatever the time: ``(index, q_from, q_to)`` of every (footprint, row) pair that overlaps --
        footprint ``index`` of ``footprints`` ``(E, nb, 6)`` is violated at any sample in ``[q_from, q_to]`` --
        and, with ``delivered`` blocks ``(k, 6)`` (part of every query's occupancy), each row they overlap paired
        with every footprint.  So :meth:`violated` of footprint i at sample q is whether some pair with index i
        has q in its window."""
        if not len(self.boxes) or not len(footprints):
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        e, r = overlapping_rows(
            np.ascontiguousarray(footprints, dtype=np.float64),
            float(reach),
            self.boxes,
            self.radii,
            self._cell_key,
            self._by_cell,
            self._delivered_rows(delivered),
            self._cell,
            self._reach_cells(reach),
        )
        return e, self.q_from[r], self.q_to[r]

    def settle_q(self, footprint: NDArray[np.float64], delivered: NDArray[np.float64] | None = None) -> int:
        """The last sample at which resting with ``footprint`` ``(nb, 6)`` for good violates a constraint (-1: none)."""
        if not len(self.boxes):
            return -1
        hit = footprints_overlap(footprint, self.boxes[:, None, :])
        if delivered is not None and len(delivered):
            hit |= footprints_overlap(delivered, self.boxes[:, None, :])
        return int(self.q_to[hit].max()) if hit.any() else -1
