"""The steering limit the planner uses while pushing, derived for a friction coefficient.

One place turns a friction coefficient into the planner's ``steer_push`` (``pushr plan --mu``, ``pushr assign
--mu``, the experiments' ``planner_mu`` override): the stable-pushing limit of :mod:`pushing_mechanics` for the
car's geometry, capped by the car's own steering limit ``steer_max`` (at a high friction the stable set allows
more steering than the car has; planning with it would give turns the car cannot drive).
"""

from __future__ import annotations

from pushing_mechanics import PusherGeometry, steering_limit
from pushr.models.car import CarParams


def usable_push_steer(mu: float, car: CarParams, block_size: float = 0.1) -> float:
    """min(stable steering limit while pushing a centred ``block_size`` m cube at friction ``mu``, car.steer_max),
    in rad (the ellipsoidal limit-surface model, uniform pressure: the paper's)."""
    geometry = PusherGeometry(
        car.wheelbase, car.bumper_offset, block_size=block_size, bumper_width=car.width, steer_max=car.steer_max
    )
    return float(steering_limit(mu, geometry).usable_steer_rad)
