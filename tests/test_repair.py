"""Re-planning from the current state (pushr.planning.repair): the geometry of the repair legs in closed form, and
repaired plans checked by their own end states and by an overlap test that shares nothing with the planner's."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from pushr.models.car import CarParams
from pushr.models.pose import Pose
from pushr.models.scenario import Block, Robot, Scenario
from pushr.models.workspace import Rect, Workspace
from pushr.planning.model import PlannerConfig
from pushr.planning.plan import RobotPlan
from pushr.planning.repair import (
    KeptPlan,
    RobotWork,
    WorkState,
    continue_push_leg,
    kept_occupancy,
    push_aim,
    reassigned,
    repair,
    state_scenario,
)

CAR = CarParams()
CONFIG = PlannerConfig()
D = CAR.axle_to_block(0.1)  # rear axle to the centre of a 0.1 m block flush on the bumper


def _scenario(blocks: tuple[Block, ...], robots: tuple[Robot, ...]) -> Scenario:
    return Scenario("repair-test", Workspace.from_bounds(Rect(0.0, 0.0, 6.0, 4.0)), robots, blocks)


def _corners(pose: np.ndarray, front: float, rear: float, half: float) -> np.ndarray:
    """The four corners of a rectangle [−rear, front] x [−half, half] in the frame of ``pose`` (x, y, yaw)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    local = np.array([[front, half], [front, -half], [-rear, -half], [-rear, half]])
    return pose[:2] + local @ np.array([[c, s], [-s, c]])


def _separated(a: np.ndarray, b: np.ndarray) -> bool:
    """Two convex polygons do not overlap (separating axis test on their edges' normals)."""
    for poly in (a, b):
        for k in range(len(poly)):
            edge = poly[(k + 1) % len(poly)] - poly[k]
            normal = np.array([-edge[1], edge[0]])
            pa, pb = a @ normal, b @ normal
            if pa.max() < pb.min() or pb.max() < pa.min():
                return True
    return False


def test_a_re_push_goes_straight_at_the_goal_from_where_the_block_lies() -> None:
    block = Block("b", (1.0, 1.0), (1.3, 1.0), goal_heading=0.5)
    scenario = _scenario((block,), (Robot("r", Pose(0.2, 1.0, 0.0)),))
    # the block slid to (1.2, 1.05) and turned by 0.4 rad: it is pushed at its goal all the same (the bumper turns
    # it flush), and delivered on that heading, not the scenario's 0.5 rad (a 0.11 m push has no room to turn)
    state = WorkState((RobotWork("r", (0.2, 1.0, 0.0), ("b",)),), {"b": (1.2, 1.05, 0.4)})
    now = state_scenario(scenario, state).block("b")
    heading = math.atan2(-0.05, 0.1)
    assert now.start == (1.2, 1.05) and now.goal == (1.3, 1.0)
    assert math.isclose(now.task.push_heading, heading) and math.isclose(now.goal_heading or 0.0, heading)


def test_an_off_axis_re_push_aims_at_the_point_of_its_line_nearest_the_goal() -> None:
    # the goal's projection on the line: 0.1 m ahead, and the residual 0.05 m to the side
    assert push_aim((1.0, 1.0), (1.1, 1.05), 0.0) == pytest.approx((1.1, 1.0), abs=1e-12)
    h = math.radians(30.0)  # 0.1 m at 30 degrees off: 0.1 cos 30 along the line
    aim = push_aim((0.0, 0.0), (0.1, 0.0), h)
    assert aim == pytest.approx((0.1 * math.cos(h) ** 2, 0.1 * math.cos(h) * math.sin(h)), abs=1e-12)
    assert push_aim((1.0, 1.0), (0.9, 1.0), 0.0) == (1.0, 1.0)  # a goal behind the block: no push ahead of it
    block = Block("b", (1.0, 1.0), (1.3, 1.0))
    scenario = _scenario((block,), (Robot("r", Pose(0.2, 1.0, 0.0)),))
    state = WorkState((RobotWork("r", (0.2, 1.0, 0.0), ("b",)),), {"b": (1.25, 1.05, 0.0)}, {"b": -0.5})
    now = state_scenario(scenario, state).block("b")
    assert now.task.push_heading == -0.5 and now.goal_heading == -0.5
    assert now.goal == pytest.approx(push_aim((1.25, 1.05), (1.3, 1.0), -0.5), abs=1e-12)


