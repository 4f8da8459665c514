"""Shared helpers for controller tests: hand-made plans (straight lines, arcs) and a tiny closed loop.

The closed loop integrates the car exactly (pushr.models.kinematics.step) at the controller rate, optionally with
a one-step actuation delay; it is deliberately independent of pushr.sim so controller tests stand alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from experiments.studies.synthetic import phase_limits, plan_from_arcs
from pushr.control.base import Command, Controller, Diagnostics, Observation
from pushr.models.car import CarParams
from pushr.models.kinematics import step
from pushr.planning.plan import RobotPlan

CAR = CarParams()
LIMITS = phase_limits(CAR)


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
    from pushr.models.kinematics import arc_samples  # noqa: F401 - keep imports local and explicit

    fine = []
    for a, b in zip(plan.poses[:-1], plan.poses[1:], strict=True):
        for f in np.linspace(0.0, 1.0, 21):
            fine.append(a[:2] + f * (b[:2] - a[:2]))  # 2 cm steps along 0.2 m chords: < 1 mm sagitta here
    fine_arr = np.array(fine)
    return np.min(np.hypot(poses[:, None, 0] - fine_arr[None, :, 0], poses[:, None, 1] - fine_arr[None, :, 1]), axis=1)


def closed_loop_many(
    controllers: Sequence[Controller],
    starts: Sequence[Sequence[float]],
    duration: float,
    rate: float = 50.0,
    delay_steps: int = 1,
    car: CarParams = CAR,
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[list[Command]]]:
    """Run several robots closed loop, each seeing the others' poses and finite-difference velocities.

    Returns (times (N,), poses (N, R, 3), commands per robot).
    """
    dt = 1.0 / rate
    poses = np.array(starts, dtype=float)
    velocity = np.zeros((len(poses), 2))
    speed = np.zeros(len(poses))
    pending = [[Command(0.0, 0.0)] * delay_steps for _ in controllers]
    times, trace = [], []
    commands: list[list[Command]] = [[] for _ in controllers]
    for k in range(int(round(duration * rate))):
        t = k * dt
        applied = []
        for i, controller in enumerate(controllers):
            rest = np.arange(len(poses)) != i
            cmd = controller(
                Observation(t, poses[i].copy(), float(speed[i]), poses[rest].copy(), velocity[rest].copy())
            )
            commands[i].append(cmd)
            pending[i].append(cmd)
            applied.append(pending[i].pop(0))
        v = np.clip([c.v for c in applied], -car.v_max, car.v_max)
        phi = np.clip([c.steer for c in applied], -car.steer_max, car.steer_max)
        new = step(poses, v, phi, dt, car.wheelbase)
        velocity = (new[:, :2] - poses[:, :2]) / dt
        poses, speed = new, v
        times.append(t + dt)
        trace.append(poses.copy())
    return np.array(times), np.array(trace), commands


@dataclass
class Recorder:
    """Wraps a formal MPC (NMPC, LTV-MPC), keeping every call's diagnostics, predicted controls and states, and
    the per-step bounds it imposed."""

    mpc: Any
    name: str = "recorder"
    diagnostics: Diagnostics = field(default_factory=Diagnostics)
    observations: list[Observation] = field(default_factory=list)
    diags: list[Diagnostics] = field(default_factory=list)
    controls: list[NDArray[np.float64]] = field(default_factory=list)
    states: list[NDArray[np.float64]] = field(default_factory=list)
    steer_limits: list[NDArray[np.float64]] = field(default_factory=list)
    v_min: list[NDArray[np.float64]] = field(default_factory=list)

    def __call__(self, obs: Observation) -> Command:
        cmd = self.mpc(obs)
        self.diagnostics = self.mpc.diagnostics
        self.observations.append(obs)
        self.diags.append(self.mpc.diagnostics)
        self.controls.append(self.mpc.predicted_controls.copy())
        self.states.append(self.mpc.predicted_states.copy())
        self.steer_limits.append(self.mpc.steer_limits.copy())
        self.v_min.append(self.mpc.v_min.copy())
        return cmd
