"""Multi-agent path finding on a grid with waypoint tasks: the domain of ECBS-TA.

Each agent starts in a cell; its task (or none) is a sequence of cells to visit
in order, ending where it stays (pickup-and-delivery: the block's cell, then
the goal's cell).  Time is discrete; each step an agent moves to a 4-neighbour
or waits.  Costs (sum of costs): an agent with a task pays 1 per step until it
settles at its final cell for good, i.e. the time it arrives there last;
an agent without a task (it may end anywhere) pays 1 per move, waits are free.
(libMultiRobotPlanning also makes waits at the goal free when the agent must
leave again later, which undercounts; here it costs the time until it settles.)

Conflicts: two agents in one cell at one time (vertex), two agents swapping
cells (edge), and an agent in a block's cell before the block's own agent has
reached it (the block is still there).  The last is resolved by two branches:
the intruder stays out of the cell at that time, or the owner must have picked
the block up before then (a deadline on the low-level state's progress).

The low-level state is (cell, waypoints reached, time); a node's cost per agent
is ``base + scale * (moves and paid waits - shortest)``: with the grid cost
model base = shortest and scale = 1, so it is the path cost itself; other cost
models (the kinematic one) keep their assignment cost as the base and add the
conflict-induced detour, which keeps every assignment cost a lower bound.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from pushr.assignment.grid import UNREACHABLE, GridMap
from pushr.search.ecbs import LowLevelPlan
from pushr.search.focal_astar import focal_astar

State = tuple[int, int, int]  # (cell, waypoints reached, time)
Constraint = tuple  # ("v", cell, t) | ("e", from, to, t) | ("d", t)


@dataclass(frozen=True)
class WaypointTask:
    """Visit ``waypoints`` in order and stay at the last; ``reserved``: the first is a block's cell until reached."""

    id: str
    waypoints: tuple[int, ...]
    reserved: bool = False


@dataclass(frozen=True)
class GridPath:
    """An agent's cells over time (index = time step) and when it reached its block (None: no block)."""

    cells: tuple[int, ...]
    pickup_time: int | None = None

    def at(self, t: int) -> int:
        return self.cells[t] if t < len(self.cells) else self.cells[-1]


@dataclass
class WaypointDomain:
    """The grid MAPF domain for :func:`pushr.search.ecbs.conflict_based_search`.

    ``starts``: start cell per agent; ``static_blocked``: cells nobody may enter
    after t = 0 (delivered blocks; an agent starting on one may leave it);
    ``standing_blocks``: cells of blocks waiting for a later round or task (a
    block of a task not in a node's assignment is an obstacle for that node);
    ``base_cost`` / ``scale``: the cost model (see the module docstring).
    """

    grid: GridMap
    starts: tuple[int, ...]
    static_blocked: frozenset[int] = frozenset()
    standing_blocks: dict[str, int] = field(default_factory=dict)
    base_cost: dict[tuple[int, str], float] | None = None
    scale: float = 1.0

    @property
    def num_agents(self) -> int:
        return len(self.starts)

    # ---- cost model -------------------------------------------------------------------
    def shortest(self, agent: int, task: WaypointTask | None) -> int:
        """Grid cost of the agent's task ignoring other agents (UNREACHABLE if impossible)."""
        if task is None:
            return 0
        total, at = 0, self.starts[agent]
        for w in task.waypoints:
            d = self.grid.distance(at, w)
            if d == UNREACHABLE:
                return UNREACHABLE
            total, at = total + d, w
        return total

    def _transform(self, agent: int, task: WaypointTask | None, grid_cost: float, shortest: int) -> float:
        if self.base_cost is None:
            return grid_cost
        base = 0.0 if task is None else self.base_cost[(agent, task.id)]
        return base + self.scale * (grid_cost - shortest)

    # ---- the domain interface -----------------------------------------------------------
    def plan(
        self,
        agent: int,
        tasks: Sequence[WaypointTask | None],
        constraints: frozenset[Constraint],
        paths: Sequence[GridPath | None],
        w: float,
    ) -> LowLevelPlan[GridPath] | None:
        task = tasks[agent]
        shortest = self.shortest(agent, task)
        if shortest == UNREACHABLE:
            return None
        search = _AgentSearch(self, agent, tasks, constraints, paths)
        result = focal_astar(search, w)
        if result is None:
            return None
        cells = tuple(s[0] for s in result.states)
        pickup = None
        if task is not None and task.reserved:
            pickup = next(s[2] for s in result.states if s[1] >= 1)
        return LowLevelPlan(
            GridPath(cells, pickup),
            self._transform(agent, task, result.cost, shortest),
            self._transform(agent, task, result.lower_bound, shortest),
            result.expanded,
        )

    def obstacles_for(self, tasks: Sequence[WaypointTask | None]) -> frozenset[int]:
        """Static obstacles of a node: delivered blocks and blocks no agent of this node picks up."""
        assigned = {t.id for t in tasks if t is not None}
        standing = {c for b, c in self.standing_blocks.items() if b not in assigned}
        return self.static_blocked | standing

    def _reservations(self, paths: Sequence[GridPath | None], tasks: Sequence[WaypointTask | None]):
        """(owner, block cell, pickup time or inf) for every reserved task."""
        for i, task in enumerate(tasks):
            if task is not None and task.reserved:
                path = paths[i]
                pickup = math.inf if path is None or path.pickup_time is None else path.pickup_time
                yield i, task.waypoints[0], pickup

    def _conflicts(self, paths: Sequence[GridPath], tasks: Sequence[WaypointTask | None]):
        """Every conflict in time order.

        ("vertex", t, cell, i, j), ("edge", t, a, b, i, j) or ("reserve", t, cell, intruder, owner).
        """
        horizon = max(len(p.cells) for p in paths)
        reservations = list(self._reservations(paths, tasks))
        n = len(paths)
        for t in range(horizon):
            here: dict[int, int] = {}
            for i in range(n):
                c = paths[i].at(t)
                if c in here:
                    yield ("vertex", t, c, here[c], i)
                else:
                    here[c] = i
            for i in range(n):
                a, b = paths[i].at(t), paths[i].at(t + 1)
                if a == b:
                    continue
                for j in range(i + 1, n):
                    if paths[j].at(t) == b and paths[j].at(t + 1) == a:
                        yield ("edge", t, a, b, i, j)
            for owner, cell, pickup in reservations:
                if t < pickup:
                    intruder = here.get(cell)
                    if intruder is not None and intruder != owner:
                        yield ("reserve", t, cell, intruder, owner)

    def first_conflict(self, paths: Sequence[GridPath], tasks: Sequence[WaypointTask | None]) -> tuple | None:
        return next(self._conflicts(paths, tasks), None)

    def count_conflicts(self, paths: Sequence[GridPath], tasks: Sequence[WaypointTask | None]) -> int:
        return sum(1 for _ in self._conflicts(paths, tasks))

    def branches(self, conflict: tuple, tasks: Sequence[WaypointTask | None]) -> list[tuple[int, Constraint]]:
        kind = conflict[0]
        if kind == "vertex":
            _, t, c, i, j = conflict
            return [(i, ("v", c, t)), (j, ("v", c, t))]
        if kind == "edge":
            _, t, a, b, i, j = conflict
            return [(i, ("e", a, b, t)), (j, ("e", b, a, t))]
        _, t, c, intruder, owner = conflict
        return [(intruder, ("v", c, t)), (owner, ("d", t))]


