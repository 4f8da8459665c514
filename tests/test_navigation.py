"""Navigation-only planning on CL-CBS instances: the instance and config reader, disc obstacles, the constraint
index, the batched planner with its joint repair, CL-CBS's output, and ``pushr plan`` on an instance as a user
runs it (a subprocess from a directory outside the checkout).  Every plan is checked by ``pushr plan check`` and
by benchmarks/clcbs_check.py, which shares no code with the planner (shapely and OMPL)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from pushr.models.clcbs_io import load_clcbs_instance, parse_clcbs_config
from pushr.models.footprint import Footprint, box_corners, footprints_hit_discs, footprints_overlap
from pushr.planning.batches import plan_in_batches, refine_last_arrivals
from pushr.planning.check import check_plan
from pushr.planning.constraints import ConstraintSet, moving, static
from pushr.planning.navigation import clcbs_statistics, plan_navigation, planner_config, schedule_document
from pushr.planning.plan_file import plan_from_result
from pushr.util.errors import ScenarioError

ROOT = Path(__file__).parents[1]
CHECKER = ROOT / "benchmarks" / "clcbs_check.py"
CONFIG = {
    "r": 3,
    "deltat": 0.706,
    "penaltyTurning": 1.5,
    "penaltyReversing": 2.0,
    "penaltyCOD": 2.0,
    "mapResolution": 2.0,
    "carWidth": 2.0,
    "LF": 2.0,
    "LB": 1.0,
    "obsRadius": 0.8,
    "constraintWaitTime": 2,
}
STEP = 3 * 0.706  # m: one primitive


def _files(tmp_path: Path, instance: dict[str, Any], config: dict[str, Any] | None = None) -> tuple[Path, Path]:
    inst, cfg = tmp_path / "instance.yaml", tmp_path / "config.yaml"
    inst.write_text(yaml.safe_dump(instance))
    cfg.write_text(yaml.safe_dump(config or CONFIG))
    return inst, cfg


def _swap_instance() -> dict[str, Any]:
    """Four agents crossing a 30 m x 30 m map through a ring of obstacles: every pair's paths meet."""
    obstacles = [[15 + 6 * math.cos(a), 15 + 6 * math.sin(a)] for a in np.linspace(0, 2 * math.pi, 9)[:-1]]
    return {
        "map": {"dimensions": [30, 30], "obstacles": obstacles},
        "agents": [
            {"name": "agent0", "start": [3, 15, 0], "goal": [27, 15, 0]},
            {"name": "agent1", "start": [27, 16, 3.14159], "goal": [3, 16, 3.14159]},
            {"name": "agent2", "start": [15, 3, -1.5708], "goal": [15, 27, -1.5708]},  # yaw clockwise: +y
            {"name": "agent3", "start": [16, 27, 1.5708], "goal": [16, 3, 1.5708]},
        ],
    }


def _independent_check(tmp_path: Path, instance: Path, config: Path, schedule: dict[str, Any]) -> str:
    out = tmp_path / "schedule.yaml"
    out.write_text(yaml.safe_dump(schedule))
    done = subprocess.run(
        [sys.executable, str(CHECKER), str(instance), str(config), str(out)], capture_output=True, text=True
    )
    return done.stdout.strip() + done.stderr.strip()


# ---- geometry ------------------------------------------------------------------------------------------------
@settings(max_examples=300, deadline=None)
@given(
    st.tuples(*[st.floats(-3, 3, allow_nan=False)] * 2, st.floats(-math.pi, math.pi)),
    st.floats(0.2, 2.0),
    st.floats(0.2, 2.0),
    st.tuples(st.floats(-4, 4), st.floats(-4, 4)),
    st.floats(0.05, 1.5),
)
def test_box_disc_overlap_is_shapely_distance(pose: Any, length: float, width: float, centre: Any, r: float) -> None:
    """A box overlaps a disc exactly when shapely's distance from the disc's centre to the box is below the
    radius (pairs within 1e-6 m of touching are not asserted: round-off)."""
    placed = Footprint.rectangle(length, width).place(pose)
    distance = Polygon(box_corners(placed)[0]).distance(Point(centre))
    if abs(distance - r) < 1e-6:
        return
    assert bool(footprints_hit_discs(placed, np.array([[*centre, r]]))[0]) == (distance < r)


