"""Assign blocks to robots: ECBS-TA (PuSHR), the "manual" median baseline, and exhaustive search.

A scenario becomes a grid problem (:class:`TaskAssignmentProblem`): robots and
blocks map to the cells of :class:`~pushr.assignment.grid.GridMap`, each block
is a task (its cell, then its goal's cell).  With more robots than blocks the
best robots work and the others get none; with more blocks than robots the
problem is solved in rounds: each round assigns min(robots, blocks left)
blocks, the next starts where the robots ended, delivered blocks become
obstacles, and blocks waiting for a later round are obstacles meanwhile.

Methods:

- ``ecbs-ta``: ECBS over the forest of assignments (w-suboptimal, w = 1.3 by default);
- ``exhaustive``: every assignment, each solved by (E)CBS, the cheapest kept
  (the reference ECBS-TA is checked against);
- ``manual``: the baselines' assignment: every assignment ranked by its cost
  (the same cost ECBS-TA orders its roots by), the one at the (upper) median
  rank, index N // 2 of N.

Costs: ``grid`` (moves on the grid, waiting away from the goal costs one, as
upstream) or ``kinematic`` (metres of Dubins / Reeds-Shepp legs for the car,
:mod:`pushr.assignment.kinematic_cost`, plus conflict detours in metres).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from itertools import permutations
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.assignment.grid import UNREACHABLE, GridMap
from pushr.assignment.kinematic_cost import KinematicCost
from pushr.assignment.waypoint_domain import GridPath, WaypointDomain, WaypointTask
from pushr.models.car import CarParams
from pushr.models.pose import Pose
from pushr.models.scenario import Scenario
from pushr.search.ecbs import CBSResult, RootSpec, SearchLimit, conflict_based_search
from pushr.search.next_best_assignment import assignments_in_order
from pushr.util.errors import FieldError, PushrError

METHODS = ("ecbs-ta", "manual", "exhaustive")
COST_MODELS = ("grid", "kinematic")
DEFAULT_CELL = 0.5  # m
DEFAULT_W = 1.3
MAX_ENUMERATED = 50_000  # assignments the manual and exhaustive methods may enumerate
MAX_CELLS = 250_000


class AssignmentError(FieldError):
    """An impossible or malformed task-assignment instance (exit code 2)."""


class AssignmentTimeout(PushrError):
    """The search ran out of time or nodes (exit code 3)."""

    exit_code = 3


@dataclass(frozen=True)
class RoundResult:
    """One round: robot -> block, its cost, and the robots' grid paths ((i, j) cells per step; empty for manual)."""

    assignment: dict[str, str]
    cost: float
    paths: dict[str, list[tuple[int, int]]] = field(default_factory=dict)
    high_level_expanded: int = 0
    low_level_expanded: int = 0
    roots: int = 0


@dataclass(frozen=True)
class RankedAssignment:
    assignment: dict[str, list[str]]
    cost: float


@dataclass(frozen=True)
class AssignmentResult:
    method: str
    cost_model: str
    w: float
    cell: float
    assignment: dict[str, list[str]]  # robot id -> its blocks in order (every robot listed)
    cost: float
    rounds: tuple[RoundResult, ...]
    runtime_s: float
    ranking: tuple[RankedAssignment, ...] | None = None

    @property
    def cost_unit(self) -> str:
        return "moves" if self.cost_model == "grid" else "m"

    @property
    def high_level_expanded(self) -> int:
        return sum(r.high_level_expanded for r in self.rounds)

    @property
    def low_level_expanded(self) -> int:
        return sum(r.low_level_expanded for r in self.rounds)

    def to_dict(self) -> dict[str, Any]:
        """The ``pushr assign --json`` document."""
        out: dict[str, Any] = {
            "assignment": self.assignment,
            "cost": self.cost,
            "rounds": len(self.rounds),
            "method": self.method,
            "runtime_s": self.runtime_s,
            "high_level_expanded": self.high_level_expanded,
            "low_level_expanded": self.low_level_expanded,
            "cost_model": self.cost_model,
            "cost_unit": self.cost_unit,
            "w": self.w,
            "cell": self.cell,
            "round_details": [
                {
                    "assignment": r.assignment,
                    "cost": r.cost,
                    "paths": {k: [list(c) for c in v] for k, v in r.paths.items()},
                }
                for r in self.rounds
            ],
        }
        if self.ranking is not None:
            out["ranking"] = [{"assignment": r.assignment, "cost": r.cost} for r in self.ranking]
        return out


