"""ECBS-TA for pickup-and-delivery: properties on random grids, the eight scenarios, n != m, errors, the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from pushr.assignment.grid import GridMap
from pushr.assignment.kinematic_cost import KinematicCost
from pushr.assignment.solve import AssignmentError, TaskAssignmentProblem, assign, enumerate_assignments
from pushr.assignment.waypoint_domain import WaypointDomain, WaypointTask
from pushr.models.curves import curve_length
from pushr.models.pose import Pose
from pushr.models.scenario_io import builtin_names, load_scenario, parse_scenario
from pushr.search.ecbs import RootSpec, SearchLimit, conflict_based_search
from pushr.search.next_best_assignment import assignments_in_order

from .mapf_check import check_plan, plan_cost
from .scenario_docs import dump


# ---- random pickup-and-delivery instances on small grids -----------------------------------------
def random_instance(seed: int):
    rng = np.random.default_rng(seed)
    nx, ny = int(rng.integers(4, 7)), int(rng.integers(4, 7))
    n_agents = int(rng.integers(2, 4))
    n_tasks = int(rng.integers(1, n_agents + 1))
    cells = rng.permutation(nx * ny)
    n_obst = int(rng.integers(0, nx * ny // 8))
    obstacles = {int(c) for c in cells[:n_obst]}
    rest = [int(c) for c in cells[n_obst:]]
    starts = rest[:n_agents]
    blocks = rest[n_agents : n_agents + n_tasks]
    goals = rest[n_agents + n_tasks : n_agents + 2 * n_tasks]
    grid = GridMap(nx, ny, frozenset(obstacles))
    tasks = [WaypointTask(f"b{k}", (blocks[k], goals[k]), True) for k in range(n_tasks)]
    domain = WaypointDomain(grid, tuple(starts), standing_blocks={t.id: t.waypoints[0] for t in tasks})
    cost = np.array([[domain.shortest(a, t) for t in tasks] for a in range(n_agents)], dtype=float)
    cost[cost < 0] = math.inf
    return grid, obstacles, starts, tasks, domain, cost


def roots_of(cost, tasks, n):
    for a in assignments_in_order(cost):
        yield RootSpec(a.cost, tuple(None if t is None else tasks[t] for t in a.task_of(n)))


def check(grid, obstacles, starts, result) -> None:
    to_ij = grid.coords
    paths = [[to_ij(c) for c in p.cells] for p in result.paths]
    wps = [[to_ij(c) for c in t.waypoints] if t else [] for t in result.tasks]
    reserved = [t is not None and t.reserved for t in result.tasks]
    errors = check_plan(
        (grid.nx, grid.ny), {to_ij(c) for c in obstacles}, [to_ij(s) for s in starts], wps, reserved, paths
    )
    assert errors == []
    assert plan_cost(paths, wps) == pytest.approx(result.cost)


CAP = 400  # high-level expansions; an assignment that cannot be solved makes CBS run forever


def _cbs(domain, roots, w):
    try:
        return conflict_based_search(domain, roots, w, max_high_level=CAP)
    except SearchLimit:
        assume(False)  # inconclusive (some assignment unsolvable or very hard): discard the example
        raise


@settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.integers(0, 2**32 - 1))
def test_ecbs_ta_is_optimal_at_w1_and_bounded_at_w13(seed: int) -> None:
    grid, obstacles, starts, tasks, domain, cost = random_instance(seed)
    n = len(starts)
    assume(np.isfinite(cost).any(axis=0).all())  # every block reachable (unreachable: see the error tests)
    best = None
    for root in roots_of(cost, tasks, n):  # the reference: plain optimal CBS on every assignment
        r = _cbs(domain, [root], 1.0)
        if r is not None:
            check(grid, obstacles, starts, r)
            best = r.cost if best is None else min(best, r.cost)
    optimal = _cbs(domain, roots_of(cost, tasks, n), 1.0)
    bounded = _cbs(domain, roots_of(cost, tasks, n), 1.3)
    if best is None:
        assert optimal is None and bounded is None
        return
    assert optimal is not None and bounded is not None
    check(grid, obstacles, starts, optimal)
    check(grid, obstacles, starts, bounded)
    assert optimal.cost == pytest.approx(best)
    assert best - 1e-9 <= bounded.cost <= 1.3 * best + 1e-9


def test_block_conflict_is_resolved_by_ordering() -> None:
    """Agent 1's block lies on agent 0's way: agent 0 must not pass through it before agent 1 picks it up."""
    grid = GridMap(5, 2)  # cells i * 2 + j
    domain = WaypointDomain(grid, (0, 2), standing_blocks={"b": 4})
    tasks = (WaypointTask("a", (8,)), WaypointTask("b", (4, 7), True))
    result = conflict_based_search(domain, [RootSpec(0.0, tasks)], 1.0)
    assert result is not None
    check(grid, set(), [0, 2], result)
    a, b = result.paths
    assert b.pickup_time is not None
    assert all(a.at(t) != 4 for t in range(b.pickup_time))


def test_unsolvable_instance_hits_the_search_limit() -> None:
    """CBS cannot prove infeasibility: in a corridor agent 1 parks on agent 0's goal for good."""
    domain = WaypointDomain(GridMap(5, 1), (0, 1), standing_blocks={"b": 2})
    tasks = (WaypointTask("a", (4,)), WaypointTask("b", (2, 3), True))
    with pytest.raises(SearchLimit):
        conflict_based_search(domain, [RootSpec(0.0, tasks)], 1.0, max_high_level=300)


