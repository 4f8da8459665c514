"""The NH-TTC local controller (pushr.control.nhttc): goal sequence, pose reaching, push limits, avoidance, speed.

Closed loops use tests/control_helpers.py (exact kinematics, one-step actuation delay).  The controller is
deterministic by default (no wall-clock budget: ``max_iterations`` ends every descent); its speed is measured by
benchmarks/bench_control.py, not here.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from shapely.geometry import Polygon

from pushr.control.base import Command, Controller, Diagnostics, Observation
from pushr.control.nhttc import (
    BACKOFF,
    CONTACT,
    DELIVERY,
    PRE_CONTACT,
    NHTTCController,
    NHTTCParams,
    footprint_discs,
    time_to_collision,
)
from pushr.models.car import CarParams
from pushr.models.kinematics import step
from pushr.models.pose import compose, wrap_scalar
from pushr.planning.plan import RobotPlan

from .control_helpers import CAR, closed_loop, plan_from_arcs, straight_plan

DETERMINISTIC = NHTTCParams()  # the default: no wall-clock budget
RATE = 50.0


class Recorder:
    """Wraps a controller; records, per call, the pose, the command and the role of the goal it worked on."""

    def __init__(self, controller: NHTTCController) -> None:
        self.controller = controller
        self.name = controller.name
        self.reached: dict[int, tuple[float, NDArray[np.float64]]] = {}  # goal index -> (time, pose) when passed
        self.calls: list[tuple[float, NDArray[np.float64], Command, str]] = []
        self.diagnostics: Diagnostics = controller.diagnostics

    def __call__(self, obs: Observation) -> Command:
        before = self.controller.goal_index
        cmd = self.controller(obs)
        self.diagnostics = self.controller.diagnostics
        for k in range(before, self.controller.goal_index):
            self.reached[k] = (obs.t, obs.pose.copy())
        self.calls.append((obs.t, obs.pose.copy(), cmd, str(self.diagnostics.extra.get("goal_role", "done"))))
        return cmd


def block_point(pose: Any, plan: RobotPlan) -> NDArray[np.float64]:
    """The block centre on the bumper of a robot at ``pose`` (m, world frame)."""
    x, y, yaw = np.asarray(pose, dtype=float)
    return np.array([x, y]) + plan.default_axle_to_block * np.array([math.cos(yaw), math.sin(yaw)])


def footprint(pose: Any, car: CarParams = CAR) -> Polygon:
    """The car's footprint rectangle at ``pose``."""
    corners = np.array(
        [
            [-car.rear_overhang, -car.width / 2],
            [car.front, -car.width / 2],
            [car.front, car.width / 2],
            [-car.rear_overhang, car.width / 2],
        ]
    )
    world = compose(np.asarray(pose, dtype=float), np.column_stack([corners, np.zeros(len(corners))]))
    return Polygon(world[:, :2])


def pose_error(pose: NDArray[np.float64], goal: tuple[float, float, float]) -> tuple[float, float]:
    return math.hypot(pose[0] - goal[0], pose[1] - goal[1]), abs(wrap_scalar(float(pose[2]) - goal[2]))


# A plan whose pre-contact pose is 2.8 m ahead, 1 m to the left and turned by 0.8 rad from its start.
TURNING_ARCS = [(1.0, 0.0, "approach"), (1.5, 0.5, "approach"), (1.0, 0.0, "approach"), (1.0, 0.0, "push")]


