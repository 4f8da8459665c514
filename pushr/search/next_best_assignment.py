"""Assignments in order of increasing cost: Murty's (Lawler's) partitioning.

:func:`assignments_in_order` lazily yields every assignment of a cost matrix
(rows: agents, columns: tasks, ``inf``: forbidden) with min(rows, cols) pairs,
cheapest first.  Each partition of the solution space fixes some pairs and
forbids others; its best member is found by ``scipy.optimize.linear_sum_assignment``.
Ties are broken deterministically (by the order partitions are created).
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

Pair = tuple[int, int]


@dataclass(frozen=True)
class Assignment:
    """A set of (agent, task) pairs and its total cost."""

    cost: float
    pairs: tuple[Pair, ...]  # sorted by agent

    def task_of(self, n_agents: int) -> tuple[int | None, ...]:
        """Per agent, its task index or None."""
        tasks: list[int | None] = [None] * n_agents
        for a, t in self.pairs:
            tasks[a] = t
        return tuple(tasks)


def _solve(cost: NDArray[np.float64], forced: tuple[Pair, ...], forbidden: frozenset[Pair]) -> Assignment | None:
    """Best assignment containing every ``forced`` pair and no ``forbidden`` one (None if none exists)."""
    n, m = cost.shape
    k = min(n, m)
    rows = [r for r in range(n) if r not in {a for a, _ in forced}]
    cols = [c for c in range(m) if c not in {t for _, t in forced}]
    total = float(sum(cost[a, t] for a, t in forced))
    pairs = list(forced)
    need = k - len(forced)
    if need > 0:
        sub = cost[np.ix_(rows, cols)].copy()
        for a, t in forbidden:
            if a in rows and t in cols:
                sub[rows.index(a), cols.index(t)] = math.inf
        finite = np.isfinite(sub)
        if not finite.any():
            return None
        big = (np.abs(sub[finite]).max() + 1.0) * (k + 1) + 1.0  # larger than any feasible total
        r_idx, c_idx = linear_sum_assignment(np.where(finite, sub, big))
        if len(r_idx) < need or not finite[r_idx, c_idx].all():
            return None
        pairs += [(rows[r], cols[c]) for r, c in zip(r_idx, c_idx, strict=True)]
        total += float(sub[r_idx, c_idx].sum())
    return Assignment(total, tuple(sorted(pairs)))


def assignments_in_order(cost: ArrayLike) -> Iterator[Assignment]:
    """Every assignment of ``cost`` (agents x tasks) in non-decreasing total cost.

    An assignment has min(agents, tasks) pairs: with more agents than tasks some
    agents get none, with more tasks than agents some tasks are left.  Yields
    nothing when no assignment avoids the ``inf`` entries.
    """
    c = np.asarray(cost, dtype=float)
    if c.ndim != 2:
        raise ValueError("cost must be a 2-D matrix")
    if c.size == 0:
        return
    counter = itertools.count()
    first = _solve(c, (), frozenset())
    if first is None:
        return
    heap: list[tuple[float, int, Assignment, tuple[Pair, ...], frozenset[Pair]]] = [
        (first.cost, next(counter), first, (), frozenset())
    ]
    while heap:
        _, _, best, forced, forbidden = heapq.heappop(heap)
        yield best
        # Partition the rest of this node's space on the pairs that are not forced yet.
        free = [p for p in best.pairs if p not in forced]
        for i, pair in enumerate(free):
            child_forced = forced + tuple(free[:i])
            child_forbidden = forbidden | {pair}
            child = _solve(c, child_forced, child_forbidden)
            if child is not None:
                heapq.heappush(heap, (child.cost, next(counter), child, child_forced, child_forbidden))
