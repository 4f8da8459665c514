"""CL-CBS planning: every scenario plans and passes the independent checker; corrupted plans are rejected."""

from __future__ import annotations

import copy
import json
import math
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pushr.assignment.solve import assign
from pushr.models.pose import Pose
from pushr.models.scenario import Block, Robot, Scenario
from pushr.models.scenario_io import builtin_names, load_scenario, parse_scenario
from pushr.models.workspace import Rect, Workspace
from pushr.planning.check import check_plan
from pushr.planning.clcbs import PlanningFailed, plan_scenario
from pushr.planning.model import PlannerConfig
from pushr.planning.pipeline import plan_with_clearance
from pushr.planning.plan_file import plan_to_dict, schedule_yaml

from .scenario_docs import dump

# The C++ planner's makespans (clcbs_ros on CL-CBS, issue 5): steps and their length (s).
CPP_MAKESPAN_S = {
    "S2.a": 48 * 0.5,
    "S2.b": 121 * 0.25,
    "S3.a": 75 * 0.5,
    "S3.b": 67 * 0.5,
    "S4.a": 77 * 0.5,
    "S4.c": 45 * 0.5,
    "S4.b": 51 * 0.5,
    "S3.c": 92 * 0.5,
}


@cache
def planned(name: str, method: str = "ecbs-ta") -> dict[str, Any]:
    scenario = load_scenario(name)
    if method == "fixed" and scenario.assignment is not None:
        assignment = {k: list(v) for k, v in scenario.assignment.items()}
    else:
        assignment = assign(scenario, method="ecbs-ta" if method == "fixed" else method).assignment
    result = plan_with_clearance(scenario, assignment, PlannerConfig())  # as the systems plan
    return json.loads(json.dumps(plan_to_dict(result)))


def kinds(plan: dict[str, Any]) -> set[str]:
    return {v.kind for v in check_plan(plan)}


@pytest.mark.parametrize("name", builtin_names())
def test_every_scenario_plans_and_passes_the_checker(name: str) -> None:
    plan = planned(name)
    assert check_plan(plan) == []
    lengths = {len(r["states"]) for r in plan["robots"].values()}
    assert len(lengths) == 1  # a common time grid
    assert plan["statistics"]["makespan_s"] > 0


@pytest.mark.parametrize("name", sorted(CPP_MAKESPAN_S))
def test_makespan_no_longer_than_the_cpp_planner_with_the_same_assignment(name: str) -> None:
    plan = planned(name, "fixed")  # the file's assignment where it has one (as the C++ runs), else ECBS-TA
    assert check_plan(plan) == []
    assert plan["statistics"]["makespan_s"] <= CPP_MAKESPAN_S[name]


def test_manual_assignment_lengthens_s4b() -> None:
    optimal = planned("S4.b")["statistics"]["makespan_s"]
    manual = planned("S4.b", "manual")
    assert check_plan(manual) == []
    assert manual["statistics"]["makespan_s"] > optimal


def test_deterministic_bit_for_bit() -> None:
    s = load_scenario("S3.a")
    a = assign(s).assignment
    one, two = plan_to_dict(plan_scenario(s, a)), plan_to_dict(plan_scenario(s, a))
    for doc in (one, two):
        doc["statistics"].pop("runtime_s")
    assert json.dumps(one) == json.dumps(two)


def test_two_stage_planning_is_valid() -> None:
    s = load_scenario("S3.c")
    result = plan_scenario(s, assign(s).assignment, staging="two-stage")
    assert check_plan(json.loads(json.dumps(plan_to_dict(result)))) == []
    joint = planned("S3.c")["statistics"]["makespan_s"]
    assert result.makespan_s >= joint  # waiting for every robot between stages costs time


def test_pushing_respects_the_steering_limit_from_mechanics() -> None:
    s = load_scenario("S2.a")
    result = plan_scenario(s, assign(s).assignment, PlannerConfig(steer_push=0.12))
    plan = json.loads(json.dumps(plan_to_dict(result)))
    assert plan["phases"]["push"]["steer_limit"] == 0.12
    assert check_plan(plan) == []
    radius = 0.29 / math.tan(0.12)
    for robot in plan["robots"].values():
        st = robot["states"]
        for a, b in zip(st, st[1:], strict=False):
            if a["phase"] == "push" and b["phase"] == "push":
                turn = abs((b["yaw"] - a["yaw"] + math.pi) % (2 * math.pi) - math.pi)
                assert turn <= 0.2 / radius + 1e-6


# ---- deliberately corrupted plans ------------------------------------------------------------------
def test_a_teleport_is_rejected() -> None:
    plan = copy.deepcopy(planned("S4.a"))
    states = plan["robots"]["car1"]["states"]
    states[10]["x"] += 1.0
    assert "kinematics" in kinds(plan)