@pytest.mark.parametrize("start", [(0.0, 0.0, 0.0), (0.0, 0.3, -0.3)])
def test_approach_then_push_reaches_every_goal(start: tuple[float, float, float]) -> None:
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(2.0, 0.0, "approach"), (2.0, 0.0, "push")])
    controller = NHTTCController(plan, DETERMINISTIC)
    assert controller.roles == [PRE_CONTACT, CONTACT, DELIVERY]
    pre, contact, delivery = (g.pose for g in controller.goals)
    assert pre == pytest.approx((1.5, 0.0, 0.0)) and contact == pytest.approx((2.0, 0.0, 0.0))
    rec = Recorder(controller)
    _, poses, commands = closed_loop(rec, start, 20.0)

    assert controller.done and controller.misses == []
    dist, heading = pose_error(rec.reached[0][1], pre)
    assert dist < 0.05 and heading < 0.1
    assert pose_error(rec.reached[1][1], contact)[0] < 0.05
    target = block_point(delivery, plan)
    assert np.hypot(*(block_point(rec.reached[2][1], plan) - target)) < 0.1
    # Then it stops for good, leaving the block at its goal.
    assert commands[-1] == Command(0.0, 0.0) and controller.diagnostics.status == "done"
    assert np.hypot(*(block_point(poses[-1], plan) - target)) < 0.1
    # Before the contact its bumper never passed the block's face (rear axle at most at the contact pose).
    before = np.array([p for t, p, _, _ in rec.calls if t < rec.reached[1][0]])
    assert before[:, 0].max() < contact[0] + 0.01


@pytest.mark.parametrize(
    "start", [(0.0, 0.0, 0.0), (0.0, 0.0, math.pi), (3.0, 0.0, 0.0), (-1.0, 0.0, math.pi / 2), (2.0, 0.3, 0.0)]
)
def test_reaches_a_turned_and_offset_pre_contact_pose(start: tuple[float, float, float]) -> None:
    """Goal beside, behind, ahead and across: the pose is reached within tolerance within 15 s."""
    plan = plan_from_arcs((0.0, 0.0, 0.0), TURNING_ARCS)
    controller = NHTTCController(plan, DETERMINISTIC)
    pre = controller.goals[0].pose
    assert math.hypot(pre[0], pre[1]) > 2.5 and abs(pre[1]) > 0.9 and abs(pre[2]) > 0.7
    rec = Recorder(controller)
    closed_loop(rec, start, 25.0)
    assert 0 in rec.reached and rec.reached[0][0] < 15.0
    dist, heading = pose_error(rec.reached[0][1], pre)
    assert dist < 0.05 and heading < 0.1
    assert controller.done and controller.misses == []


def test_push_commands_stay_in_the_stable_set() -> None:
    """Every command while pushing: forward and within the push steering limit (a curved push, started off-line)."""
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(1.5, 0.0, "approach"), (2.0, 0.4, "push")])
    phi_push = plan.limits["push"].steer_limit
    controller = NHTTCController(plan, DETERMINISTIC)
    rec = Recorder(controller)
    closed_loop(rec, (0.0, 0.25, 0.25), 25.0)
    pushing = [cmd for _, _, cmd, role in rec.calls if role == "delivery"]
    assert len(pushing) > 150
    assert all(abs(cmd.steer) <= phi_push + 1e-12 and cmd.v >= 0.0 for cmd in pushing)
    assert max(abs(cmd.steer) for cmd in pushing) > 0.5 * phi_push  # it did have to steer
    assert controller.done and controller.misses == []

    # Random poses and neighbours with the push goal active: every command is still in the set.
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(200):
        controller = NHTTCController(plan, DETERMINISTIC)
        controller.goal_index = 2
        pose = np.array([rng.uniform(0.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi)])
        others = np.column_stack([rng.uniform(0, 4, 2), rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2)])
        cmd = controller(Observation(0.0, pose, 0.0, others, rng.uniform(-0.4, 0.4, (2, 2))))
        if controller.diagnostics.extra.get("goal_role") == "delivery":
            checked += 1
            assert abs(cmd.steer) <= phi_push + 1e-12 and cmd.v >= 0.0
    assert checked > 50  # the others are beyond the goal point: the push counts as done there


