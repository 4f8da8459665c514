"""A*-epsilon (focal search): bounded-suboptimal single-agent search.

OPEN holds the frontier ordered by f = g + h; FOCAL holds the frontier nodes
with f <= w * f_min, ordered by a secondary "focal" heuristic (in multi-agent
search: the number of conflicts with the other agents' paths), then by f.
Expanding from FOCAL returns a path of cost <= w * optimal; with w = 1 this is
plain A* with conflict-aware tie breaking.  ``lower_bound`` of the result is
f_min when the goal was taken, a lower bound on the optimal cost (ECBS uses it).

The search is written once against :class:`SearchProblem`; domains (the grid of
task assignment, tests' plain MAPF) plug in.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Hashable, Iterable
from dataclasses import dataclass, field
from typing import Generic, Protocol, TypeVar

S = TypeVar("S", bound=Hashable)


class SearchProblem(Protocol[S]):
    """What a domain provides to :func:`focal_astar`."""

    def start(self) -> S: ...

    def heuristic(self, state: S) -> float:
        """Admissible estimate of the cost to a goal."""
        ...

    def is_goal(self, state: S) -> bool: ...

    def successors(self, state: S) -> Iterable[tuple[S, float]]:
        """(next state, step cost) pairs; invalid states are not returned."""
        ...

    def focal(self, parent: S, state: S) -> int:
        """Secondary cost of entering ``state`` from ``parent`` (e.g. conflicts created); >= 0."""
        ...


@dataclass
class SearchResult(Generic[S]):
    states: list[S]
    cost: float
    lower_bound: float
    expanded: int


@dataclass(eq=False)
class _Node(Generic[S]):
    state: S
    g: float
    f: float
    focal: int
    parent: _Node[S] | None
    alive: bool = True  # False once expanded or superseded by a cheaper path
    in_focal: bool = field(default=False)


class SearchExhausted(RuntimeError):
    """The search hit its expansion limit without an answer."""


def focal_astar(problem: SearchProblem[S], w: float = 1.0, max_expansions: int = 2_000_000) -> SearchResult[S] | None:
    """Search from ``problem.start()``; None when no goal is reachable.

    ``w >= 1`` is the suboptimality bound.  Raises :class:`SearchExhausted`
    after ``max_expansions`` expansions.
    """
    if w < 1.0:
        raise ValueError(f"w must be >= 1, got {w}")
    counter = itertools.count()
    start = problem.start()
    root = _Node(start, 0.0, problem.heuristic(start), 0, None)
    best: dict[S, _Node[S]] = {start: root}
    open_heap: list[tuple[float, int, _Node[S]]] = [(root.f, next(counter), root)]  # every live node, by f
    pending: list[tuple[float, int, _Node[S]]] = []  # live nodes not yet in FOCAL, by f
    focal_heap: list[tuple[int, float, float, int, _Node[S]]] = []  # by (focal, f, -g)
    f_min = root.f
    root.in_focal = True
    heapq.heappush(focal_heap, (0, root.f, -0.0, next(counter), root))
    expanded = 0
    tol = 1e-9

    while True:
        while open_heap and not open_heap[0][2].alive:
            heapq.heappop(open_heap)
        if not open_heap:
            return None
        new_f_min = open_heap[0][0]
        if new_f_min > f_min:
            f_min = new_f_min
        bound = w * f_min + tol
        while pending and pending[0][0] <= bound:
            _, _, node = heapq.heappop(pending)
            if node.alive and not node.in_focal:
                node.in_focal = True
                heapq.heappush(focal_heap, (node.focal, node.f, -node.g, next(counter), node))
        chosen: _Node[S] | None = None
        while focal_heap:
            candidate = heapq.heappop(focal_heap)[4]
            if candidate.alive:
                chosen = candidate
                break
        if chosen is None:  # only stale FOCAL entries: refill from OPEN's minimum
            continue
        node = chosen
        node.alive = False
        if problem.is_goal(node.state):
            states = []
            n: _Node[S] | None = node
            while n is not None:
                states.append(n.state)
                n = n.parent
            states.reverse()
            return SearchResult(states, node.g, f_min, expanded)
        expanded += 1
        if expanded > max_expansions:
            raise SearchExhausted(f"low-level search exceeded {max_expansions} expansions")
        for succ, step in problem.successors(node.state):
            g = node.g + step
            old = best.get(succ)
            if old is not None and old.g <= g:
                continue
            # A cheaper path: supersede the old node; a state already expanded is reopened by its new node.  (Expanding
            # from FOCAL may close a state with a suboptimal g; without reopening, OPEN's f_min would no
            # longer be a lower bound on the optimal cost, which ECBS relies on.)
            if old is not None:
                old.alive = False
            child = _Node(succ, g, g + problem.heuristic(succ), node.focal + problem.focal(node.state, succ), node)
            best[succ] = child
            heapq.heappush(open_heap, (child.f, next(counter), child))
            if child.f <= bound:
                child.in_focal = True
                heapq.heappush(focal_heap, (child.focal, child.f, -child.g, next(counter), child))
            else:
                heapq.heappush(pending, (child.f, next(counter), child))