def test_a_too_sharp_push_turn_is_rejected() -> None:
    plan = copy.deepcopy(planned("S4.a"))
    states = plan["robots"]["car1"]["states"]
    k = next(i for i, st in enumerate(states) if st["phase"] == "push") + 3
    a = states[k]
    # the next state on an arc of radius 0.6 m (sharper than the 1.69 m allowed while pushing), 0.2 m on
    kappa, s = 1 / 0.6, 0.2
    x = a["x"] + s * math.cos(a["yaw"] + s * kappa / 2)
    y = a["y"] + s * math.sin(a["yaw"] + s * kappa / 2)
    states[k + 1].update(x=x, y=y, yaw=a["yaw"] + s * kappa)
    assert "kinematics" in kinds(plan)


def test_two_overlapping_robots_are_rejected() -> None:
    plan = copy.deepcopy(planned("S4.a"))
    robots = plan["robots"]
    other = robots["car2"]["states"]
    for k, st in enumerate(robots["car1"]["states"]):
        st.update(x=other[k]["x"] + 0.1, y=other[k]["y"], yaw=other[k]["yaw"])
    assert "collision_robot" in kinds(plan)


# ---- scenarios with obstacles and errors --------------------------------------------------------------
def test_plans_around_an_obstacle_with_the_holonomic_heuristic() -> None:
    doc = {
        "workspace": {"bounds": [0, 0, 4, 6], "obstacles": [{"id": "wall", "center": [2.0, 3.0], "size": [3.0, 0.2]}]},
        "robots": [{"id": "car1", "start": [2.0, 1.0, math.pi / 2]}],
        "blocks": [{"id": "b1", "start": [3.8, 4.0], "goal": [3.8, 5.5], "push_heading": math.pi / 2}],
    }
    s = parse_scenario(dump(doc))
    result = plan_scenario(s, {"car1": ["b1"]})
    plan = json.loads(json.dumps(plan_to_dict(result)))
    assert check_plan(plan) == []


def test_an_impossible_push_fails_with_exit_code_3() -> None:
    doc = {
        "workspace": {"bounds": [0, 0, 4, 6], "arena": [-0.1, -0.1, 4.1, 6.1]},
        "robots": [{"id": "car1", "start": [2.0, 1.0, math.pi / 2]}],
        "blocks": [
            {"id": "b1", "start": [2.0, 3.0], "goal": [0.0, 3.0], "push_heading": math.pi / 2, "goal_heading": math.pi}
        ],  # delivering to the edge facing outwards: the car cannot fit
    }
    s = parse_scenario(dump(doc))
    with pytest.raises(PlanningFailed) as info:
        plan_scenario(s, {"car1": ["b1"]}, PlannerConfig(max_expansions=2000), time_limit=10)
    assert info.value.exit_code == 3
    # The failure names the robot, the leg the search could not finish, the block, and why (issue 17 item 6).
    failure = info.value.failure
    assert failure is not None and (failure.robot, failure.leg, failure.block) == ("car1", "push", "b1")
    assert not failure.before_search  # its poses are all free: only the search can find it impossible
    assert str(info.value) == (
        "no plan even without other robots: robot 'car1', push leg of block 'b1': "
        "the search gave up after 2000 expansions under 0 constraint(s)"
    )


# ---- unreachable legs fail before searching (issue 17 item 6) ---------------------------------------------
def _edge_scenario() -> Scenario:
    """A block 0.2 m from the bottom edge pushed up: its pre-contact pose (rear axle 0.91 m behind the block)
    leaves the arena.  Built without validation, which refuses it, as a program calling the planner could."""
    return Scenario(
        "edge",
        Workspace.from_bounds(Rect(0.0, 0.0, 4.0, 6.0)),
        (Robot("car1", Pose(1.0, 1.0, math.pi / 2)),),
        (Block("block1", (3.0, 0.2), (3.0, 3.0)),),
    )


def test_an_unreachable_pre_contact_pose_fails_before_searching() -> None:
    from pushr.models.scenario import validate
    from pushr.planning.hybrid_astar import AgentPlanner
    from pushr.planning.model import AgentSpec, block_geometry, build_legs
    from pushr.util.errors import ScenarioError

    scenario = _edge_scenario()
    with pytest.raises(ScenarioError, match=r"^blocks\[block1\]\.start: car footprint at the pre-contact pose"):
        validate(scenario)
    config = PlannerConfig()
    spec = AgentSpec("car1", 0, (1.0, 1.0, math.pi / 2), 0, build_legs(scenario, ["block1"], config), (0,))
    ws = scenario.workspace
    planner = AgentPlanner(
        spec, config, block_geometry(scenario, config.car), ws.placed_obstacles(), ws.arena.as_array()
    )
    trajectory, expanded = planner.plan([])
    assert trajectory is None and expanded == 0  # not one node expanded
    assert planner.failure is not None and planner.failure.before_search
    assert (planner.failure.robot, planner.failure.leg, planner.failure.block) == ("car1", "approach", "block1")
    # Through the pipeline (clearance attempt, then the fallback): the same failure, raised before any search.
    with pytest.raises(PlanningFailed) as info:
        plan_with_clearance(scenario, {"car1": ["block1"]}, config)
    assert str(info.value) == (
        "no plan: robot 'car1', approach leg to block 'block1': its pre-contact pose [3.000, -0.710, 1.571] "
        "leaves the arena [-0.5, -0.5, 4.5, 6.5] (found before searching)"
    )
    assert info.value.failure == planner.failure