# ---- the problem ----------------------------------------------------------------------------
class TaskAssignmentProblem:
    """A scenario on the assignment grid, with the cost model; shared by every method."""

    def __init__(
        self,
        scenario: Scenario,
        cell: float | None = None,
        cost_model: str = "grid",
        car: CarParams | None = None,
        steer_push: float | None = None,
    ) -> None:
        if cost_model not in COST_MODELS:
            raise AssignmentError("cost", f"unknown cost model {cost_model!r} (use {', '.join(COST_MODELS)})")
        cell = scenario.cell_size if cell is None and scenario.cell_size else (cell or DEFAULT_CELL)
        if not (math.isfinite(cell) and cell > 0):
            raise AssignmentError("cell", f"must be a positive number of metres, got {cell}")
        b = scenario.workspace.bounds
        cells = (math.floor(b.width / cell) + 1) * (math.floor(b.height / cell) + 1)
        if cells > MAX_CELLS:
            raise AssignmentError("cell", f"{cell:g} m makes {cells} grid cells (at most {MAX_CELLS})")
        self.scenario = scenario
        self.cell = cell
        self.cost_model = cost_model
        self.grid = GridMap.from_workspace(scenario.workspace, cell)
        self.robot_ids = scenario.robot_ids
        self.block_ids = scenario.block_ids
        self.robot_cells = [self.grid.cell_of(r.start.x, r.start.y) for r in scenario.robots]
        self.block_cells = {bl.id: self.grid.cell_of(*bl.start) for bl in scenario.blocks}
        self.goal_cells = {bl.id: self.grid.cell_of(*bl.goal) for bl in scenario.blocks}
        self.tasks = {
            bl.id: WaypointTask(bl.id, (self.block_cells[bl.id], self.goal_cells[bl.id]), True)
            for bl in scenario.blocks
        }
        self.kinematic = KinematicCost(car or CarParams(), steer_push) if cost_model == "kinematic" else None
        self._check()

    def _where(self, c: int) -> str:
        return str(self.grid.coords(c))

    def _check(self) -> None:
        g, free = self.grid, self.grid.size - len(self.grid.blocked)
        if len(self.robot_ids) > free:
            raise AssignmentError("robots", f"{len(self.robot_ids)} robots but only {free} free grid cells")
        seen: dict[int, str] = {}
        for rid, c in zip(self.robot_ids, self.robot_cells, strict=True):
            if c in g.blocked:
                raise AssignmentError(f"robots[{rid}]", f"start cell {self._where(c)} is blocked by an obstacle")
            if c in seen:
                raise AssignmentError(
                    f"robots[{rid}]",
                    f"shares grid cell {self._where(c)} with {seen[c]} at {self.cell:g} m cells (use a smaller --cell)",
                )
            seen[c] = f"robot '{rid}'"
        goals: dict[int, str] = {}
        for bid in self.block_ids:
            c, gc = self.block_cells[bid], self.goal_cells[bid]
            for what, cell in (("start", c), ("goal", gc)):
                if cell in g.blocked:
                    raise AssignmentError(
                        f"blocks[{bid}].{what}", f"grid cell {self._where(cell)} is blocked by an obstacle"
                    )
            if c in seen:
                raise AssignmentError(
                    f"blocks[{bid}]",
                    f"shares grid cell {self._where(c)} with {seen[c]} at {self.cell:g} m cells (use a smaller --cell)",
                )
            seen[c] = f"block '{bid}'"
            if gc in goals:
                raise AssignmentError(
                    f"blocks[{bid}].goal",
                    f"shares grid cell {self._where(gc)} with the goal of block '{goals[gc]}' (use a smaller --cell)",
                )
            goals[gc] = bid
            if c == gc:
                raise AssignmentError(f"blocks[{bid}].goal", f"is in the block's own grid cell {self._where(c)}")
            if all(g.distance(rc, c) == UNREACHABLE for rc in self.robot_cells):
                raise AssignmentError(f"blocks[{bid}]", f"grid cell {self._where(c)} is unreachable from every robot")
            if g.distance(c, gc) == UNREACHABLE:
                raise AssignmentError(
                    f"blocks[{bid}].goal",
                    f"grid cell {self._where(gc)} is unreachable from the block's cell {self._where(c)}",
                )

    # ---- costs --------------------------------------------------------------------------------
    def grid_cost(self, start_cell: int, block: str) -> float:
        """Moves from a cell to the block, then to its goal (inf if unreachable)."""
        a = self.grid.distance(start_cell, self.block_cells[block])
        b = self.grid.distance(self.block_cells[block], self.goal_cells[block])
        return math.inf if UNREACHABLE in (a, b) else float(a + b)

    def pair_cost(self, start_cell: int, pose: Pose, after_delivery: bool, block: str) -> float:
        """The assignment cost of a robot (at ``start_cell`` / ``pose``) taking ``block``."""
        grid = self.grid_cost(start_cell, block)
        if self.kinematic is None or math.isinf(grid):
            return grid
        return self.kinematic.leg_cost(pose, self.scenario.block(block).task, after_delivery)

    def matrix(
        self, cells: Sequence[int], poses: Sequence[Pose], delivered_by: Sequence[bool], blocks: Sequence[str]
    ) -> NDArray[np.float64]:
        return np.array(
            [[self.pair_cost(c, p, d, b) for b in blocks] for c, p, d in zip(cells, poses, delivered_by, strict=True)],
            dtype=float,
        ).reshape(len(cells), len(blocks))

    def delivery_pose(self, block: str) -> Pose:
        assert self.kinematic is not None
        return self.kinematic.delivery_pose(self.scenario.block(block).task)

    # ---- one round of search --------------------------------------------------------------------
    def round_domain(
        self, starts: Sequence[int], delivered: frozenset[int], remaining: Sequence[str], costs: NDArray[np.float64]
    ) -> WaypointDomain:
        base = None
        if self.kinematic is not None:
            base = {(r, b): float(costs[r, j]) for r in range(len(starts)) for j, b in enumerate(remaining)}
        return WaypointDomain(
            self.grid,
            tuple(starts),
            delivered,
            {b: self.block_cells[b] for b in remaining},
            base,
            1.0 if self.kinematic is None else self.cell,
        )

    def roots(self, costs: NDArray[np.float64], remaining: Sequence[str]) -> Iterator[RootSpec[WaypointTask]]:
        n = costs.shape[0]
        for a in assignments_in_order(costs):
            yield RootSpec(a.cost, tuple(None if t is None else self.tasks[remaining[t]] for t in a.task_of(n)))


