"""``pushr mpc bench``: per-call solve time of each controller on a fixed 4-robot situation.

Four robots approach a 2 m square's centre from its four sides, each turning left into a pushing arc, so
that every robot has three neighbours within ~2.5 m (inside the collision terms' reach) for the whole run.
Every controller is called for each robot at 50 Hz along its plan for ``duration`` seconds, with its own
pose 2 cm off the plan and the neighbours at their planned poses and velocities; the controllers' own
``Diagnostics.solve_ms`` (the whole call: problem update and solve) are collected, after ``warmup`` calls
per robot that are not counted (cold solver, the first estimates).  Before the first call each controller is
warmed up (:func:`~pushr.control.base.warm_up`: numba kernels compiled or loaded, CasADi functions run once);
that time is reported apart, ``warmup_ms`` (the largest of the four robots'), and is in no solve time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from experiments.studies.synthetic import plan_from_arcs
from pushr.control.base import Observation, start_observation, warm_up
from pushr.control.factory import make_controller
from pushr.control.reference import Reference
from pushr.planning.plan import RobotPlan


def four_robot_plans() -> list[RobotPlan]:
    """The fixed situation: four robots, each 1.2 m of approach then a 2 m pushing arc of radius 3 m."""
    plans = []
    for i in range(4):
        yaw = i * math.pi / 2
        start = (-2.0 * math.cos(yaw) - 0.3 * math.sin(yaw), -2.0 * math.sin(yaw) + 0.3 * math.cos(yaw), yaw)
        plans.append(plan_from_arcs(start, [(1.2, 0.0, "approach"), (2.0, 1.0 / 3.0, "push")], robot=f"car{i + 1}"))
    return plans


def bench_controller(
    name: str, duration: float = 4.0, rate_hz: float = 50.0, warmup: int = 10, offset: float = 0.02
) -> np.ndarray:
    """Solve times (ms) of every counted call of controller ``name`` on :func:`four_robot_plans`."""
    return bench_controller_timed(name, duration, rate_hz, warmup, offset)[0]


def bench_controller_timed(
    name: str, duration: float = 4.0, rate_hz: float = 50.0, warmup: int = 10, offset: float = 0.02
) -> tuple[np.ndarray, float]:
    """(:func:`bench_controller`'s solve times, ms; the largest warm-up of the four controllers, ms)."""
    plans = four_robot_plans()
    refs = [Reference(p) for p in plans]
    controllers = [make_controller(name, p) for p in plans]
    starts = [p.poses[0] for p in plans]
    warm_ms = max(
        warm_up(c, start_observation(p, starts[:i] + starts[i + 1 :]))
        for i, (c, p) in enumerate(zip(controllers, plans, strict=True))
    )
    times = np.arange(int(round(duration * rate_hz))) / rate_hz
    h = 1.0 / rate_hz
    samples: list[float] = []
    for k, t in enumerate(times):
        poses = np.array([r.pose_at(t) for r in refs])
        velocity = (np.array([r.pose_at(t + h)[:2] for r in refs]) - poses[:, :2]) / h
        for i, controller in enumerate(controllers):
            own = poses[i] + offset * np.array([-math.sin(poses[i, 2]), math.cos(poses[i, 2]), 0.0])
            rest = np.arange(len(plans)) != i
            controller(Observation(float(t), own, float(np.hypot(*velocity[i])), poses[rest], velocity[rest]))
            if k >= warmup:
                samples.append(controller.diagnostics.solve_ms)
    return np.array(samples), warm_ms


def bench_controllers(
    names: Sequence[str], duration: float = 4.0, progress: Callable[[str], None] | None = None
) -> list[dict[str, Any]]:
    """One row per controller: ``controller``, ``solve_ms_median``, ``solve_ms_p95`` (plus max and call count)."""
    rows = []
    for name in names:
        if progress is not None:
            progress(name)
        ms, warm_ms = bench_controller_timed(name, duration)
        rows.append(
            {
                "controller": name,
                "solve_ms_median": float(np.median(ms)),
                "solve_ms_p95": float(np.percentile(ms, 95)),
                "solve_ms_max": float(ms.max()),
                "calls": int(ms.size),
                "neighbours": 3,
                "warmup_ms": warm_ms,
            }
        )
    return rows