# A valid scenario the planner's model cannot push: other robots' blocks stay at their starts for the whole plan.
BLOCKED_RUN_IN = Path(__file__).parent / "data" / "planning_failures" / "blocked_run_in.yaml"


def test_a_blocked_run_in_fails_before_searching_naming_robot_leg_and_block(cli, tmp_path: Path) -> None:
    s = load_scenario(BLOCKED_RUN_IN)  # valid: whether b2 is in the way depends on who pushes it first
    with pytest.raises(PlanningFailed) as info:
        plan_with_clearance(s, {"car1": ["b1"], "car2": ["b2"]}, PlannerConfig())
    failure = info.value.failure
    assert failure is not None and failure.before_search
    assert (failure.robot, failure.leg, failure.block) == ("car1", "approach", "b1")
    assert "its run-in to contact overlaps block 'b2' resting at its start" in str(info.value)
    # One robot pushing b2 out of the way first can do it.
    assert plan_scenario(s, {"car1": ["b2", "b1"], "car2": []}).trajectories["car1"].deliveries
    out = tmp_path / "p.json"
    result = cli("plan", str(BLOCKED_RUN_IN), "--assignment", "fixed", "--out", str(out))
    assert result.code == 3 and not out.exists()
    lines = result.err.strip().splitlines()
    assert len(lines) == 1 and "robot 'car1', approach leg to block 'b1'" in lines[0], result.err


def test_a_backoff_leg_onto_a_delivered_block_fails_before_searching() -> None:
    """car1 delivers b1 where b2's pre-contact pose is: the backoff-and-approach leg to b2 can never end."""
    s = load_scenario(BLOCKED_RUN_IN.with_name("backoff_onto_delivered.yaml"))
    with pytest.raises(PlanningFailed) as info:
        plan_with_clearance(s, {"car1": ["b1", "b2"]}, PlannerConfig())
    failure = info.value.failure
    assert failure is not None and failure.before_search
    assert (failure.robot, failure.leg, failure.block) == ("car1", "backoff", "b2")
    assert str(info.value) == (
        "no plan: robot 'car1', backoff leg to block 'b2': its pre-contact pose [2.000, 2.090, 1.571] "
        "overlaps block 'b1' where it was delivered (found before searching)"
    )


def test_schedule_yaml_uses_the_clockwise_yaw() -> None:
    s = load_scenario("S2.a")
    result = plan_scenario(s, assign(s).assignment)
    text = schedule_yaml(result)
    assert "schedule:" in text and "agent0:" in text
    first = result.trajectories["car1"].poses[0]
    assert f"yaw: {-first[2]}" in text.replace("yaw: -1.5708", f"yaw: {-1.5708}")


# ---- the CLI ----------------------------------------------------------------------------------------------
def test_cli_plan_and_check(cli, tmp_path: Path) -> None:
    out, png, sched = tmp_path / "p.json", tmp_path / "p.png", tmp_path / "s.yaml"
    result = cli("plan", "S2.a", "--out", str(out), "--png", str(png), "--schedule-yaml", str(sched), "--json")
    assert result.code == 0, result.err
    data = json.loads(result.out)
    for key in ("runtime_s", "makespan_s", "cost", "high_level_expanded", "low_level_expanded"):
        assert key in data
    plan = json.loads(out.read_text())
    assert plan["format"] == "pushr-plan/1" and plan["dt"] == 0.5
    assert set(plan["car"]) >= {"wheelbase", "width", "front", "rear", "block_offset"}
    assert set(plan["phases"]) == {"approach", "push", "backoff", "wait"}
    assert png.read_bytes()[:4] == b"\x89PNG" and sched.read_text().count("agent") >= 2
    check = cli("plan", "check", str(out), "--json")
    assert check.code == 0 and json.loads(check.out)["valid"] is True
    plan["robots"]["car1"]["states"][5]["x"] += 1.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(plan))
    failed = cli("plan", "check", str(bad))
    assert failed.code == 1 and "kinematics" in failed.out


