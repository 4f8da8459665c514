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
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from experiments.studies.synthetic import plan_from_arcs
from pushr.control.base import Observation, start_observation, warm_up
from pushr.control.factory import controller_spec, make_controller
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
    name: str,
    duration: float = 4.0,
    rate_hz: float = 50.0,
    warmup: int = 10,
    offset: float = 0.02,
    options: Mapping[str, Any] | None = None,
    reference_options: Mapping[str, Any] | None = None,
) -> tuple[np.ndarray, float, np.ndarray]:
    """(:func:`bench_controller`'s solve times, ms; the largest warm-up of the four controllers, ms; the control
    differences ``(calls, 2)`` (m/s, rad) from a reference controller, or an empty array).

    ``options``: the controller's options (:func:`~pushr.control.factory.make_controller`).  With
    ``reference_options`` a second controller of the same name with those options (IPOPT, say, for a fast
    solver) is called with every observation too, outside the timing, and its command compared per call."""
    plans = four_robot_plans()
    refs = [Reference(p) for p in plans]
    controllers = [make_controller(name, p, None, options) for p in plans]
    shadows = [make_controller(name, p, None, reference_options) for p in plans] if reference_options else []
    starts = [p.poses[0] for p in plans]
    warm_ms = max(
        warm_up(c, start_observation(p, starts[:i] + starts[i + 1 :]))
        for i, (c, p) in enumerate(zip(controllers, plans, strict=True))
    )
    for i, (c, p) in enumerate(zip(shadows, plans, strict=False)):
        warm_up(c, start_observation(p, starts[:i] + starts[i + 1 :]))
    times = np.arange(int(round(duration * rate_hz))) / rate_hz
    h = 1.0 / rate_hz
    samples: list[float] = []
    differences: list[tuple[float, float]] = []
    for k, t in enumerate(times):
        poses = np.array([r.pose_at(t) for r in refs])
        velocity = (np.array([r.pose_at(t + h)[:2] for r in refs]) - poses[:, :2]) / h
        for i, controller in enumerate(controllers):
            own = poses[i] + offset * np.array([-math.sin(poses[i, 2]), math.cos(poses[i, 2]), 0.0])
            rest = np.arange(len(plans)) != i
            obs = Observation(float(t), own, float(np.hypot(*velocity[i])), poses[rest], velocity[rest])
            command = controller(obs)
            if k >= warmup:
                samples.append(controller.diagnostics.solve_ms)
            if shadows:
                # the same observation, copied: a controller may write into its pose (the NMPC unwraps the yaw)
                other = shadows[i](replace(obs, pose=own.copy()))
                if k >= warmup:
                    differences.append((abs(command.v - other.v), abs(command.steer - other.steer)))
    return np.array(samples), warm_ms, np.array(differences).reshape(-1, 2)


def bench_controllers(
    names: Sequence[str],
    duration: float = 4.0,
    progress: Callable[[str], None] | None = None,
    solvers: Sequence[str] = (),
) -> list[dict[str, Any]]:
    """One row per controller: ``controller``, ``solve_ms_median``, ``solve_ms_p95`` (plus max and call count).

    ``solvers``: for every controller with a ``solver`` option (the NMPCs), one row per solver instead, with
    ``solver`` and its command's difference from IPOPT's on the same calls (``dv_median``/``dv_p95`` m/s,
    ``dsteer_median``/``dsteer_p95`` rad; 0 for IPOPT itself)."""
    from pushr.control.factory import option_names

    rows = []
    for name in names:
        has_solver = "solver" in option_names(controller_spec(name).params)
        for solver in solvers if has_solver and solvers else (None,):
            if progress is not None:
                progress(name if solver is None else f"{name} ({solver})")
            options = None if solver is None else {"solver": solver}
            reference = {"solver": "ipopt"} if solver not in (None, "ipopt") else None
            ms, warm_ms, diff = bench_controller_timed(name, duration, options=options, reference_options=reference)
            row: dict[str, Any] = {
                "controller": name,
                "solve_ms_median": float(np.median(ms)),
                "solve_ms_p95": float(np.percentile(ms, 95)),
                "solve_ms_max": float(ms.max()),
                "calls": int(ms.size),
                "neighbours": 3,
                "warmup_ms": warm_ms,
            }
            if solver is not None:
                row["solver"] = solver
                for key, column in (("dv", 0), ("dsteer", 1)):
                    values = diff[:, column] if len(diff) else np.zeros(1)
                    row[f"{key}_median"] = float(np.median(values))
                    row[f"{key}_p95"] = float(np.percentile(values, 95))
            rows.append(row)
    return rows