def run_robots(
    plans: list[RobotPlan], starts: list[tuple[float, float, float]], duration: float, params: NHTTCParams
) -> tuple[list[NHTTCController], NDArray[np.float64]]:
    """Run several robots closed loop (each sees the others' poses and velocities); returns controllers, poses (T, n, 3)."""
    controllers = [NHTTCController(plan, params) for plan in plans]
    poses = np.array(starts, dtype=float)
    velocity = np.zeros((len(plans), 2))
    pending = [Command(0.0, 0.0)] * len(plans)  # one-step actuation delay
    history = []
    dt = 1.0 / RATE
    for k in range(int(duration * RATE)):
        commands = []
        for i, controller in enumerate(controllers):
            rest = [j for j in range(len(plans)) if j != i]
            commands.append(controller(Observation(k * dt, poses[i].copy(), 0.0, poses[rest], velocity[rest])))
        new = np.array([step(poses[i], pending[i].v, pending[i].steer, dt, CAR.wheelbase) for i in range(len(plans))])
        velocity = (new[:, :2] - poses[:, :2]) / dt
        poses, pending = new, commands
        history.append(poses.copy())
        if all(c.done for c in controllers):
            break
    return controllers, np.array(history)


@pytest.mark.parametrize("lateral", [0.0, 0.05])
def test_head_on_robots_pass_each_other(lateral: float) -> None:
    """Two robots driving at each other on one line (each to a block beyond the other) swerve, pass and deliver."""
    length = 6.0
    a = plan_from_arcs((0.0, 0.0, 0.0), [(length, 0.0, "approach"), (1.0, 0.0, "push")], robot="a")
    b_start = (length + 2.0, lateral, math.pi)
    b = plan_from_arcs(b_start, [(length, 0.0, "approach"), (1.0, 0.0, "push")], robot="b")
    controllers, history = run_robots([a, b], [(0.0, 0.0, 0.0), b_start], 30.0, DETERMINISTIC)
    axle_distance = np.hypot(*(history[:, 0, :2] - history[:, 1, :2]).T)
    assert axle_distance.min() > 0.4  # side by side, 0.25 m wide cars: bodies >= 0.15 m apart
    _, blind = run_robots([a, b], [(0.0, 0.0, 0.0), b_start], 30.0, NHTTCParams(ttc_weight=0.0))
    assert np.hypot(*(blind[:, 0, :2] - blind[:, 1, :2]).T).min() < axle_distance.min() - 0.3  # no TTC: they meet
    gap = min(footprint(p[0]).distance(footprint(p[1])) for p in history[::2])
    assert gap > 0.1  # the bodies stay apart by about the safety radius
    assert all(c.done and c.misses == [] for c in controllers)


def test_goes_around_a_standing_robot() -> None:
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(5.0, 0.0, "approach"), (1.0, 0.0, "push")])
    standing = np.array([[2.5, 0.05, math.pi]])
    controller = NHTTCController(plan, DETERMINISTIC)
    _, poses, _ = closed_loop(controller, (0.0, 0.0, 0.0), 25.0, others=lambda t: (standing, np.zeros((1, 2))))
    other = footprint(standing[0])
    assert min(footprint(p).distance(other) for p in poses[::5]) > 0.05
    assert controller.done and controller.misses == []