def test_disc_obstacles_in_a_scenario_are_exact_not_their_squares(tmp_path: Path) -> None:
    """A goal whose car corner is inside an obstacle's bounding square but 0.1 m clear of the disc is free; one
    0.1 m inside the disc is refused before planning, naming the agent."""
    r = CONFIG["obsRadius"]
    front_corner = (10 + 2.0, 10 + 1.0)  # agent0's goal (10, 10, 0): car corner at LF = 2, width / 2 = 1
    clear = (front_corner[0] + (r + 0.1) / math.sqrt(2), front_corner[1] + (r + 0.1) / math.sqrt(2))
    inside = (front_corner[0] + (r - 0.1) / math.sqrt(2), front_corner[1] + (r - 0.1) / math.sqrt(2))
    config = parse_clcbs_config(yaml.safe_dump(CONFIG))
    for obstacle, ok in ((clear, True), (inside, False)):
        instance = {
            "map": {"dimensions": [30, 30], "obstacles": [list(obstacle)]},
            "agents": [{"name": "agent0", "start": [3, 3, 0], "goal": [10, 10, 0]}],
        }
        inst, _ = _files(tmp_path, instance)
        if ok:
            assert load_clcbs_instance(str(inst), config).workspace.discs[0].radius == r
        else:
            with pytest.raises(ScenarioError, match=r"agents\[agent0\]\.goal: .* overlaps obstacle 'obs0'"):
                load_clcbs_instance(str(inst), config)


def test_instance_conversion_negates_yaw_and_keeps_the_map_as_bounds(tmp_path: Path) -> None:
    inst, cfg = _files(tmp_path, _swap_instance())
    config = parse_clcbs_config(cfg.read_text())
    scenario = load_clcbs_instance(str(inst), config)
    assert scenario.workspace.bounds.as_list() == [0.0, 0.0, 30.0, 30.0]
    assert scenario.robots[2].goal is not None and scenario.robots[2].goal.yaw == pytest.approx(1.5708)
    car = scenario.car
    assert car is not None and car.turning_radius(car.steer_max) == pytest.approx(3.0)
    assert car.v_max == pytest.approx(STEP) and car.front == 2.0 and car.rear_overhang == 1.0


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda c: c.pop("LF"), "--clcbs-config.LF: missing required key"),
        (lambda c: c.update(r=-1), r"--clcbs-config.r: must be > 0, got -1"),
        (lambda c: c.update(penaltyCOD=0.5), r"--clcbs-config.penaltyCOD: must be >= 1"),
        (lambda c: c.update(extra=1), r"--clcbs-config.extra: unknown key"),
    ],
)
def test_bad_config_names_the_key(change: Any, message: str) -> None:
    config = dict(CONFIG)
    change(config)
    with pytest.raises(ScenarioError, match=message):
        parse_clcbs_config(yaml.safe_dump(config))


# ---- the constraint index -----------------------------------------------------------------------------------
def _random_constraints(
    rng: np.random.Generator, car: Footprint, count: int, span: int, spread: float, per_sample: int, forever: float
) -> list[Any]:
    """Up to ``count`` constraints of cars placed in a ``spread`` m square: moving ones (up to 20 samples below
    ``span``, ``per_sample`` boxes each) and static ones (a window, or for good with probability ``forever``)."""
    cons: list[Any] = []
    for _ in range(rng.integers(0, count)):
        if rng.random() < 0.6:
            qs = rng.choice(span, rng.integers(1, min(20, span)), replace=False)
            cons.append(moving((int(q), car.place(rng.uniform(0, spread, (per_sample, 3)))[:, 0]) for q in qs))
        else:
            a = int(rng.integers(0, span - 10))
            end = a + int(rng.integers(0, 40)) if rng.random() >= forever else 10**9
            cons.append(static(a, end, car.place(rng.uniform(0, spread, (1, 3)))[:, 0]))
    return cons


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_constraint_index_answers_as_the_brute_force(seed: int) -> None:
    """:class:`ConstraintSet` (rows bucketed by sample and cell) flags exactly the queries a brute-force test of
    every row flags: in the row's window and overlapping it, or with a delivered block overlapping it."""
    rng = np.random.default_rng(seed)
    car = Footprint.car()
    cons = _random_constraints(rng, car, count=6, span=50, spread=3.0, per_sample=2, forever=0.0)
    rows = []
    for c in cons:
        rows += [(c[1], c[2], b) for b in c[3]] if c[0] == "static" else [(q, q, b) for q, bs in c[1] for b in bs]
    n = int(rng.integers(0, 40))
    q = rng.integers(0, 60, size=n)
    footprints = car.place(rng.uniform(0, 3, (n, 3)))
    delivered = Footprint.square(0.1).place(rng.uniform(0, 3, (int(rng.integers(1, 3)), 3)))[:, 0]
    delivered = delivered if rng.random() < 0.3 else None
    want = np.zeros(n, dtype=bool)
    for q_from, q_to, box in rows:
        window = (q >= q_from) & (q <= q_to)
        want |= window & footprints_overlap(footprints, np.array(box)[None, None, :])
        if delivered is not None and footprints_overlap(delivered[None], np.array(box)[None, None, :]).any():
            want |= window
    got = ConstraintSet(cons).violated(footprints, q, car.bounding_radius, delivered)
    assert (got == want).all()