# ---- methods ---------------------------------------------------------------------------------
def _search(
    domain: WaypointDomain,
    roots: Iterator[RootSpec[WaypointTask]],
    w: float,
    time_limit: float,
) -> CBSResult[GridPath, WaypointTask] | None:
    try:
        return conflict_based_search(domain, roots, w, time_limit=time_limit)
    except SearchLimit as exc:
        raise AssignmentTimeout(f"task assignment: {exc}") from None


def _solve_rounds(problem: TaskAssignmentProblem, method: str, w: float, deadline: float) -> list[RoundResult]:
    n = len(problem.robot_ids)
    cells = list(problem.robot_cells)
    poses = [r.start for r in problem.scenario.robots]
    delivered_by = [False] * n
    delivered: set[int] = set()
    remaining = list(problem.block_ids)
    rounds: list[RoundResult] = []
    while remaining:
        costs = problem.matrix(cells, poses, delivered_by, remaining)
        domain = problem.round_domain(cells, frozenset(delivered), remaining, costs)
        left = deadline - time.monotonic()
        if method == "ecbs-ta":
            result = _search(domain, problem.roots(costs, remaining), w, left)
        else:  # exhaustive: every assignment on its own tree
            result = None
            for count, root in enumerate(problem.roots(costs, remaining), start=1):
                if count > MAX_ENUMERATED:
                    raise AssignmentError(
                        "method", f"exhaustive search stops at {MAX_ENUMERATED} assignments; use the ecbs-ta method"
                    )
                candidate = _search(domain, iter([root]), w, deadline - time.monotonic())
                if candidate is not None and (result is None or candidate.cost < result.cost - 1e-9):
                    result = candidate
        if result is None:
            raise AssignmentError(
                "scenario",
                "no assignment of the blocks admits collision-free paths on the "
                f"{problem.cell:g} m grid (round {len(rounds) + 1})",
            )
        this_round: dict[str, str] = {}
        for r, task in enumerate(result.tasks):
            if task is not None:
                this_round[problem.robot_ids[r]] = task.id
        rounds.append(
            RoundResult(
                this_round,
                float(result.cost),
                {problem.robot_ids[r]: [problem.grid.coords(c) for c in p.cells] for r, p in enumerate(result.paths)},
                result.high_level_expanded,
                result.low_level_expanded,
                result.roots,
            )
        )
        for r, path in enumerate(result.paths):
            cells[r] = path.cells[-1]
            task = result.tasks[r]
            if task is not None:
                delivered.add(problem.goal_cells[task.id])
                delivered_by[r] = True
                if problem.kinematic is not None:
                    poses[r] = problem.delivery_pose(task.id)
        remaining = [b for b in remaining if b not in set(this_round.values())]
    return rounds