def test_a_continued_push_puts_the_block_at_its_lateral_offset_on_the_goal() -> None:
    block = Block("b", (1.0, 1.0), (3.0, 1.5))
    scenario = _scenario((block,), (Robot("r", Pose(0.5, 1.0, 0.0)),))
    e = 0.03  # the block sits 3 cm left of the bumper's centre
    work = RobotWork("r", (1.2, 1.1, 0.2), ("b",), pushing=True, lateral_offset=e, delivery_heading=0.25)
    now = state_scenario(scenario, WorkState((work,), {"b": (1.2 + D, 1.13, 0.2)}))
    leg = continue_push_leg(now, work, CONFIG)
    x, y, heading = leg.goal
    centre = (x + D * math.cos(heading) - e * math.sin(heading), y + D * math.sin(heading) + e * math.cos(heading))
    assert centre == pytest.approx((3.0, 1.5), abs=1e-9)
    assert leg.kind == "push" and math.isclose(heading, 0.25)  # reachable without a loop: the preferred heading


def _plan_line(robot: str, start: tuple[float, float], heading: float, steps: int) -> RobotPlan:
    """A robot driving straight at v_max on the planner's grid, then waiting."""
    dt, v = CONFIG.dt, CAR.v_max
    poses = [
        (start[0] + k * v * dt * math.cos(heading), start[1] + k * v * dt * math.sin(heading), heading)
        for k in range(steps + 1)
    ]
    return RobotPlan(
        robot,
        np.arange(steps + 1) * dt,
        np.array(poses),
        ("approach",) * steps + ("wait",),
        (None,) * (steps + 1),
        CONFIG.phase_limits(),
        CAR,
    )


def test_a_re_approach_delivers_the_block_where_it_lies_now() -> None:
    block = Block("b", (2.0, 2.0), (3.0, 2.0))
    scenario = _scenario((block,), (Robot("r", Pose(0.8, 2.0, 0.0)),))
    # the block was knocked 0.15 m aside and turned by 0.2 rad; the robot stands behind where it was
    state = WorkState((RobotWork("r", (1.2, 2.0, 0.0), ("b",)),), {"b": (2.3, 2.15, 0.2)})
    done = repair(scenario, state, CONFIG, ["r"], time_limit=10.0)
    plan = done.plans["r"]
    assert plan.poses[0] == pytest.approx((1.2, 2.0, 0.0))  # from where the robot is now
    assert plan.blocks[-2] == "b" and "push" in plan.phases
    heading = math.atan2(2.0 - 2.15, 3.0 - 2.3)
    contact = plan.poses[plan.phases.index("push")]
    assert math.isclose(math.cos(contact[2] - heading), 1.0, abs_tol=1e-6)  # pushed straight at the goal
    assert contact[:2] + D * np.array([math.cos(heading), math.sin(heading)]) == pytest.approx((2.3, 2.15), abs=0.02)
    x, y, yaw = plan.poses[-1]
    assert (x + D * math.cos(yaw), y + D * math.sin(yaw)) == pytest.approx((3.0, 2.0), abs=0.02)  # on its goal


def test_the_re_planned_robot_keeps_out_of_a_kept_robots_path() -> None:
    block = Block("b", (2.0, 1.0), (3.5, 1.0))
    robots = (Robot("r", Pose(0.6, 1.0, 0.0)), Robot("k", Pose(2.9, 3.0, -math.pi / 2)))
    scenario = _scenario((block,), robots)
    kept = _plan_line("k", (2.9, 3.0), -math.pi / 2, 16)  # drives down across the block's path, 3.2 m in 8 s
    state = WorkState(
        (RobotWork("r", (0.6, 1.0, 0.0), ("b",)), RobotWork("k", (2.9, 3.0, -math.pi / 2))),
        {"b": (2.0, 1.0, 0.0)},
    )
    done = repair(scenario, state, CONFIG, ["r"], {"k": KeptPlan(kept, 0.0)}, time_limit=10.0)
    plan = done.plans["r"]
    # both plans sampled at 0.05 s: the cars (the block on r's bumper while it pushes) never overlap
    t = np.arange(0.0, max(plan.duration, kept.duration) + 1e-9, 0.05)
    mine = np.column_stack([np.interp(t, plan.times, plan.poses[:, a]) for a in range(3)])
    theirs = np.column_stack([np.interp(t, kept.times, kept.poses[:, a]) for a in range(3)])
    half = 0.5 * CAR.width
    for p, q in zip(mine, theirs, strict=True):
        me = _corners(p, D + 0.05, CAR.rear_overhang, half)  # car and block together
        assert _separated(me, _corners(q, CAR.front, CAR.rear_overhang, half))