# ---- planning -------------------------------------------------------------------------------------------------
def test_joint_and_batched_plans_pass_both_checkers(tmp_path: Path) -> None:
    inst, cfg = _files(tmp_path, _swap_instance())
    config = parse_clcbs_config(cfg.read_text())
    scenario = load_clcbs_instance(str(inst), config)
    for mode, batch in (("joint", 10), ("batched", 2)):
        result, guarantee, solved_by = plan_navigation(scenario, planner_config(config), 60.0, mode, batch)
        assert solved_by == ("joint" if mode == "joint" else "batched") or solved_by == "batched+joint-repair"
        assert check_plan(plan_from_result(result).to_dict()) == []
        stats = clcbs_statistics(result, config)
        # every agent travels at least its straight-line distance, in whole or partial primitives
        assert stats["flowtime"] >= 4 * 24 - 1e-6 and stats["makespan"] <= stats["flowtime"]
        assert _independent_check(tmp_path, inst, cfg, schedule_document(result, stats)) == "passes"


def test_a_batch_that_cannot_plan_alone_is_merged_and_searched_jointly(tmp_path: Path) -> None:
    """A one-car corridor: agent0 (planned first) parks in it, so agent1 behind it can only pass before agent0
    arrives.  Batches of one fail at agent1; merged, the joint search lets agent1 through first."""
    walls = [[x, y] for x in range(10, 31) for y in (0.5, 1.5, 2.5, 3.5, 8.5, 9.5, 10.5, 11.5)]
    instance = {
        "map": {"dimensions": [40, 12], "obstacles": walls},
        "agents": [
            {"name": "agent0", "start": [3, 6, 0], "goal": [20, 6, 0]},
            {"name": "agent1", "start": [3, 10, 0], "goal": [36, 6, 0]},
        ],
    }
    inst, cfg = _files(tmp_path, instance)
    config = parse_clcbs_config(cfg.read_text())
    scenario = load_clcbs_instance(str(inst), config)
    settings_ = replace(planner_config(config), max_expansions=300)  # agent1's hopeless search gives up sooner
    result, guarantee, mode = plan_navigation(scenario, settings_, 60.0, "batched", 1)
    assert mode == "batched+joint-repair" and guarantee.complete and guarantee.suboptimality is None
    assert check_plan(plan_from_result(result).to_dict()) == []
    stats = clcbs_statistics(result, config)
    assert _independent_check(tmp_path, inst, cfg, schedule_document(result, stats)) == "passes"


def _two_gaps(tmp_path: Path) -> tuple[Path, Path, Any, Any, Any]:
    """A wall with two gaps, agent1 starting in the near one: (instance file, config file, CL-CBS config,
    scenario, planner settings)."""
    wall = [[20, y] for y in [*range(0, 8), *range(13, 16)]]
    instance = {
        "map": {"dimensions": [40, 22], "obstacles": wall},
        "agents": [
            {"name": "agent0", "start": [3, 10, 0], "goal": [36, 10, 0]},
            {"name": "agent1", "start": [20, 10, 0], "goal": [30, 3, 0]},
        ],
    }
    inst, cfg = _files(tmp_path, instance)
    config = parse_clcbs_config(cfg.read_text())
    scenario = load_clcbs_instance(str(inst), config)
    settings_ = planner_config(config)
    return inst, cfg, config, scenario, settings_


