"""Shared helpers for controller tests: hand-made plans (straight lines, arcs) and a tiny closed loop.

The closed loop integrates the car exactly (pushr.kinematics.step) at the controller rate, optionally with
a one-step actuation delay; it is deliberately independent of pushr.sim so controller tests stand alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from pushr.car import CarParams
from pushr.control.base import Command, Controller, Observation, PhaseLimits, RobotPlan
from pushr.kinematics import arc_step, step

CAR = CarParams()
LIMITS = {
    "approach": PhaseLimits(CAR.steer_max, True),
    "push": PhaseLimits(CAR.steer_push, False),
    "backoff": PhaseLimits(CAR.steer_max, True),
    "wait": PhaseLimits(CAR.steer_max, False),
}


def plan_from_arcs(
    start: Sequence[float],
    arcs: Sequence[tuple[float, float, str]],
    dt: float = 0.5,
    v: float = 0.4,
    hold: int = 4,
    robot: str = "car1",
) -> RobotPlan:
    """A plan driving ``arcs`` = [(length m, curvature 1/m, phase), ...] at speed ``v``, then waiting ``hold`` steps."""
    poses = [np.array(start, dtype=float)]
    phases: list[str] = []
    for length, kappa, phase in arcs:
        n = max(1, round(abs(length) / (abs(v) * dt)))
        for _ in range(n):
            poses.append(arc_step(poses[-1], math.copysign(abs(v) * dt, length), kappa))
            phases.append(phase)
    for _ in range(hold):
        poses.append(poses[-1].copy())
        phases.append("wait")
    phases.append("wait")
    k = len(poses)
    return RobotPlan(robot, np.arange(k) * dt, np.array(poses), tuple(phases), tuple([None] * k), LIMITS, CAR)


def straight_plan(length: float = 4.0, phase: str = "approach", **kw: object) -> RobotPlan:
    return plan_from_arcs((0.0, 0.0, 0.0), [(length, 0.0, phase)], **kw)  # type: ignore[arg-type]


def arc_plan(radius: float = 2.0, angle: float = math.pi / 2, phase: str = "approach", **kw: object) -> RobotPlan:
    return plan_from_arcs((0.0, 0.0, 0.0), [(radius * angle, 1.0 / radius, phase)], **kw)  # type: ignore[arg-type]


def closed_loop(
    controller: Controller,
    start: Sequence[float],
    duration: float,
    rate: float = 50.0,
    delay_steps: int = 1,
    others: Callable[[float], tuple[NDArray[np.float64], NDArray[np.float64]]] | None = None,
    car: CarParams = CAR,
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[Command]]:
    """Run one robot closed loop; returns (times, poses (N, 3), commands).

    ``others(t)`` gives the other robots' poses (n, 3) and velocities (n, 2) at time t.
    """
    dt = 1.0 / rate
    pose = np.array(start, dtype=float)
    speed = 0.0
    pending = [Command(0.0, 0.0)] * delay_steps
    times, poses, commands = [], [], []
    for k in range(int(round(duration * rate))):
        t = k * dt
        o, ov = others(t) if others is not None else (np.zeros((0, 3)), np.zeros((0, 2)))
        cmd = controller(Observation(t, pose.copy(), speed, o, ov))
        commands.append(cmd)
        pending.append(cmd)
        applied = pending.pop(0)
        v = float(np.clip(applied.v, -car.v_max, car.v_max))
        phi = float(np.clip(applied.steer, -car.steer_max, car.steer_max))
        pose = step(pose, v, phi, dt, car.wheelbase)
        speed = v
        times.append(t + dt)
        poses.append(pose.copy())
    return np.array(times), np.array(poses), commands


def cross_track(plan: RobotPlan, poses: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance of each pose to the planned path (dense, brute force: an independent check)."""
    from pushr.kinematics import arc_samples  # noqa: F401 - keep imports local and explicit

    fine = []
    for a, b in zip(plan.poses[:-1], plan.poses[1:], strict=True):
        for f in np.linspace(0.0, 1.0, 21):
            fine.append(a[:2] + f * (b[:2] - a[:2]))  # 2 cm steps along 0.2 m chords: < 1 mm sagitta here
    fine_arr = np.array(fine)
    return np.min(np.hypot(poses[:, None, 0] - fine_arr[None, :, 0], poses[:, None, 1] - fine_arr[None, :, 1]), axis=1)