def test_a_kept_robot_is_an_obstacle_for_good_where_its_plan_ends() -> None:
    kept = _plan_line("k", (1.0, 1.0), 0.0, 4)
    constraints = kept_occupancy(KeptPlan(kept, 1.0), CONFIG, {})
    kinds = [c[0] for c in constraints]
    assert kinds == ["moving", "static"]
    # 1 s of the 2 s plan left: samples 0 .. 8 at a quarter step (0.125 s), the last one held for good
    assert [q for q, _ in constraints[0][1]] == list(range(8))
    assert constraints[1][1] == 8 and constraints[1][2] >= 10**9


def test_a_joint_repair_can_assign_the_remaining_blocks_anew() -> None:
    blocks = (Block("near_a", (1.0, 3.0), (4.0, 3.0)), Block("near_b", (1.0, 1.0), (4.0, 1.0)))
    robots = (Robot("a", Pose(0.2, 3.0, 0.0)), Robot("b", Pose(0.2, 1.0, 0.0)))
    scenario = _scenario(blocks, robots)
    crossed = WorkState(
        (RobotWork("a", (0.2, 3.0, 0.0), ("near_b",)), RobotWork("b", (0.2, 1.0, 0.0), ("near_a",))),
        {"near_a": (1.0, 3.0, 0.0), "near_b": (1.0, 1.0, 0.0)},
    )
    fresh = reassigned(scenario, crossed, ["a", "b"])
    assert fresh.work("a").blocks == ("near_a",) and fresh.work("b").blocks == ("near_b",)
    # a robot pushing a block keeps its work: nothing is left to assign anew
    pushing = replace(crossed.robots[0], pushing=True)
    kept = reassigned(scenario, replace(crossed, robots=(pushing, crossed.robots[1])), ["a", "b"])
    assert kept.work("a").blocks == ("near_b",) and kept.work("b").blocks == ("near_a",)


def test_a_lone_robot_with_a_block_at_its_rear_drives_forward_away_from_it_first() -> None:
    """A car that lost its block past its rear (the warehouse aisles: it overran it) moves away from it forwards:
    backing straight away, as from a block at its front, would drive into it (the guard then stops it for good)."""
    block = Block("b", (2.0, 2.0), (3.0, 2.0))
    scenario = _scenario((block,), (Robot("r", Pose(0.8, 2.0, 0.0)),))
    here = (2.15, 2.0, 0.0)  # the block's near face 0.02 m behind the rear bumper (at 2.07 m)
    state = WorkState((RobotWork("r", here, ("b",), leaving=True),), {"b": (2.0, 2.0, 0.0)})
    plan = repair(scenario, state, CONFIG, ["r"], time_limit=10.0).plans["r"]
    assert plan.phases[:2] == ("approach", "approach")
    np.testing.assert_allclose(plan.poses[:3], [here, (2.3, 2.0, 0.0), (2.45, 2.0, 0.0)], atol=1e-12)
    assert "push" in plan.phases


def test_a_lone_robot_flush_against_a_block_backs_straight_away_before_its_re_approach() -> None:
    block = Block("b", (2.0, 2.0), (3.0, 2.0))
    scenario = _scenario((block,), (Robot("r", Pose(0.8, 2.0, 0.0)),))
    # the block lies beside the car's front, 0.2 m to its left: a turn from here would swing the car into it
    here = (1.7, 1.8, 0.0)
    state = WorkState((RobotWork("r", here, ("b",), leaving=True),), {"b": (2.0, 2.0, 0.0)})
    plan = repair(scenario, state, CONFIG, ["r"], time_limit=10.0).plans["r"]
    assert plan.phases[:2] == ("backoff", "backoff")
    np.testing.assert_allclose(plan.times[:3], [0.0, 0.5, 1.0])
    np.testing.assert_allclose(plan.poses[:3], [here, (1.55, 1.8, 0.0), (1.4, 1.8, 0.0)], atol=1e-12)
    assert np.all(np.diff(plan.times) > 0) and "push" in plan.phases
    x, y, yaw = plan.poses[-1]
    assert (x + D * math.cos(yaw), y + D * math.sin(yaw)) == pytest.approx((3.0, 2.0), abs=0.02)
