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

from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.models.footprint import footprints_overlap

FOREVER = 10**9  # a sample index meaning "from then on"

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

    def __bool__(self) -> bool:
        return len(self.boxes) > 0

    def _pairs(self, q: NDArray[np.int64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(query, row) index pairs whose sample falls in the row's window."""
        inside = (q[:, None] >= self.q_from[None, :]) & (q[:, None] <= self.q_to[None, :])
        e, r = np.nonzero(inside)
        return e, r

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
        e, r = self._pairs(np.asarray(q, dtype=np.int64))
        if not len(e):
            return out
        if delivered is not None and len(delivered):
            blocked = footprints_overlap(delivered, self.boxes[:, None, :])  # rows hit by the delivered blocks
            out[e[blocked[r]]] = True
        gap = np.hypot(*(footprints[e, 0, :2] - self.boxes[r, :2]).T)
        near = gap < reach + self.radii[r]
        e, r = e[near], r[near]
        if len(e):
            hit = footprints_overlap(footprints[e], self.boxes[r][:, None, :])
            out[e[hit]] = True
        return out

    def settle_q(self, footprint: NDArray[np.float64], delivered: NDArray[np.float64] | None = None) -> int:
        """The last sample at which resting with ``footprint`` ``(nb, 6)`` for good violates a constraint (-1: none)."""
        if not len(self.boxes):
            return -1
        hit = footprints_overlap(footprint, self.boxes[:, None, :])
        if delivered is not None and len(delivered):
            hit |= footprints_overlap(delivered, self.boxes[:, None, :])
        return int(self.q_to[hit].max()) if hit.any() else -1
