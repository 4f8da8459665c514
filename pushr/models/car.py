"""Geometry and limits of the car-like pusher (MuSHR racecar defaults).

All lengths in metres along the car's body frame: origin at the rear-axle
centre, +x forward, +y to the left.  The footprint is the rectangle
``[-rear_overhang, front] x [-width/2, width/2]`` where ``front`` is the flat
bumper face, ``wheelbase + bumper_offset`` ahead of the rear axle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from pushr.util.errors import InputError


@dataclass(frozen=True, slots=True)
class CarParams:
    """A car-like robot with a flat front bumper.

    Defaults are the MuSHR car and the PuSHR paper (docs/conventions.md, "Defaults"):

    - ``wheelbase`` L = 0.29 m (MuSHR vesc config, upstream planner and MPC),
    - ``bumper_offset`` = 0.07 m, front axle to bumper face (upstream limit-surface config),
    - ``width`` = 0.25 m and ``rear_overhang`` = 0.08 m (MuSHR URDF, upstream planner),
    - ``v_max`` = 0.4 m/s, ``steer_max`` = 0.314 rad while approaching,
      ``steer_push`` = 0.17 rad while pushing (the paper; the upstream code used 0.35 / 0.18).
    """

    wheelbase: float = 0.29
    bumper_offset: float = 0.07
    width: float = 0.25
    rear_overhang: float = 0.08
    v_max: float = 0.4
    steer_max: float = 0.314
    steer_push: float = 0.17

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"car.{f.name}: expected a number, got {value!r}")
            if not math.isfinite(value):
                raise InputError(f"car.{f.name}: must be finite, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        for name in ("wheelbase", "width", "v_max", "steer_max", "steer_push"):
            if getattr(self, name) <= 0.0:
                raise InputError(f"car.{name}: must be > 0, got {getattr(self, name)!r}")
        for name in ("bumper_offset", "rear_overhang"):
            if getattr(self, name) < 0.0:
                raise InputError(f"car.{name}: must be >= 0, got {getattr(self, name)!r}")
        for name in ("steer_max", "steer_push"):
            if getattr(self, name) >= math.pi / 2:
                raise InputError(f"car.{name}: must be < pi/2 rad, got {getattr(self, name)!r}")

    @property
    def front(self) -> float:
        """Rear axle to the bumper face (m): the footprint's extent ahead of the rear axle."""
        return self.wheelbase + self.bumper_offset

    def axle_to_block(self, block_size: float = 0.1) -> float:
        """D, rear axle to the centre of a cube of side ``block_size`` flush on the bumper (m).

        With the defaults this is D = 0.29 + 0.07 + 0.05 = 0.41 m.
        """
        return self.front + 0.5 * block_size

    def curvature(self, steer: float) -> float:
        """Path curvature (1/m) of the rear axle for steering angle ``steer`` (rad)."""
        return math.tan(steer) / self.wheelbase

    def turning_radius(self, steer: float) -> float:
        """Rear-axle turning radius (m) for steering angle ``steer`` (rad); inf when straight."""
        t = math.tan(abs(steer))
        return math.inf if t == 0.0 else self.wheelbase / t


BUMPER_BEHIND_M = 0.12  # m a block's centre may be short of flush on the bumper and count as on it ...
BUMPER_AHEAD_M = 0.06  # ... and ahead of it (motion capture's noise, a block pushed a little crooked)


def bumper_offset(
    car: CarParams,
    pose: Sequence[float] | NDArray[np.float64],
    xy: Sequence[float] | NDArray[np.float64],
    block_size: float,
    ahead_m: float = BUMPER_AHEAD_M,
) -> float | None:
    """The lateral offset (m, car frame +y left) of the block whose centre is at ``xy`` (world, m) along the bumper
    of the car at rear-axle ``pose`` ``(x, y, yaw)``, or None when it is not on the bumper: its centre within
    ``BUMPER_BEHIND_M`` behind and ``ahead_m`` ahead of flush (``axle_to_block``), and over the bumper (its
    centre within half the car's and the block's widths, less 1 cm, of the bumper's centre)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = xy[0] - pose[0], xy[1] - pose[1]
    along, lateral = float(c * dx + s * dy), float(-s * dx + c * dy)
    reach = car.axle_to_block(block_size)
    half = 0.5 * (car.width + block_size)
    on = (reach - BUMPER_BEHIND_M <= along <= reach + ahead_m) and abs(lateral) < half - 0.01
    return lateral if on else None
