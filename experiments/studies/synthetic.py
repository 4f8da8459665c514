"""Hand-made robot plans (straight lines, arcs, their sequences): for ``pushr mpc bench``, tests and demos.

A planner's plan is a :class:`~pushr.planning.plan.Plan` (``Plan.robot_plan``); these build the same :class:`RobotPlan`
directly from a list of constant-curvature pieces driven at constant speed on the plan's 0.5 s grid.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from pushr.models.car import CarParams
from pushr.models.kinematics import arc_step
from pushr.planning.model import PlannerConfig
from pushr.planning.plan import PhaseLimits, RobotPlan


def plan_from_arcs(
    start: Sequence[float],
    arcs: Sequence[tuple[float, float, str]],
    dt: float = 0.5,
    v: float = 0.4,
    hold: int = 4,
    robot: str = "car1",
    car: CarParams | None = None,
    limits: Mapping[str, PhaseLimits] | None = None,
) -> RobotPlan:
    """A plan driving ``arcs`` = [(length m (negative: reverse), curvature 1/m, phase), ...] at speed ``v``
    (m/s) on a ``dt`` s grid from ``start`` (x, y, yaw), then waiting ``hold`` steps."""
    car = car or CarParams()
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
    return RobotPlan(
        robot,
        np.arange(k, dtype=float) * dt,
        np.array(poses),
        tuple(phases),
        tuple([None] * k),
        dict(limits) if limits is not None else phase_limits(car),
        car,
    )


def phase_limits(car: CarParams) -> dict[str, PhaseLimits]:
    """The planner's phase limits for ``car`` at its defaults (:meth:`PlannerConfig.phase_limits`)."""
    return PlannerConfig(car=car).phase_limits()


__all__ = ["phase_limits", "plan_from_arcs"]
