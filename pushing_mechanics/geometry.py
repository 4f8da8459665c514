"""The pusher-block geometry and the pressure distribution of the block on the floor.

Frames and units: metres and radians.  The *car frame* has its origin at the
rear-axle centre, +x forward, +y to the left.  The *block frame* has its origin
at the block's centre with +x the push direction (the bumper's normal) and the
bumper face at x = -a, a = block_size / 2.  With the block flush on the bumper
the two frames differ by a translation: the block centre sits at
``(D, lateral_offset)`` in the car frame, D = wheelbase + bumper_offset + a.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pushing_mechanics.errors import MechanicsInputError

# The limit surface's moment scale c = m_max / f_max is the mean distance of the
# support area from the block's centre (Lynch & Mason), for a square block of side s:
PRESSURE_DISTRIBUTIONS = ("uniform-square", "disc", "corners")


def pressure_c(pressure: str | float, block_size: float) -> float:
    """Limit-surface moment arm c (m) for a named pressure distribution or a user value.

    - ``uniform-square``: uniform pressure on the square, c = s (sqrt 2 + ln(1 + sqrt 2)) / 6 = 0.3826 s;
    - ``disc``: uniform pressure on the circumscribed disc of radius rho = s / sqrt 2, c = 2 rho / 3
      (the upstream limit_surface script's model);
    - ``corners``: all weight on the four corners, c = s / sqrt 2 (the largest possible c);
    - a number: c itself, in (0, s / sqrt 2].
    """
    if isinstance(pressure, str):
        if pressure == "uniform-square":
            return block_size * (math.sqrt(2.0) + math.log(1.0 + math.sqrt(2.0))) / 6.0
        if pressure == "disc":
            return 2.0 * (block_size / math.sqrt(2.0)) / 3.0
        if pressure == "corners":
            return block_size / math.sqrt(2.0)
        try:
            pressure = float(pressure)
        except ValueError:
            names = ", ".join(PRESSURE_DISTRIBUTIONS)
            raise MechanicsInputError(
                "pressure", f"unknown distribution {pressure!r} (use {names} or a number c in m)"
            ) from None
    c = float(pressure)
    c_max = block_size / math.sqrt(2.0)
    if not (math.isfinite(c) and 0.0 < c <= c_max + 1e-12):
        raise MechanicsInputError(
            "pressure", f"c must be in (0, {c_max:.4g}] m for a {block_size:g} m block, got {c:g}"
        )
    return c


@dataclass(frozen=True, slots=True)
class PusherGeometry:
    """A car with a flat bumper pushing a square block flush on it.

    ``wheelbase`` L, ``bumper_offset`` b (front axle to bumper face), ``block_size`` s,
    ``lateral_offset`` e (block centre along the bumper, +left, |e| <= s/2), all in m;
    ``pressure``: a name of :data:`PRESSURE_DISTRIBUTIONS` or the moment arm c in m;
    ``bumper_width`` w (m): the derivation takes the block's whole face as the line
    contact, so the face must lie on the bumper, |e| + s/2 <= w/2 (a wider block is refused);
    ``steer_max`` phi_max (rad): the car's own steering limit, which caps the usable
    steering while pushing (:attr:`limits.SteeringLimit.usable_steer_rad`).
    Defaults: the MuSHR car (0.25 m bumper, 0.314 rad) and the paper's 0.1 m cube, centred.
    """

    wheelbase: float = 0.29
    bumper_offset: float = 0.07
    block_size: float = 0.1
    lateral_offset: float = 0.0
    pressure: str | float = "uniform-square"
    bumper_width: float = 0.25
    steer_max: float = 0.314

    def __post_init__(self) -> None:
        for name in ("wheelbase", "bumper_offset", "block_size", "lateral_offset", "bumper_width", "steer_max"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise MechanicsInputError(name, f"expected a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if self.wheelbase <= 0:
            raise MechanicsInputError("wheelbase", f"must be > 0 m, got {self.wheelbase:g}")
        if self.bumper_offset < 0:
            raise MechanicsInputError("bumper_offset", f"must be >= 0 m, got {self.bumper_offset:g}")
        if self.block_size <= 0:
            raise MechanicsInputError("block_size", f"must be > 0 m, got {self.block_size:g}")
        if abs(self.lateral_offset) > self.half_side + 1e-12:
            raise MechanicsInputError(
                "offset", f"|{self.lateral_offset:g}| m is beyond half the block ({self.half_side:g} m)"
            )
        if self.bumper_width <= 0:
            raise MechanicsInputError("bumper_width", f"must be > 0 m, got {self.bumper_width:g}")
        if not 0 < self.steer_max < 0.5 * math.pi:
            raise MechanicsInputError("steer_max", f"must be in (0, pi/2) rad, got {self.steer_max:g}")
        # The line contact is the block's whole face: a face wider than the bumper, or hanging over
        # its edge, touches along a shorter segment, and the rotation (pivot) bound would be optimistic.
        if self.block_size > self.bumper_width + 1e-12:
            raise MechanicsInputError(
                "block_size",
                f"the {self.block_size:g} m block is wider than the {self.bumper_width:g} m bumper; the derivation "
                "needs the block's whole face on the bumper (give the bumper width if it is wider)",
            )
        overhang = abs(self.lateral_offset) + self.half_side - 0.5 * self.bumper_width
        if overhang > 1e-12:
            raise MechanicsInputError(
                "offset",
                f"a {self.block_size:g} m block {self.lateral_offset:g} m off centre hangs {overhang:.4g} m over "
                f"the edge of the {self.bumper_width:g} m bumper; the derivation needs the block's whole face on it",
            )
        pressure_c(self.pressure, self.block_size)  # validates

    @property
    def half_side(self) -> float:
        """a = s / 2 (m)."""
        return 0.5 * self.block_size

    @property
    def axle_to_block(self) -> float:
        """D: rear axle to block centre along the car's x axis (m); 0.41 m for MuSHR and a 0.1 m cube."""
        return self.wheelbase + self.bumper_offset + self.half_side

    @property
    def c(self) -> float:
        """The limit surface's moment arm c (m) for this block and pressure distribution."""
        return pressure_c(self.pressure, self.block_size)