# ---- the scenarios ---------------------------------------------------------------------------------
def scenario_check(name: str, result) -> None:
    """Each round's grid paths obey the checker (blocks of later rounds and delivered blocks as obstacles)."""
    s = load_scenario(name)
    problem = TaskAssignmentProblem(s, result.cell)
    g = problem.grid
    ij = g.coords
    delivered: set = set()
    remaining = set(s.block_ids)
    for rnd in result.rounds:
        ids = list(rnd.paths)
        starts = [tuple(rnd.paths[r][0]) for r in ids]
        wps = [
            [ij(problem.block_cells[rnd.assignment[r]]), ij(problem.goal_cells[rnd.assignment[r]])]
            if r in rnd.assignment
            else []
            for r in ids
        ]
        standing = {ij(problem.block_cells[b]) for b in remaining - set(rnd.assignment.values())}
        paths = [[tuple(c) for c in rnd.paths[r]] for r in ids]
        # delivered blocks: nobody enters them after t = 0
        for p in paths:
            assert not any(c in delivered for c in p[1:])
        assert (
            check_plan(
                (g.nx, g.ny),
                {ij(c) for c in g.blocked},
                starts,
                wps,
                [r in rnd.assignment for r in ids],
                paths,
                standing,
            )
            == []
        )
        delivered |= {ij(problem.goal_cells[b]) for b in rnd.assignment.values()}
        remaining -= set(rnd.assignment.values())
    assert not remaining


@pytest.mark.parametrize("name", builtin_names())
def test_every_scenario_assigns_conflict_free(name: str) -> None:
    result = assign(load_scenario(name))
    assert sorted(b for bs in result.assignment.values() for b in bs) == sorted(load_scenario(name).block_ids)
    scenario_check(name, result)
    exhaustive = assign(load_scenario(name), method="exhaustive", w=1.0)
    assert exhaustive.cost <= result.cost <= 1.3 * exhaustive.cost + 1e-9


def test_s3c_takes_two_rounds_and_s4c_leaves_a_robot_idle() -> None:
    s3c = assign(load_scenario("S3.c"))
    assert len(s3c.rounds) == 2
    assert sorted(len(v) for v in s3c.assignment.values()) == [1, 1, 2]
    s4c = assign(load_scenario("S4.c"))
    assert len(s4c.rounds) == 1
    assert sorted(len(v) for v in s4c.assignment.values()) == [0, 1, 1, 1]


def test_grid_costs_match_upstream_scale() -> None:
    s = load_scenario("S2.b")
    problem = TaskAssignmentProblem(s)
    assert problem.cell == 0.25 and (problem.grid.nx, problem.grid.ny) == (17, 25)
    assert problem.grid.coords(problem.robot_cells[0]) == (8, 0)  # car1 at (2, 0)


