"""CL-CBS body constraints, and their evaluation in the low-level search.

Times are half-step sample indices q (time = q * dt / 2): the planner checks
every state and every half step.  Two kinds:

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

Boxes are stored as tuples so constraints are hashable.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

FOREVER = 10**9  # a sample index meaning "from then on"

Constraint = tuple[Any, ...]
HitTest = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.bool_]]


def as_tuple(boxes: NDArray[np.float64]) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in boxes)


def moving(entries: Iterable[tuple[int, NDArray[np.float64]]]) -> Constraint:
    return ("moving", tuple((int(q), as_tuple(b)) for q, b in entries if len(b)))


def static(q_from: int, q_to: int, boxes: NDArray[np.float64]) -> Constraint:
    return ("static", int(q_from), int(q_to), as_tuple(boxes))


class ConstraintSet:
    """A robot's constraints, arranged for fast queries: static windows, and per-sample obstacle boxes."""

    def __init__(self, constraints: Iterable[Constraint]) -> None:
        self.static: list[tuple[int, int, NDArray[np.float64]]] = []
        per_q: dict[int, list[NDArray[np.float64]]] = {}
        for c in sorted(constraints):
            if c[0] == "static":
                self.static.append((c[1], c[2], np.asarray(c[3], dtype=float).reshape(-1, 6)))
            else:
                for q, boxes in c[1]:
                    per_q.setdefault(q, []).append(np.asarray(boxes, dtype=float).reshape(-1, 6))
        self.moving: dict[int, NDArray[np.float64]] = {q: np.concatenate(v) for q, v in per_q.items()}
        self.moving_qs = np.array(sorted(self.moving), dtype=np.int64)
        self.last_q = max(
            [q_to for _, q_to, _ in self.static] + [int(self.moving_qs.max()) if len(self.moving_qs) else -1]
        )

    def __bool__(self) -> bool:
        return bool(self.static or self.moving)

    def hits(self, hit: HitTest, boxes: NDArray[np.float64], qs: NDArray[np.int64]) -> NDArray[np.bool_]:
        """Which footprints ``boxes`` (``(..., nb, 6)``, at samples ``qs``) violate a constraint."""
        qs = np.broadcast_to(qs, boxes.shape[:-2])
        out = np.zeros(qs.shape, dtype=bool)
        for q_from, q_to, c in self.static:
            window = (qs >= q_from) & (qs <= q_to)
            if window.any():
                out |= window & hit(boxes, c)
        if self.moving:
            present = np.isin(qs, self.moving_qs)
            for q in np.unique(qs[present]):
                rows = np.nonzero(qs == q)
                out[rows] |= hit(boxes[rows], self.moving[int(q)])
        return out

    def settle_q(self, hit: HitTest, boxes: NDArray[np.float64]) -> int:
        """The last sample at which resting with occupancy ``boxes`` for good violates a constraint (-1: none)."""
        last = -1
        for _, q_to, c in self.static:
            if q_to > last and bool(hit(boxes, c)):
                last = q_to
        for q in self.moving_qs[::-1]:
            if q <= last:
                break
            if bool(hit(boxes, self.moving[int(q)])):
                last = int(q)
                break
        return last