def _count_round_assignments(n_robots: int, n_blocks: int) -> int:
    """How many round-structured assignments exist: per round P(robots, blocks left) or P(blocks left, robots)."""
    total = 1
    while n_blocks > 0:
        total *= math.perm(n_robots, n_blocks) if n_blocks <= n_robots else math.perm(n_blocks, n_robots)
        n_blocks -= min(n_robots, n_blocks)
    return total


def enumerate_assignments(problem: TaskAssignmentProblem) -> list[tuple[float, list[dict[str, str]]]]:
    """Every round-structured assignment with its cost (as ECBS-TA's rounds would cost it), in enumeration order."""
    n = len(problem.robot_ids)
    count = _count_round_assignments(n, len(problem.block_ids))
    if count > MAX_ENUMERATED:
        raise AssignmentError(
            "method",
            f"{count} assignments are too many to enumerate (at most {MAX_ENUMERATED}); use the ecbs-ta method",
        )
    out: list[tuple[float, list[dict[str, str]]]] = []
    ids = problem.robot_ids

    def recurse(
        cells: list[int],
        poses: list[Pose],
        delivered_by: list[bool],
        remaining: list[str],
        cost: float,
        rounds: list[dict[str, str]],
    ) -> None:
        if not remaining:
            out.append((cost, rounds))
            return
        k = min(n, len(remaining))
        for robots in permutations(range(n), k) if len(remaining) <= n else [tuple(range(n))]:
            for blocks in permutations(remaining, k) if len(remaining) > n else [tuple(remaining)]:
                step = 0.0
                new_cells, new_poses, new_delivered = list(cells), list(poses), list(delivered_by)
                for r, b in zip(robots, blocks, strict=True):
                    step += problem.pair_cost(cells[r], poses[r], delivered_by[r], b)
                    new_cells[r], new_delivered[r] = problem.goal_cells[b], True
                    if problem.kinematic is not None:
                        new_poses[r] = problem.delivery_pose(b)
                if math.isinf(step):
                    continue
                left = [b for b in remaining if b not in blocks]
                recurse(
                    new_cells,
                    new_poses,
                    new_delivered,
                    left,
                    cost + step,
                    rounds + [{ids[r]: b for r, b in zip(robots, blocks, strict=True)}],
                )

    recurse(
        list(problem.robot_cells),
        [r.start for r in problem.scenario.robots],
        [False] * n,
        list(problem.block_ids),
        0.0,
        [],
    )
    return out