class _AgentSearch:
    """One agent's time-expanded search problem under a node's constraints (for :func:`focal_astar`)."""

    def __init__(
        self,
        domain: WaypointDomain,
        agent: int,
        tasks: Sequence[WaypointTask | None],
        constraints: frozenset[Constraint],
        paths: Sequence[GridPath | None],
    ) -> None:
        self.grid = domain.grid
        self.nbrs = domain.grid.neighbours
        self.start_cell = domain.starts[agent]
        task = tasks[agent]
        self.waypoints = task.waypoints if task is not None else ()
        self.blocked = domain.obstacles_for(tasks)
        self.vertex = {(c[1], c[2]) for c in constraints if c[0] == "v"}
        self.edges = {(c[1], c[2], c[3]) for c in constraints if c[0] == "e"}
        self.deadline = min((c[1] for c in constraints if c[0] == "d"), default=math.inf)
        times = [c[-1] for c in constraints]
        if task is None:
            self.settle = max((c[2] for c in constraints if c[0] == "v"), default=-1)
        else:
            final = self.waypoints[-1]
            self.settle = max((c[2] for c in constraints if c[0] == "v" and c[1] == final), default=-1)
        self.max_t = max(times, default=0) + self.grid.size * (len(self.waypoints) + 1) + 1
        # Heuristic: distance to the next waypoint plus the remaining legs.
        self.dist = [self.grid.distances_to(wp) for wp in self.waypoints]
        legs = [int(self.dist[k + 1][self.waypoints[k]]) for k in range(len(self.waypoints) - 1)]
        self.rest = [sum(legs[k:]) for k in range(len(self.waypoints))]
        # Others, for the focal heuristic.
        self.others = [p for i, p in enumerate(paths) if i != agent and p is not None]
        self.foreign_blocks = {
            cell: pickup for owner, cell, pickup in domain._reservations(paths, tasks) if owner != agent
        }

    def _advance(self, cell: int, k: int) -> int:
        while k < len(self.waypoints) and cell == self.waypoints[k]:
            k += 1
        return k

    def start(self) -> State:
        return (self.start_cell, self._advance(self.start_cell, 0), 0)

    def heuristic(self, s: State) -> float:
        cell, k, _ = s
        if not self.waypoints:
            return 0.0
        if k >= len(self.waypoints):
            return float(self.dist[-1][cell])
        return float(self.dist[k][cell] + self.rest[k])

    def _settled(self, cell: int, k: int) -> bool:
        return not self.waypoints or (k == len(self.waypoints) and cell == self.waypoints[-1])

    def is_goal(self, s: State) -> bool:
        cell, k, t = s
        return self._settled(cell, k) and t > self.settle

    def successors(self, s: State) -> Iterable[tuple[State, float]]:
        cell, k, t = s
        t2 = t + 1
        if t2 > self.max_t:
            return
        for n in (cell, *self.nbrs[cell]):
            if n in self.blocked or (n, t2) in self.vertex:
                continue
            if n != cell and (cell, n, t) in self.edges:
                continue
            k2 = self._advance(n, k)
            if k2 == 0 and self.waypoints and t2 >= self.deadline:
                continue
            # Every step of an agent with a task costs 1 until it is accepted at its goal (so its cost is the
            # time it settles for good); an agent without a task pays only for moves.
            cost = 0.0 if n == cell and not self.waypoints else 1.0
            yield (n, k2, t2), cost

    def focal(self, parent: State, s: State) -> int:
        cell, _, t = s
        prev = parent[0]
        count = 0
        for other in self.others:
            here = other.at(t)
            if here == cell or prev != cell and here == prev and other.at(t - 1) == cell:
                count += 1
        pickup = self.foreign_blocks.get(cell)
        if pickup is not None and t < pickup:
            count += 1
        return count