def test_the_last_arrival_is_brought_forward_once_every_robot_is_planned(tmp_path: Path) -> None:
    """A wall with two gaps: agent1 starts in the near one.  Planned first, agent0 keeps out of agent1 parked at its
    start and goes round through the far gap; agent1 then leaves at once.  The refinement plans agent0 again out
    of agent1's trajectory: through the near gap, arriving 3 steps earlier (19 -> 16), and still collision-free."""
    inst, cfg, config, scenario, settings_ = _two_gaps(tmp_path)
    batched, _ = plan_in_batches(scenario, {}, settings_, 60.0, 1)
    assert batched.trajectories["agent0"].finish == 19 and batched.makespan_steps == 19
    result, _, mode = plan_navigation(scenario, settings_, 60.0, "batched", 1)
    assert mode == "batched" and result.refined == 1 and result.makespan_steps == 16
    assert result.trajectories["agent1"].finish == batched.trajectories["agent1"].finish
    assert check_plan(plan_from_result(result).to_dict()) == []
    stats = clcbs_statistics(result, config)
    assert _independent_check(tmp_path, inst, cfg, schedule_document(result, stats)) == "passes"


def test_a_refinement_that_keeps_the_cost_takes_no_dearer_arrival(tmp_path: Path) -> None:
    """The joint mode's refinement (``keep_cost``) on the wall with two gaps: agent0's way through the near gap is
    both earlier and cheaper than its way round, so it is taken; against a trajectory that claims to cost nothing,
    the same earlier arrival is dearer and refused (the sum of costs, which the joint bound is on, never rises)."""
    _, _, _, scenario, settings_ = _two_gaps(tmp_path)
    batched, _ = plan_in_batches(scenario, {}, settings_, 60.0, 1)
    deadline = math.inf
    kept = refine_last_arrivals(batched, settings_, 60.0, deadline, keep_cost=True)
    assert kept.refined == 1 and kept.makespan_steps == 16 and kept.cost < batched.cost
    old = batched.trajectories["agent0"]
    free = replace(batched, trajectories={**batched.trajectories, "agent0": replace(old, cost=0.0)})
    refused = refine_last_arrivals(free, settings_, 60.0, deadline, keep_cost=True)
    assert refused.refined == 0 and refused.trajectories["agent0"].finish == 19
    assert refine_last_arrivals(free, settings_, 60.0, deadline).refined == 1  # without it: taken


def test_plan_check_catches_a_missed_goal_and_a_disc_crossed(tmp_path: Path) -> None:
    inst, cfg = _files(tmp_path, _swap_instance())
    config = parse_clcbs_config(cfg.read_text())
    result, _, _ = plan_navigation(load_clcbs_instance(str(inst), config), planner_config(config), 60.0, "joint")
    doc = plan_from_result(result).to_dict()
    short = json.loads(json.dumps(doc))
    states = short["robots"]["agent0"]["states"]
    states[-1]["x"] -= 0.5  # ends half a metre short (still a feasible step: the step is shorter)
    assert "goal" in {v.kind for v in check_plan(short)}
    moved = json.loads(json.dumps(doc))
    moved["scenario"]["obstacles"][0]["center"] = [4.0, 15.0]  # under agent0's car at its start (3, 15, 0)
    kinds = {v.kind for v in check_plan(moved)}
    assert "collision_block" in kinds


