"""The planner's per-phase steering limits for a car, as the controllers read them (:class:`PhaseLimits`)."""

from __future__ import annotations

from pushr.control.base import PhaseLimits
from pushr.models.car import CarParams


def phase_limits(car: CarParams) -> dict[str, PhaseLimits]:
    """The planner's phase profiles for ``car``: approach and backoff may reverse, push is limited to steer_push."""
    return {
        "approach": PhaseLimits(car.steer_max, True),
        "push": PhaseLimits(car.steer_push, False),
        "backoff": PhaseLimits(car.steer_max, True),
        "wait": PhaseLimits(car.steer_max, False),
    }


__all__ = ["phase_limits"]