def test_cli_plan_failures(cli, tmp_path: Path) -> None:
    out = tmp_path / "p.json"
    fixed = cli("plan", "S3.c", "--assignment", "fixed", "--out", str(out))
    assert fixed.code == 2 and "no fixed assignment" in fixed.err and not out.exists()
    steer = cli("plan", "S2.a", "--steer-push", "2", "--out", str(out))
    assert steer.code == 2 and "--steer-push" in steer.err
    both = cli("plan", "S2.a", "--mu", "0.3", "--steer-push", "0.2", "--out", str(out))
    assert both.code == 2 and "not allowed with argument" in both.err
    missing = cli("plan", "check", str(tmp_path / "none.json"))
    assert missing.code == 2 and "PLAN: cannot read" in missing.err


def test_cli_timeout_exits_3_without_a_plan_file(cli, tmp_path: Path) -> None:
    out = tmp_path / "p.json"
    result = cli("plan", "S4.b", "--assignment", "manual", "--time-limit", "0.001", "--out", str(out))
    assert result.code == 3, result.err
    assert len(result.err.strip().splitlines()) == 1 and not out.exists()


def test_occupancy_padding_overlaps_nothing() -> None:
    from pushr.models.footprint import footprints_overlap
    from pushr.planning.trajectory import ABSENT_BOX

    pad = np.stack([ABSENT_BOX, ABSENT_BOX])
    assert not footprints_overlap(pad, pad)


def test_clearance_is_kept_where_possible_and_dropped_where_not() -> None:
    """Plans keep PlannerConfig.clearance between robots, their blocks and resting blocks; S4.b's blocks are too
    close together for it, and the fallback plans it without (touching allowed)."""
    from pushr.models.footprint import Footprint, footprints_overlap
    from pushr.planning.model import block_geometry

    plan = planned("S4.a")
    assert plan["statistics"]["clearance_m"] == PlannerConfig().clearance > 0
    s4a = load_scenario("S4.a")
    result = plan_with_clearance(s4a, assign(s4a).assignment, PlannerConfig())
    blocks = block_geometry(s4a, PlannerConfig().car)
    n = max(t.length for t in result.trajectories.values())
    occ = [t.padded(n).occupancy(4 * (n - 1) + 1, Footprint.car(), blocks) for t in result.trajectories.values()]
    for i in range(len(occ)):
        for j in range(i + 1, len(occ)):
            assert not footprints_overlap(occ[i], occ[j], -0.999 * PlannerConfig().clearance).any()
    s4b = load_scenario("S4.b")
    with pytest.raises(PlanningFailed):
        plan_scenario(s4b, assign(s4b).assignment, PlannerConfig())
    assert planned("S4.b")["statistics"]["clearance_m"] == 0.0


def test_a_friction_beyond_the_cars_steering_plans_at_the_cars_limit(tmp_path: Path) -> None:
    """At mu 0.6 the stable set allows 0.401 rad while pushing, more than the car's 0.314 rad: the planner (and
    every other user of ``--mu`` / ``planner_mu``) gets the usable min(stable, car) limit."""
    from pushing_mechanics import PusherGeometry, steering_limit
    from pushr.cli.main import main
    from pushr.models.car import CarParams
    from pushr.models.push_steering import usable_push_steer

    car = CarParams()
    assert steering_limit(0.6, PusherGeometry()).steer_max_rad == pytest.approx(0.4014, abs=1e-4)
    assert usable_push_steer(0.6, car) == car.steer_max
    assert usable_push_steer(0.25, car) == pytest.approx(steering_limit(0.25, PusherGeometry()).steer_max_rad)
    out = tmp_path / "plan.json"
    assert main(["plan", "S2.a", "--mu", "0.6", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["phases"]["push"]["steer_limit"] == car.steer_max


class _LateClock:
    """A stand-in for the low-level search's ``time`` module whose clock reads long past any deadline."""

    @staticmethod
    def monotonic() -> float:
        return 1e18


def test_a_low_level_search_past_the_deadline_stops_the_planner_as_out_of_time(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The time limit holds inside a low-level search (every 32 expansions), and running out there is reported as
    the time limit, not as a robot that cannot finish its legs (the search must not prune the node for it)."""
    import pushr.planning.hybrid_astar as hybrid_astar

    scenario = load_scenario("S2.a")
    assignment = {r: list(b) for r, b in (scenario.assignment or {}).items()}
    monkeypatch.setattr(hybrid_astar, "time", _LateClock)
    with pytest.raises(PlanningFailed) as info:
        plan_scenario(scenario, assignment, PlannerConfig(), time_limit=60.0)
    assert "time limit ran out in car1's search" in str(info.value)
    assert "even without other robots" not in str(info.value)
    # without the strict deadline the low-level searches keep to their expansion limits only, and it plans
    result = plan_scenario(scenario, assignment, PlannerConfig(), time_limit=60.0, strict_deadline=False)
    assert set(result.trajectories) == set(scenario.robot_ids)
