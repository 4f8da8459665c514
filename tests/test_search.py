"""The generic search core: next-best assignments, focal A*, CBS-TA on libMultiRobotPlanning's oracles."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from pushr.assignment.grid import GridMap
from pushr.assignment.waypoint_domain import WaypointDomain, WaypointTask
from pushr.search.ecbs import RootSpec, conflict_based_search
from pushr.search.focal_astar import focal_astar
from pushr.search.next_best_assignment import assignments_in_order

from .mapf_check import check_plan, plan_cost

MAPF = Path(__file__).parent / "data" / "mapf"


# ---- next-best assignment (libMultiRobotPlanning test_next_best_assignment.py) ------------------
def test_next_best_1by2_and_2by1() -> None:
    one = list(assignments_in_order([[2, 1]]))
    assert [(a.cost, a.pairs) for a in one] == [(1, ((0, 1),)), (2, ((0, 0),))]
    two = list(assignments_in_order([[2], [1]]))
    assert [(a.cost, a.pairs) for a in two] == [(1, ((1, 0),)), (2, ((0, 0),))]
    assert list(assignments_in_order(np.zeros((0, 0)))) == []


def test_next_best_4by4() -> None:
    cost = [[90, 76, 75, 80], [35, 85, 55, 65], [125, 95, 90, 105], [45, 110, 95, 115]]
    solutions = list(assignments_in_order(cost))
    assert len(solutions) == 24
    assert solutions[0].cost == 275 and solutions[0].pairs == ((0, 3), (1, 2), (2, 1), (3, 0))
    assert solutions[-1].cost == 400 and solutions[-1].pairs == ((0, 2), (1, 1), (2, 0), (3, 3))
    assert all(a.cost <= b.cost for a, b in itertools.pairwise(solutions))
    assert len({s.pairs for s in solutions}) == 24


@given(st.integers(1, 4), st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_next_best_equals_brute_force(n: int, m: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    cost = rng.integers(0, 20, size=(n, m)).astype(float)
    cost[rng.random((n, m)) < 0.2] = math.inf
    k = min(n, m)
    brute = []
    for rows in itertools.permutations(range(n), k) if n >= m else [tuple(range(n))]:
        for cols in [tuple(range(m))] if n >= m else itertools.permutations(range(m), k):
            total = sum(cost[r, c] for r, c in zip(rows, cols, strict=True))
            if math.isfinite(total):
                brute.append((total, tuple(sorted(zip(rows, cols, strict=True)))))
    brute = sorted(set(brute))
    got = list(assignments_in_order(cost))
    assert sorted(a.cost for a in got) == [b[0] for b in brute]
    assert {a.pairs for a in got} == {b[1] for b in brute}
    assert all(a.cost <= b.cost for a, b in itertools.pairwise(got))


# ---- focal A* ------------------------------------------------------------------------------------
class _GridWalk:
    """Shortest 4-connected path on a grid with obstacles; focal cost = steps through 'bad' cells."""

    def __init__(self, grid: GridMap, start: int, goal: int, bad: set[int]) -> None:
        self.grid, self.s, self.g, self.bad = grid, start, goal, bad
        self.dist = grid.distances_to(goal)

    def start(self) -> int:
        return self.s

    def heuristic(self, c: int) -> float:
        return float(self.dist[c])

    def is_goal(self, c: int) -> bool:
        return c == self.g

    def successors(self, c: int):
        return [(n, 1.0) for n in self.grid.neighbours[c]]

    def focal(self, parent: int, c: int) -> int:
        return int(c in self.bad)


@given(st.integers(0, 2**32 - 1), st.sampled_from([1.0, 1.2, 2.0]))
def test_focal_astar_is_bounded_suboptimal(seed: int, w: float) -> None:
    rng = np.random.default_rng(seed)
    grid = GridMap(7, 7, frozenset(int(c) for c in np.flatnonzero(rng.random(49) < 0.25)))
    free = [c for c in range(49) if c not in grid.blocked]
    start, goal = rng.choice(free, 2, replace=False)
    bad = {int(c) for c in rng.choice(free, 10)}
    result = focal_astar(_GridWalk(grid, int(start), int(goal), bad), w)
    optimal = grid.distance(int(start), int(goal))
    if optimal < 0:
        assert result is None
        return
    assert result is not None
    assert result.lower_bound <= optimal + 1e-9
    assert optimal <= result.cost <= w * optimal + 1e-9
    assert result.states[0] == start and result.states[-1] == goal
    assert all(b in grid.neighbours[a] for a, b in itertools.pairwise(result.states))


# ---- CBS-TA on libMultiRobotPlanning's mapfta instances -----------------------------------------
def _load_mapfta(name: str):
    doc = yaml.safe_load((MAPF / name).read_text())
    nx, ny = doc["map"]["dimensions"]
    obstacles = {tuple(o) for o in doc["map"]["obstacles"]}
    grid = GridMap(nx, ny, frozenset(i * ny + j for i, j in obstacles))
    starts = [tuple(a["start"]) for a in doc["agents"]]
    goals = sorted({tuple(g) for a in doc["agents"] for g in a["potentialGoals"]})
    tasks = [WaypointTask(f"{x},{y}", (grid.index(x, y),)) for x, y in goals]
    domain = WaypointDomain(grid, tuple(grid.index(*s) for s in starts))
    cost = np.full((len(starts), len(tasks)), math.inf)
    for a, agent in enumerate(doc["agents"]):
        for g in agent["potentialGoals"]:
            k = goals.index(tuple(g))
            cost[a, k] = domain.shortest(a, tasks[k])
    return grid, obstacles, starts, tasks, domain, cost, (nx, ny)


def _roots(cost, tasks, n):
    for a in assignments_in_order(cost):
        yield RootSpec(a.cost, tuple(None if t is None else tasks[t] for t in a.task_of(n)))


@pytest.mark.parametrize(
    ("name", "expected"), [("mapfta_simple1_a1.yaml", 6), ("mapfta_simple1_a2.yaml", 6), ("mapfta_simple1_a3.yaml", 5)]
)
@pytest.mark.parametrize("w", [1.0, 1.3])
def test_mapfta_oracles(name: str, expected: int, w: float) -> None:
    grid, obstacles, starts, tasks, domain, cost, dims = _load_mapfta(name)
    n = len(starts)
    if cost.shape[1] == 0 or not np.isfinite(cost).any():
        cost = np.zeros((n, 0))
    roots = list(_roots(cost, tasks, n)) if cost.shape[1] else [RootSpec(0.0, (None,) * n)]
    if name != "mapfta_simple1_a1.yaml":  # one goal for agent0 only: the assignment is forced
        roots = [RootSpec(float(cost[0, 0]), (tasks[0], None))]
    result = conflict_based_search(domain, roots, w)
    assert result is not None
    paths = [[grid.coords(c) for c in p.cells] for p in result.paths]
    wps = [[grid.coords(c) for c in t.waypoints] if t else [] for t in result.tasks]
    assert check_plan(dims, obstacles, starts, wps, [False] * n, paths) == []
    assert plan_cost(paths, wps) == result.cost
    if w == 1.0:
        assert result.cost == expected
    else:
        assert expected <= result.cost <= w * expected
    if name == "mapfta_simple1_a2.yaml" and w == 1.0:
        assert paths[0][-1] == (4, 0) and len(paths[0]) - 1 == 4
        assert paths[1][-1] == (2, 1)
    if name == "mapfta_simple1_a3.yaml" and w == 1.0:
        assert paths[0][-1] == (3, 0) and len(paths[0]) - 1 == 3
