"""Conflict-based search over a forest of task assignments: CBS, ECBS and ECBS-TA in one loop.

The high level searches a forest: one root per assignment of tasks to agents,
made lazily in order of increasing assignment cost (:mod:`next_best_assignment`),
each root the start of a conflict tree.  A node holds every agent's path under
its constraints; expanding a node finds its first conflict and makes one child
per branch of it, replanning only the constrained agent.

- OPEN: every generated node; LB = the smallest node lower bound in OPEN, or
  the next ungenerated assignment's cost if smaller (every solution in a tree
  not yet made costs at least that), so roots are generated only when they
  could matter.
- FOCAL: the nodes of OPEN with cost <= w * LB, expanded fewest-conflicts
  first; the result costs at most w times the optimum over all assignments.
  With w = 1 this is CBS-TA (optimal); with a single assignment, (E)CBS.

Written once against :class:`MultiAgentDomain`; the grid domain of task
assignment and the tests' plain MAPF plug in.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Hashable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

P = TypeVar("P")  # a path
C = TypeVar("C", bound=Hashable)  # a constraint
T = TypeVar("T")  # a task
T_contra = TypeVar("T_contra", contravariant=True)

TOL = 1e-9


@dataclass(frozen=True)
class LowLevelPlan(Generic[P]):
    """A single agent's plan: its path, cost, a lower bound on its optimal cost, and search effort."""

    path: P
    cost: float
    lower_bound: float
    expanded: int


class MultiAgentDomain(Protocol[P, C, T_contra]):
    """What a domain provides to :func:`conflict_based_search`."""

    @property
    def num_agents(self) -> int: ...

    def plan(
        self,
        agent: int,
        tasks: Sequence[T_contra | None],
        constraints: frozenset[C],
        paths: Sequence[P | None],
        w: float,
    ) -> LowLevelPlan[P] | None:
        """Plan ``agent`` for its task ``tasks[agent]`` (None: no task) under ``constraints``.

        ``paths`` (the others' current paths, None where not planned yet) and
        ``tasks`` feed the focal heuristic.  None if infeasible."""
        ...

    def first_conflict(self, paths: Sequence[P], tasks: Sequence[T_contra | None]) -> Any | None: ...

    def branches(self, conflict: Any, tasks: Sequence[T_contra | None]) -> list[tuple[int, C]]:
        """The ways to resolve ``conflict``: (agent, new constraint) per child; every solution obeys one."""
        ...

    def count_conflicts(self, paths: Sequence[P], tasks: Sequence[T_contra | None]) -> int: ...


@dataclass(frozen=True)
class RootSpec(Generic[T]):
    """One assignment: per agent its task (or None), and the assignment's cost (a lower bound for its tree)."""

    cost: float
    tasks: tuple[T | None, ...]


@dataclass
class CBSResult(Generic[P, T]):
    tasks: tuple[T | None, ...]
    plans: tuple[LowLevelPlan[P], ...]
    cost: float
    lower_bound: float
    high_level_expanded: int
    low_level_expanded: int
    roots: int

    @property
    def paths(self) -> tuple[P, ...]:
        return tuple(p.path for p in self.plans)


@dataclass(eq=False)
class _Node(Generic[P, C, T]):
    tasks: tuple[T | None, ...]
    constraints: tuple[frozenset[C], ...]
    plans: tuple[LowLevelPlan[P], ...]
    cost: float
    lb: float
    conflicts: int
    id: int


class SearchLimit(RuntimeError):
    """The high-level search hit its node or time limit."""


def conflict_based_search(
    domain: MultiAgentDomain[P, C, T],
    roots: Iterable[RootSpec[T]],
    w: float = 1.0,
    max_high_level: int = 100_000,
    time_limit: float = 60.0,
) -> CBSResult[P, T] | None:
    """Bounded-suboptimal (``w``) conflict-free plans over the assignments ``roots`` (cheapest first).

    Returns None when no assignment admits a solution.  Raises :class:`SearchLimit`
    after ``max_high_level`` expansions or ``time_limit`` seconds.
    """
    if w < 1.0:
        raise ValueError(f"w must be >= 1, got {w}")
    deadline = time.monotonic() + time_limit
    n = domain.num_agents
    ids = itertools.count()
    pending: Iterator[RootSpec[T]] = iter(roots)
    next_root = next(pending, None)
    open_nodes: list[_Node[P, C, T]] = []
    low_level = 0
    high_level = 0
    n_roots = 0

    def make_root(spec: RootSpec[T]) -> _Node[P, C, T] | None:
        nonlocal low_level
        empty: frozenset[C] = frozenset()
        plans: list[LowLevelPlan[P]] = []
        paths: list[P | None] = [None] * n
        for agent in range(n):
            plan = domain.plan(agent, spec.tasks, empty, paths, w)
            if plan is None:
                return None
            low_level += plan.expanded
            plans.append(plan)
            paths[agent] = plan.path
        done = tuple(plans)
        return _node(spec.tasks, (empty,) * n, done)

    def _node(
        tasks: tuple[T | None, ...], constraints: tuple[frozenset[C], ...], plans: tuple[LowLevelPlan[P], ...]
    ) -> _Node[P, C, T]:
        return _Node(
            tasks,
            constraints,
            plans,
            cost=sum(p.cost for p in plans),
            lb=sum(p.lower_bound for p in plans),
            conflicts=domain.count_conflicts([p.path for p in plans], tasks),
            id=next(ids),
        )

    while True:
        # Make roots while the next assignment is cheaper than every open node's lower bound (a tie cannot
        # lower the bound, so equal-cost assignments wait until the current trees' bounds rise).
        while next_root is not None and (not open_nodes or next_root.cost < min(x.lb for x in open_nodes) - TOL):
            root = make_root(next_root)
            n_roots += 1
            if root is not None:
                open_nodes.append(root)
            next_root = next(pending, None)
        if not open_nodes:
            return None
        lower = min(x.lb for x in open_nodes)
        if next_root is not None:
            lower = min(lower, next_root.cost)
        bound = w * lower + TOL * max(1.0, abs(lower))
        best = min((x for x in open_nodes if x.cost <= bound), key=lambda x: (x.conflicts, x.cost, x.id), default=None)
        if best is None:  # only possible through rounding; fall back to the cheapest node
            best = min(open_nodes, key=lambda x: (x.cost, x.id))
        open_nodes.remove(best)
        high_level += 1
        if high_level > max_high_level:
            raise SearchLimit(f"conflict-based search exceeded {max_high_level} high-level expansions")
        if time.monotonic() > deadline:
            raise SearchLimit(f"conflict-based search exceeded its time limit of {time_limit:g} s")

        paths = [p.path for p in best.plans]
        conflict = domain.first_conflict(paths, best.tasks)
        if conflict is None:
            return CBSResult(best.tasks, best.plans, best.cost, lower, high_level, low_level, n_roots)
        for agent, constraint in domain.branches(conflict, best.tasks):
            if constraint in best.constraints[agent]:
                continue  # this branch would not change the agent's plan
            constraints = list(best.constraints)
            constraints[agent] = constraints[agent] | {constraint}
            others: list[P | None] = list(paths)
            others[agent] = None
            plan = domain.plan(agent, best.tasks, constraints[agent], others, w)
            if plan is None:
                continue
            low_level += plan.expanded
            plans = list(best.plans)
            plans[agent] = plan
            open_nodes.append(_node(best.tasks, tuple(constraints), tuple(plans)))