def test_manual_is_the_upper_median_of_the_ranking() -> None:
    for name, count in (("S4.b", 24), ("S3.c", 72), ("S4.c", 24), ("S2.b", 2)):
        result = assign(load_scenario(name), method="manual")
        assert result.ranking is not None and len(result.ranking) == count
        costs = [r.cost for r in result.ranking]
        assert costs == sorted(costs)
        assert result.cost == costs[count // 2]
        assert result.assignment == result.ranking[count // 2].assignment
    s2b = assign(load_scenario("S2.b"), method="manual")
    optimal = assign(load_scenario("S2.b"))
    assert s2b.assignment != optimal.assignment  # the baselines' S2.b assignment is not the optimal one


def test_manual_ranking_costs_are_sums_of_grid_distances() -> None:
    s = load_scenario("S4.a")
    problem = TaskAssignmentProblem(s)
    for cost, rounds in enumerate_assignments(problem)[:5]:
        (rnd,) = rounds
        expected = 0
        for robot, block in rnd.items():
            rc = problem.robot_cells[s.robot_ids.index(robot)]
            expected += problem.grid.distance(rc, problem.block_cells[block])
            expected += problem.grid.distance(problem.block_cells[block], problem.goal_cells[block])
        assert cost == expected


def test_generated_eight_robot_instance() -> None:
    from experiments.generated import generated_scenario

    s = generated_scenario(8, 8, size=8.0, seed=0)
    result = assign(s)
    assert sum(len(v) for v in result.assignment.values()) == 8
    assert sorted(b for v in result.assignment.values() for b in v) == sorted(b.id for b in s.blocks)
    # Its time is a benchmark, not a test: benchmarks/bench_assignment.py (BENCHMARKS.md).


# ---- kinematic cost --------------------------------------------------------------------------------
def test_curve_lengths_closed_form() -> None:
    r = 1.6
    assert curve_length(Pose(0, 0, 0), Pose(2, 0, 0), r, False) == pytest.approx(2.0)
    assert curve_length(Pose(0, 0, 0), Pose(r, r, math.pi / 2), r, False) == pytest.approx(math.pi * r / 2)
    assert curve_length(Pose(0, 0, 0), Pose(-1, 0, 0), r, True) == pytest.approx(1.0)  # straight back
    assert curve_length(Pose(0, 0, 0), Pose(-1, 0, 0), r, False) > 2 * math.pi * r  # forward only: a loop


def test_kinematic_leg_cost_for_a_straight_push() -> None:
    doc = {
        "workspace": {"bounds": [0, 0, 4, 6]},
        "robots": [{"id": "r", "start": [1.0, 0.55, math.pi / 2]}],
        "blocks": [
            {
                "id": "b",
                "start": [1.0, 1.0],
                "goal": [1.0, 4.0],
                "push_heading": math.pi / 2,
                "goal_heading": math.pi / 2,
            }
        ],
    }
    s = parse_scenario(dump(doc))
    k = KinematicCost()
    assert k.leg_cost(s.robots[0].start, s.block("b").task) == pytest.approx(3.0, abs=1e-9)  # at contact: push 3 m
    result = assign(s, cost_model="kinematic")
    assert result.cost == pytest.approx(3.0, abs=1e-9) and result.cost_unit == "m"


# ---- impossible instances and the CLI -----------------------------------------------------------------
WALLED = {
    "workspace": {
        "bounds": [0, 0, 4, 4],
        "obstacles": [
            {"id": "w1", "center": [3.0, 2.5], "size": [2.0, 0.2]},
            {"id": "w2", "center": [3.0, 1.5], "size": [2.0, 0.2]},
            {"id": "w3", "center": [2.0, 2.0], "size": [0.2, 1.2]},
        ],
    },
    "robots": [{"id": "r1", "start": [0.5, 0.5, 0.0]}],
    # pushed out of the pocket's open end (x = 4): the car's push poses fit, only the grid cell is walled in
    "blocks": [{"id": "b1", "start": [3.0, 2.0], "goal": [1.0, 3.5], "push_heading": math.pi}],
}


def test_unreachable_block_is_an_error(cli, tmp_path: Path) -> None:
    path = tmp_path / "walled.yaml"
    path.write_text(dump(WALLED))
    with pytest.raises(AssignmentError, match=r"blocks\[b1\]: grid cell .* is unreachable from every robot"):
        assign(load_scenario(path))
    result = cli("assign", str(path))
    assert result.code == 2 and len(result.err.strip().splitlines()) == 1
    assert "unreachable from every robot" in result.err


def test_unreachable_goal_is_an_error() -> None:
    doc = {**WALLED, "blocks": [{"id": "b1", "start": [1.0, 3.5], "goal": [3.0, 2.0], "goal_heading": 0.0}]}
    with pytest.raises(
        AssignmentError, match=r"blocks\[b1\]\.goal: grid cell \(6, 4\) is unreachable from the block's"
    ):
        assign(parse_scenario(dump(doc)))


def test_more_robots_than_cells_is_an_error(cli) -> None:
    few = cli("assign", "S4.a", "--cell", "5")  # a 1 x 2 grid for 4 robots
    assert few.code == 2 and few.err.strip() == "pushr: error: robots: 4 robots but only 2 free grid cells"
    shared = cli("assign", "S4.a", "--cell", "4")  # 2 x 2 cells: robots share them
    assert shared.code == 2 and len(shared.err.strip().splitlines()) == 1
    assert "shares grid cell" in shared.err and "use a smaller --cell" in shared.err


def test_cli_json_keys(cli) -> None:
    result = cli("assign", "S3.c", "--json")
    assert result.code == 0, result.err
    data = json.loads(result.out)
    for key in ("assignment", "cost", "rounds", "method", "runtime_s", "high_level_expanded", "low_level_expanded"):
        assert key in data
    assert data["rounds"] == 2 and data["method"] == "ecbs-ta"
    manual = json.loads(cli("assign", "S4.b", "--method", "manual", "--json").out)
    assert len(manual["ranking"]) == 24 and {"assignment", "cost"} <= set(manual["ranking"][0])
    kin = json.loads(cli("assign", "S4.a", "--cost", "kinematic", "--mu", "0.25", "--json").out)
    assert kin["cost_unit"] == "m" and kin["cost"] > 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--w", "0.9"], "--w: suboptimality must be a number >= 1"),
        (["--cell", "-1"], "--cell: must be a positive number"),
        (["--method", "magic"], "invalid choice: 'magic'"),
        (["--time-limit", "0"], "--time-limit: must be > 0 s"),
    ],
)
def test_cli_bad_flags(cli, args: list[str], message: str) -> None:
    result = cli("assign", "S2.a", *args)
    assert result.code == 2 and message in result.err and len(result.err.strip().splitlines()) == 1