def _flatten(ids: Sequence[str], rounds: Sequence[dict[str, str]]) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {r: [] for r in ids}
    for rnd in rounds:
        for r, b in rnd.items():
            out[r].append(b)
    return out


def assign(
    scenario: Scenario,
    method: str = "ecbs-ta",
    cost_model: str = "grid",
    w: float = DEFAULT_W,
    cell: float | None = None,
    car: CarParams | None = None,
    steer_push: float | None = None,
    time_limit: float = 60.0,
) -> AssignmentResult:
    """Assign the scenario's blocks to its robots; see the module docstring for the methods and costs."""
    if method not in METHODS:
        raise AssignmentError("method", f"unknown method {method!r} (use {', '.join(METHODS)})")
    if not (math.isfinite(w) and w >= 1.0):
        raise AssignmentError("w", f"suboptimality must be a number >= 1, got {w}")
    started = time.perf_counter()
    problem = TaskAssignmentProblem(scenario, cell, cost_model, car, steer_push)
    ranking = None
    if method == "manual":
        scored = enumerate_assignments(problem)
        if not scored:
            raise AssignmentError("scenario", "no assignment reaches every block")
        order = sorted(range(len(scored)), key=lambda i: (scored[i][0], i))
        ranking = tuple(RankedAssignment(_flatten(problem.robot_ids, scored[i][1]), scored[i][0]) for i in order)
        # The upper median: with two assignments (S2.a, S2.b) the manual one is the worse, as the paper's
        # baselines need (LC fails S2.b with manual TA and succeeds with the optimal one).
        median = order[len(order) // 2]
        cost, chosen = scored[median]
        rounds = _manual_round_costs(problem, chosen)
    else:
        rounds = _solve_rounds(problem, method, w, time.monotonic() + time_limit)
        cost = sum(r.cost for r in rounds)
    return AssignmentResult(
        method=method,
        cost_model=cost_model,
        w=w,
        cell=problem.cell,
        assignment=_flatten(problem.robot_ids, [r.assignment for r in rounds]),
        cost=float(cost),
        rounds=tuple(rounds),
        runtime_s=time.perf_counter() - started,
        ranking=ranking,
    )


def _manual_round_costs(problem: TaskAssignmentProblem, chosen: Sequence[dict[str, str]]) -> list[RoundResult]:
    """The chosen assignment's rounds with each round's assignment cost."""
    index = {r: i for i, r in enumerate(problem.robot_ids)}
    cells = list(problem.robot_cells)
    poses = [r.start for r in problem.scenario.robots]
    delivered_by = [False] * len(cells)
    out = []
    for rnd in chosen:
        cost = 0.0
        for rid, b in rnd.items():
            i = index[rid]
            cost += problem.pair_cost(cells[i], poses[i], delivered_by[i], b)
        for rid, b in rnd.items():
            i = index[rid]
            cells[i], delivered_by[i] = problem.goal_cells[b], True
            if problem.kinematic is not None:
                poses[i] = problem.delivery_pose(b)
        out.append(RoundResult(dict(rnd), cost))
    return out
