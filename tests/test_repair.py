"""Re-planning from the current state (pushr.planning.repair): the geometry of the repair legs in closed form, and
repaired plans checked by their own end states and by an overlap test that shares nothing with the planner's."""

from __future__ import annotations

import math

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
    face_heading,
    kept_occupancy,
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


@pytest.mark.parametrize(
    ("yaw", "direction", "expected"),
    [
        (0.0, 0.1, 0.0),
        (0.0, 1.0, math.pi / 2),
        (0.44, 0.0, 0.44),
        (0.44, 2.1, 0.44 + math.pi / 2),
        (0.0, -2.5, math.pi),
    ],
)
def test_the_face_pushed_is_the_one_nearest_the_line_to_the_goal(yaw: float, direction: float, expected: float) -> None:
    got = face_heading(yaw, direction)
    assert math.isclose(math.cos(got), math.cos(expected), abs_tol=1e-12)
    assert math.isclose(math.sin(got), math.sin(expected), abs_tol=1e-12)
    assert abs(math.remainder(got - yaw, math.pi / 2)) < 1e-12  # a face of the block, whatever its yaw


def test_a_short_re_push_aims_at_the_point_of_its_line_nearest_the_goal() -> None:
    block = Block("b", (1.0, 1.0), (1.3, 1.0))
    scenario = _scenario((block,), (Robot("r", Pose(0.2, 1.0, 0.0)),))
    # the block slid to (1.2, 1.05), turned 0.1 rad: pushed on its face at 0.1 rad, it can only move along it
    state = WorkState((RobotWork("r", (0.2, 1.0, 0.0), ("b",)),), {"b": (1.2, 1.05, 0.1)})
    now = state_scenario(scenario, state).block("b")
    assert now.start == (1.2, 1.05)
    assert math.isclose(now.task.push_heading, 0.1) and math.isclose(now.goal_heading or 0.0, 0.1)
    ahead = 0.1 * math.cos(0.1) - 0.05 * math.sin(0.1)  # (goal - block) along the face's normal
    assert now.goal == pytest.approx((1.2 + ahead * math.cos(0.1), 1.05 + ahead * math.sin(0.1)), abs=1e-12)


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
    face = face_heading(0.2, math.atan2(2.0 - 2.15, 3.0 - 2.3))
    assert math.isclose(face, 0.2)
    x, y, heading = plan.poses[-1]
    assert math.isclose(math.cos(heading - face), 1.0, abs_tol=1e-6)  # pushed straight on that face
    first_push = plan.phases.index("push")
    contact = plan.poses[first_push]
    assert contact[:2] + D * np.array([math.cos(face), math.sin(face)]) == pytest.approx((2.3, 2.15), abs=0.02)
    centre = np.array([x + D * math.cos(heading), y + D * math.sin(heading)])
    ahead = np.dot([3.0 - 2.3, 2.0 - 2.15], [math.cos(face), math.sin(face)])
    assert centre == pytest.approx(np.array([2.3, 2.15]) + ahead * np.array([math.cos(face), math.sin(face)]), abs=0.02)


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