def test_backs_off_and_avoids_its_delivered_block() -> None:
    """Two pushes; after the first delivery the robot backs off and never runs into the block it left."""
    arcs = [
        (1.0, 0.0, "approach"),
        (1.0, 0.0, "push"),
        (-0.8, 0.0, "backoff"),
        (2.0, 0.8, "approach"),
        (0.6, 0.0, "approach"),
        (1.0, 0.0, "push"),
    ]
    plan = plan_from_arcs((0.0, 0.0, 0.0), arcs)
    controller = NHTTCController(plan, DETERMINISTIC)
    assert controller.roles == [PRE_CONTACT, CONTACT, DELIVERY, BACKOFF, PRE_CONTACT, CONTACT, DELIVERY]
    rec = Recorder(controller)
    closed_loop(rec, (0.0, 0.0, 0.0), 30.0)
    assert controller.done and controller.misses == []
    delivered_at, pose = rec.reached[2]
    left = block_point(pose, plan)
    assert np.hypot(*(left - block_point(controller.goals[2].pose, plan))) < 0.1
    half = 0.5 * 2.0 * (plan.default_axle_to_block - CAR.front)
    block = Polygon([left + (sx * half, sy * half) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    after = [(t, p, cmd) for t, p, cmd, _ in rec.calls if t > delivered_at]
    assert after[0][2].v <= 0.0  # backing away, not pushing on
    # The bumper may touch the resting block, not penetrate it (5 mm for the one-step delay).
    assert all(footprint(p).intersection(block).area < 0.005 * 0.1 for _, p, _ in after)
    assert min(footprint(p).distance(block) for t, p, _ in after if t > delivered_at + 1.0) > 0.02


def test_time_to_collision_is_exact_for_straight_approaches() -> None:
    times = np.linspace(0.0, 1.5, 16)
    # One own disc driving +x at 0.4 m/s from x = 0; obstacles: head-on at 0.4 m/s from x = 1.5, standing at
    # x = 1.0, beside the path, overlapping and closing, overlapping and opening.
    x = (0.4 * times)[None, None, :]
    y = np.zeros_like(x)
    obstacles = np.stack(
        [
            np.column_stack([1.5 - 0.4 * times, np.zeros_like(times)]),
            np.column_stack([np.full_like(times, 1.0), np.zeros_like(times)]),
            np.column_stack([0.4 * times, np.full_like(times, 1.0)]),
            np.column_stack([np.full_like(times, 0.3), np.zeros_like(times)]),
            np.column_stack([-0.1 - 0.5 * times, np.zeros_like(times)]),
        ]
    )
    tau = time_to_collision(x, y, obstacles, np.full(5, 0.5), times)[0]
    assert tau[0] == pytest.approx((1.5 - 0.5) / 0.8, abs=1e-9)
    assert tau[1] == pytest.approx((1.0 - 0.5) / 0.4, abs=1e-9)
    assert tau[2] == math.inf and tau[3] == 0.0 and tau[4] == math.inf


def test_footprint_discs_cover_the_footprint() -> None:
    rng = np.random.default_rng(3)
    for extension in (0.0, 0.1):
        points = np.column_stack(
            [
                rng.uniform(-CAR.rear_overhang, CAR.front + extension, 2000),
                rng.uniform(-CAR.width / 2, CAR.width / 2, 2000),
            ]
        )
        for count in (1, 2, 3):
            offsets, radius = footprint_discs(CAR, extension, count)
            distance = np.hypot(points[:, None, 0] - offsets[None, :], points[:, None, 1]).min(axis=1)
            assert distance.max() <= radius + 1e-12
    offsets, radius = footprint_discs(CAR)
    assert offsets == pytest.approx([0.03, 0.25]) and radius == pytest.approx(math.hypot(0.11, 0.125))


def test_interface_and_a_plan_without_pushes() -> None:
    controller = NHTTCController(straight_plan(2.0), DETERMINISTIC)
    assert isinstance(controller, Controller) and controller.name == "nhttc"
    assert controller.goals == [] and controller.done
    assert controller(Observation(0.0, np.zeros(3), 0.0)) == Command(0.0, 0.0)
    assert controller.diagnostics.status == "done"

    plan = plan_from_arcs((0.0, 0.0, 0.0), TURNING_ARCS)
    controller = NHTTCController(plan)
    cmd = controller(Observation(0.0, np.zeros(3), 0.0))
    d = controller.diagnostics
    assert d.status == "ok" and cmd.v > 0.0 and abs(cmd.steer) <= plan.limits["approach"].steer_limit
    assert set(d.cost_terms) == {"goal", "heading", "effort", "ttc", "total"}
    assert d.cost_terms["total"] == pytest.approx(sum(v for k, v in d.cost_terms.items() if k != "total"))
    assert d.extra["goal_index"] == 0 and d.extra["goal_role"] == "pre-contact" and d.extra["tau_min"] == math.inf
    assert d.extra["iterations"] >= 0 and d.extra["evaluations"] > 0 and d.solve_ms > 0.0
    with pytest.raises(ValueError):
        NHTTCParams(max_ttc=0.0)