# ---- the command line, as a user runs it -------------------------------------------------------------------
def _pushr(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    """The CLI in its own process from ``cwd`` (the installed wheel's run: tests/test_installed.py)."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", "pushr", *args], capture_output=True, text=True, cwd=cwd, env=env)


def test_pushr_plan_on_an_instance_from_outside_the_checkout(tmp_path: Path) -> None:
    inst, cfg = _files(tmp_path, _swap_instance())
    args = ["plan", str(inst), "--clcbs-config", str(cfg), "--schedule-yaml", "out.yaml", "--out", "plan.json"]
    done = _pushr([*args, "--json"], tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["success"] is True and summary["mode"] == "joint" and summary["agents"] == 4
    for key in ("runtime_s", "makespan", "flowtime", "cost"):
        assert summary[key] > 0
    assert summary["kernel_load_s"] >= 0.0  # reported on its own, outside runtime_s
    schedule = yaml.safe_load((tmp_path / "out.yaml").read_text())
    assert set(schedule["schedule"]) == {"agent0", "agent1", "agent2", "agent3"}
    assert schedule["statistics"]["makespan"] == pytest.approx(summary["makespan"])
    assert _independent_check(tmp_path, inst, cfg, schedule) == "passes"
    check = _pushr(["plan", "check", "plan.json", "--json"], tmp_path)
    assert check.returncode == 0 and json.loads(check.stdout)["valid"] is True


def test_pushr_plan_failure_and_bad_input_exit_codes(tmp_path: Path) -> None:
    inst, cfg = _files(tmp_path, _swap_instance())
    done = _pushr(["plan", str(inst), "--clcbs-config", str(cfg), "--time-limit", "1e-9", "--json"], tmp_path)
    assert done.returncode == 1, done.stderr
    summary = json.loads(done.stdout)
    assert summary["success"] is False and "time limit" in summary["reason"] and "\n" not in summary["reason"]
    assert summary["runtime_s"] >= 0.0 and summary["mode"] == "batched"
    missing = _pushr(["plan", str(inst), "--json"], tmp_path)
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1 and "--clcbs-config" in missing.stderr
    blocked = _swap_instance()
    blocked["map"]["obstacles"].append([28.8, 14.3])  # under the front of agent0 at its goal (27, 15, 0)
    inst2, _ = _files(tmp_path, blocked)
    refused = _pushr(["plan", str(inst2), "--clcbs-config", str(cfg), "--json"], tmp_path)
    assert refused.returncode == 2 and "agents[agent0].goal" in refused.stderr and "Traceback" not in refused.stderr
    assert not (tmp_path / "out.yaml").exists()


def test_scenario_import_of_an_instance_round_trips(tmp_path: Path) -> None:
    """``pushr scenario import`` writes a pushr scenario (its car, goal poses, discs) that loads back equal and
    plans with pushr's own settings into a plan ``pushr plan check`` accepts."""
    from pushr.models.scenario_io import load_scenario

    inst, cfg = _files(tmp_path, _swap_instance())
    done = _pushr(["scenario", "import", str(inst), "--clcbs-config", str(cfg), "-o", "s.yaml", "--json"], tmp_path)
    assert done.returncode == 0, done.stderr
    imported = load_scenario(tmp_path / "s.yaml")
    direct = load_clcbs_instance(str(inst), parse_clcbs_config(cfg.read_text()))
    assert imported.robots == direct.robots and imported.car == direct.car
    assert imported.workspace == direct.workspace
    no_config = _pushr(["scenario", "import", str(inst), "-o", "t.yaml"], tmp_path)
    assert no_config.returncode == 2 and "--clcbs-config" in no_config.stderr and not (tmp_path / "t.yaml").exists()
    planned = _pushr(["plan", "s.yaml", "--out", "p.json", "--json"], tmp_path)
    assert planned.returncode == 0, planned.stderr
    assert _pushr(["plan", "check", "p.json"], tmp_path).returncode == 0


@settings(max_examples=120, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_delay_before_a_shot_is_the_first_that_clears_every_constraint(seed: int) -> None:
    """:meth:`AgentPlanner._delay` (delays ruled out by the constraints' windows) returns what trying every delay
    from ``earliest`` to ``max_delay`` in turn with :meth:`ConstraintSet.violated` returns: waiting d steps at the
    node and then driving the shot's samples violates nothing."""
    from types import SimpleNamespace

    from pushr.planning.hybrid_astar import PER, AgentPlanner

    rng = np.random.default_rng(seed)
    car = Footprint.car()
    cons = _random_constraints(rng, car, count=8, span=120, spread=2.0, per_sample=1, forever=0.3)
    cset = ConstraintSet(cons)
    max_delay = int(rng.integers(0, 30))
    node = SimpleNamespace(t=int(rng.integers(0, 10)), pose=rng.uniform(0, 2, 3))
    delivered = Footprint.square(0.1).place(rng.uniform(0, 2, (1, 3)))[:, 0] if rng.random() < 0.3 else np.zeros((0, 6))
    ctx = SimpleNamespace(footprint=car, reach=car.bounding_radius, delivered_boxes=delivered)
    boxes = car.place(rng.uniform(0, 2, (PER * int(rng.integers(1, 6)), 3)))
    earliest = int(rng.integers(0, 5))
    planner = SimpleNamespace(config=SimpleNamespace(max_delay=max_delay))
    got = AgentPlanner._delay(planner, node, ctx, cset, boxes, earliest)  # type: ignore[arg-type]
    q0 = PER * node.t
    here = car.place(node.pose)
    want = None
    for d in range(earliest, max_delay + 1):
        waits = q0 + np.arange(1, PER * d + 1)
        waiting = cset.violated(np.broadcast_to(here, (len(waits), *here.shape)), waits, ctx.reach, delivered)
        driving = cset.violated(boxes, q0 + PER * d + np.arange(1, len(boxes) + 1), ctx.reach, delivered)
        if not waiting.any() and not driving.any():
            want = d
            break
    assert got == want


def test_the_grid_heuristic_blocks_only_cells_wholly_inside_an_obstacle() -> None:
    """A 0.8 m disc in 2 m cells blocks no cell (a rear axle may be anywhere in a cell beside it), so a pose
    whose nearest cell centre lies inside the disc keeps a finite, admissible distance; a 3 m disc blocks the
    cells wholly inside it and the distance around it stays below the true one."""
    from pushr.models.workspace import Obstacle, Rect, Workspace
    from pushr.planning.holonomic import HolonomicHeuristic

    bounds = Rect(0, 0, 30, 30)
    small = Workspace(bounds, bounds, (Obstacle.disc("o", (10.0, 10.0), 0.8),))
    grid = HolonomicHeuristic(small, 2.0)
    assert grid.free.all()
    pose = (10.0 + 0.85, 10.0, 0.0)  # free (0.85 m from the centre); its nearest cell centre (10, 10) is not
    assert math.isfinite(grid.distance((25.0, 25.0, 0.0), pose))
    big = Workspace(bounds, bounds, (Obstacle.disc("o", (15.0, 15.0), 3.0),))
    grid = HolonomicHeuristic(big, 1.0)
    assert not grid.free[15, 15] and grid.free[15, 18]  # the centre cell blocked; one 3 m out (on the rim) not
    straight_around = math.pi * 3.0 + 2 * 5.0  # (10, 15) -> (20, 15): half way round the disc and the rest
    assert grid.distance((20.0, 15.0, 0.0), (10.0, 15.0, 0.0)) <= straight_around


def test_a_generated_warehouse_runs_with_its_fixed_assignment(tmp_path: Path) -> None:
    """``pushr scenario generate warehouse`` writes an instance that ``pushr plan`` and ``pushr run --assignment
    fixed`` take (its ECBS-TA is what does not scale); ``--assignment fixed`` on a scenario without one is refused
    (exit 2).  (Whether a trial succeeds is the benchmark's business: BENCHMARKS.md.)"""
    args = ["scenario", "generate", "warehouse", "--robots", "2", "--blocks", "2", "--seed", "1", "-o", "w.yaml"]
    assert _pushr(args, tmp_path).returncode == 0
    planned = _pushr(["plan", "w.yaml", "--assignment", "fixed", "--out", "p.json", "--json"], tmp_path)
    assert planned.returncode == 0, planned.stderr
    assert _pushr(["plan", "check", "p.json"], tmp_path).returncode == 0
    run = _pushr(["run", "w.yaml", "--assignment", "fixed", "--json"], tmp_path)
    assert run.returncode == 0, run.stderr  # 0 whether the trial succeeded or not: success is a metric
    assert json.loads(run.stdout)["system"] == "pushr-fixed"
    args = ["scenario", "generate", "open", "--robots", "2", "--blocks", "2", "-o", "o.yaml"]
    assert _pushr(args, tmp_path).returncode == 0
    refused = _pushr(["run", "o.yaml", "--assignment", "fixed"], tmp_path)
    assert refused.returncode == 2 and "--assignment: scenario" in refused.stderr and refused.stderr.count("\n") == 1
