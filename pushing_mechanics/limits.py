"""Steering limits while pushing: the one function planners and simulators call.

``steering_limit(mu, geometry, model)`` answers "how tightly may this car turn
while pushing this block without losing it": the minimum rear-axle turning
radius R_min (m) and the steering limit phi_push = atan(L / R_min) (rad), per
side and overall, for the ``ellipsoid`` model (Lynch & Mason with an
ellipsoidal limit surface) or the conservative ``stable`` bound, and the
*usable* limit min(phi_push, phi_max) once the car's own steering limit
phi_max (``PusherGeometry.steer_max``) is applied.

:func:`limit_warnings` says in words when an answer needs care: the car's
limit binds, or the STABLE bound is no longer conservative (mu above 1, see
:func:`stable_crossover_mu`).

``speed_aware_limit(mu, speed, geometry, floor_mu, gravity)`` is the same answer at a push speed:
the bumper must also supply the block's centripetal force (:func:`derivation.effective_twist`), so
the radius grows with the speed; :func:`speed_corrected_estimate` is its first-order estimate
(D + v^2 / (mu_g g)) / mu.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushing_mechanics.derivation import GRAVITY_M_S2, evaluate, speed_aware_radii
from pushing_mechanics.errors import MechanicsInputError
from pushing_mechanics.geometry import PusherGeometry

MODELS = ("ellipsoid", "stable")
FLOOR_MU = 0.3
"""The default block-floor friction of the speed-aware limit (as in the pybullet check)."""


@dataclass(frozen=True, slots=True)
class SteeringLimit:
    """The result of :func:`steering_limit`; radii in m, angles in rad.

    ``r_min_m`` / ``steer_max_rad`` hold for both turning directions (the larger
    of the two radii); the ``_left`` / ``_right`` values differ when the block
    sits off-centre.  ``binding`` names the constraint that sets ``r_min_m``:
    ``friction`` (the contact would slide along the bumper, R >= D / mu) or
    ``rotation`` (the block would pivot about one end of the contact, R >= D + c^2 / a).
    ``car_steer_max_rad`` is the car's steering limit phi_max; ``usable_steer_rad`` =
    min(``steer_max_rad``, phi_max) and ``usable_r_min_m`` = L / tan(usable) are what the car
    can actually do while pushing; ``car_limit_binds`` is true when phi_max is the smaller.
    """

    model: str
    mu: float
    r_min_m: float
    steer_max_rad: float
    r_min_left_m: float
    r_min_right_m: float
    steer_left_rad: float
    steer_right_rad: float
    binding: str
    binding_left: str
    binding_right: str
    car_steer_max_rad: float
    usable_steer_rad: float
    usable_r_min_m: float
    car_limit_binds: bool

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _check_mu(mu: NDArray[np.float64]) -> None:
    bad = ~(np.isfinite(mu) & (mu > 0))
    if bad.any():
        raise MechanicsInputError("mu", f"friction coefficient must be a finite number > 0, got {float(mu[bad][0]):g}")


def steer_from_radius(wheelbase: float, radius: ArrayLike) -> NDArray[np.float64]:
    """phi = atan(L / R) (rad); 0 for an infinite radius."""
    r = np.asarray(radius, dtype=float)
    with np.errstate(divide="ignore"):
        return np.arctan(wheelbase / r)


def steering_limits(
    mu: ArrayLike, geometry: PusherGeometry | None = None, model: str = "ellipsoid"
) -> dict[str, NDArray[Any]]:
    """Vectorized :func:`steering_limit` over an array of friction coefficients.

    Returns arrays ``r_min_left_m``, ``r_min_right_m``, ``r_min_m``, ``steer_max_rad``,
    ``steer_left_rad``, ``steer_right_rad``, the usable ``usable_steer_rad`` /
    ``usable_r_min_m`` with the car's limit applied, the boolean ``car_limit_binds`` and,
    for the ellipsoid model, the per-constraint radii ``r_{left,right}_{friction,rotation}_m``.
    """
    g = geometry or PusherGeometry()
    if model not in MODELS:
        raise MechanicsInputError("model", f"unknown model {model!r} (use {', '.join(MODELS)})")
    mu_arr = np.asarray(mu, dtype=float)
    _check_mu(np.atleast_1d(mu_arr))
    out: dict[str, NDArray[Any]] = {}
    if model == "ellipsoid":
        left, right, fl, rl, fr, rr = evaluate("ellipsoid", mu_arr, g.half_side, g.axle_to_block, g.lateral_offset, g.c)
        out.update(r_left_friction_m=fl, r_left_rotation_m=rl, r_right_friction_m=fr, r_right_rotation_m=rr)
    else:
        left, right = evaluate("stable", mu_arr, g.half_side, g.axle_to_block, g.lateral_offset)
    out["r_min_left_m"] = left
    out["r_min_right_m"] = right
    return _with_usable(out, g)


def _with_usable(out: dict[str, NDArray[Any]], g: PusherGeometry) -> dict[str, NDArray[Any]]:
    """Add the overall radius, the steering angles and the usable limit to per-side radii ``r_min_{left,right}_m``."""
    left, right = out["r_min_left_m"], out["r_min_right_m"]
    out["r_min_m"] = np.maximum(left, right)
    out["steer_max_rad"] = steer_from_radius(g.wheelbase, out["r_min_m"])
    out["steer_left_rad"] = steer_from_radius(g.wheelbase, left)
    out["steer_right_rad"] = steer_from_radius(g.wheelbase, right)
    out["car_limit_binds"] = out["steer_max_rad"] > g.steer_max
    out["usable_steer_rad"] = np.minimum(out["steer_max_rad"], g.steer_max)
    out["usable_r_min_m"] = np.maximum(out["r_min_m"], g.wheelbase / np.tan(g.steer_max))
    return out


def _scalar_mu(mu: Any) -> float:
    if isinstance(mu, bool) or not isinstance(mu, (int, float)):
        raise MechanicsInputError("mu", f"expected a number, got {mu!r}")
    return float(mu)


def _limit_fields(values: dict[str, float], model: str, mu: float, g: PusherGeometry) -> dict[str, Any]:
    """The fields of :class:`SteeringLimit` from one point of :func:`steering_limits`-like arrays."""

    def side(name: str) -> str:
        if model == "stable":
            return "friction"
        return "friction" if values[f"r_{name}_friction_m"] >= values[f"r_{name}_rotation_m"] else "rotation"

    left, right = values["r_min_left_m"], values["r_min_right_m"]
    return dict(
        model=model,
        mu=float(mu),
        r_min_m=values["r_min_m"],
        steer_max_rad=values["steer_max_rad"],
        r_min_left_m=left,
        r_min_right_m=right,
        steer_left_rad=values["steer_left_rad"],
        steer_right_rad=values["steer_right_rad"],
        binding=side("left" if left >= right else "right"),
        binding_left=side("left"),
        binding_right=side("right"),
        car_steer_max_rad=g.steer_max,
        usable_steer_rad=values["usable_steer_rad"],
        usable_r_min_m=values["usable_r_min_m"],
        car_limit_binds=bool(values["car_limit_binds"]),
    )


def steering_limit(mu: float, geometry: PusherGeometry | None = None, model: str = "ellipsoid") -> SteeringLimit:
    """R_min and phi_push for friction ``mu`` (bumper-block) and a car/block ``geometry``.

    >>> round(steering_limit(0.214).r_min_m, 3), round(steering_limit(0.214).steer_max_rad, 3)
    (1.916, 0.15)
    """
    mu = _scalar_mu(mu)
    g = geometry or PusherGeometry()
    values = {k: float(v) for k, v in steering_limits(mu, g, model).items()}
    return SteeringLimit(**_limit_fields(values, model, mu, g))


# ---- at a push speed ------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class SpeedAwareLimit(SteeringLimit):
    """The result of :func:`speed_aware_limit`: the fields of :class:`SteeringLimit` (``model`` "ellipsoid")
    at the rear-axle push speed ``speed_m_s`` (m/s), block-floor friction ``floor_mu`` and gravity
    ``gravity_m_s2`` (m/s^2), and ``speed_corrected_estimate_m``, the first-order estimate
    (D + v^2 / (mu_g g)) / mu (m) of :func:`speed_corrected_estimate`."""

    speed_m_s: float
    floor_mu: float
    gravity_m_s2: float
    speed_corrected_estimate_m: float


def _check_speed_inputs(speed: NDArray[np.float64], floor_mu: float, gravity: float) -> None:
    bad = ~(np.isfinite(speed) & (speed >= 0))
    if bad.any():
        raise MechanicsInputError("speed", f"must be a finite number >= 0 m/s, got {float(speed[bad][0]):g}")
    for name, value, unit in (("floor_mu", floor_mu, ""), ("gravity", gravity, " m/s^2")):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
            raise MechanicsInputError(name, f"must be a finite number > 0{unit}, got {value!r}")


def speed_corrected_estimate(
    mu: ArrayLike,
    speed: ArrayLike,
    geometry: PusherGeometry | None = None,
    floor_mu: float = FLOOR_MU,
    gravity: float = GRAVITY_M_S2,
) -> NDArray[np.float64]:
    """R ~ (D + v^2 / (mu_g g)) / mu (m): the friction bound of :func:`speed_aware_limits` to first order.

    For a centred block the speed-aware friction condition is mu R >= D + k (rho / R) (1 + mu D / R) with
    k = v^2 / (mu_g g) and rho = sqrt(R^2 + D^2 + c^2) (docs/pushing.md, "The speed-aware stable set"); for
    R >> D, c the bracket is 1, which leaves this.  It ignores the offset e and the rotation bound, and lies
    below the speed-aware radius.
    """
    g = geometry or PusherGeometry()
    mu_arr, v = np.asarray(mu, dtype=float), np.asarray(speed, dtype=float)
    _check_mu(np.atleast_1d(mu_arr))
    _check_speed_inputs(np.atleast_1d(v), floor_mu, gravity)
    return np.asarray((g.axle_to_block + v**2 / (floor_mu * gravity)) / mu_arr, dtype=float)


def speed_aware_limits(
    mu: ArrayLike,
    speed: ArrayLike,
    geometry: PusherGeometry | None = None,
    floor_mu: float = FLOOR_MU,
    gravity: float = GRAVITY_M_S2,
) -> dict[str, NDArray[Any]]:
    """Vectorized :func:`speed_aware_limit` over broadcast arrays of friction ``mu`` and speed (m/s).

    The keys of :func:`steering_limits` for the ellipsoid model (radii in m, angles in rad, the usable
    limit with the car's phi_max applied), and ``speed_corrected_estimate_m``.
    """
    g = geometry or PusherGeometry()
    mu_arr, v = np.asarray(mu, dtype=float), np.asarray(speed, dtype=float)
    _check_mu(np.atleast_1d(mu_arr))
    _check_speed_inputs(np.atleast_1d(v), floor_mu, gravity)
    left, right, fl, rl, fr, rr = speed_aware_radii(
        mu_arr, g.half_side, g.axle_to_block, g.lateral_offset, g.c, v, floor_mu, gravity
    )
    out: dict[str, NDArray[Any]] = dict(
        r_left_friction_m=fl, r_left_rotation_m=rl, r_right_friction_m=fr, r_right_rotation_m=rr
    )
    out["r_min_left_m"], out["r_min_right_m"] = left, right
    _with_usable(out, g)
    out["speed_corrected_estimate_m"] = speed_corrected_estimate(mu_arr, v, g, floor_mu, gravity)
    return out


def speed_aware_limit(
    mu: float,
    speed: float,
    geometry: PusherGeometry | None = None,
    floor_mu: float = FLOOR_MU,
    gravity: float = GRAVITY_M_S2,
) -> SpeedAwareLimit:
    """R_min and phi_push (ellipsoid model) for friction ``mu`` at rear-axle push speed ``speed`` (m/s, >= 0).

    Steady turning at constant speed: the bumper supplies the floor friction's load *and* the block's
    centripetal force (:func:`pushing_mechanics.derivation.effective_twist`); ``floor_mu`` is the block-floor
    friction (> 0; it sets the scale of the floor friction against the inertia), ``gravity`` in m/s^2.  At
    speed 0 this is :func:`steering_limit`; the radius grows with the speed.

    >>> round(speed_aware_limit(0.3, 0.4).r_min_m, 3), round(steering_limit(0.3).r_min_m, 3)
    (1.569, 1.367)
    """
    mu = _scalar_mu(mu)
    if isinstance(speed, bool) or not isinstance(speed, (int, float)):
        raise MechanicsInputError("speed", f"expected a number, got {speed!r}")
    g = geometry or PusherGeometry()
    values = {k: float(v) for k, v in speed_aware_limits(mu, float(speed), g, floor_mu, gravity).items()}
    return SpeedAwareLimit(
        **_limit_fields(values, "ellipsoid", mu, g),
        speed_m_s=float(speed),
        floor_mu=float(floor_mu),
        gravity_m_s2=float(gravity),
        speed_corrected_estimate_m=values["speed_corrected_estimate_m"],
    )


# ---- where an answer needs care ------------------------------------------------------------------
STABLE_CONSERVATIVE_MU = 1.0
"""Up to this friction the STABLE bound is >= the ellipsoid model's for every pressure distribution."""


def stable_crossover_mu(geometry: PusherGeometry | None = None, c: float | None = None) -> float:
    """The friction above which the STABLE bound falls below the ellipsoid model's rotation (pivot) bound.

    Only STABLE's no-slip condition is modelled: R_stable = e + a + (D + a) / mu falls like 1 / mu,
    while the ellipsoid model's pivot bound R = e + D + c^2 / a does not depend on mu; they cross at
    mu* = (D + a) / (D - a + c^2 / a).  Every pressure distribution inside the footprint has
    c <= s / sqrt 2, i.e. c^2 / a <= 2a, so mu* >= 1, with equality when all the weight is on the
    corners (:data:`STABLE_CONSERVATIVE_MU`); ``c`` defaults to the geometry's (1.18 for MuSHR and
    a uniform 0.1 m cube).
    """
    g = geometry or PusherGeometry()
    a, d = g.half_side, g.axle_to_block
    arm = g.c if c is None else c
    return (d + a) / (d - a + arm * arm / a)


@dataclass(frozen=True, slots=True)
class LimitWarning:
    """A caution about an answer (it is not an error): ``field`` is the input it concerns."""

    field: str
    problem: str

    def __str__(self) -> str:
        return f"{self.field}: {self.problem}"


def _mu_span(mu: NDArray[np.float64]) -> str:
    if mu.size == 1:
        return f"mu {float(mu[0]):g}"
    return f"{mu.size} values of mu, {float(mu.min()):g} to {float(mu.max()):g}"


def limit_warnings(
    mu: ArrayLike, geometry: PusherGeometry | None = None, model: str = "ellipsoid"
) -> list[LimitWarning]:
    """Cautions for one friction value or an array of them (a sweep), one line each.

    - ``steer_max``: phi_push exceeds the car's steering limit phi_max, so the usable limit is phi_max;
    - ``mu`` (STABLE only): mu > 1, where the STABLE bound stops being conservative
      (:func:`stable_crossover_mu`): for all weight on the block's corners it is below the ellipsoid
      model's pivot bound, and above mu* also for the geometry's own pressure distribution.
    """
    g = geometry or PusherGeometry()
    mu_arr = np.atleast_1d(np.asarray(mu, dtype=float))
    limits = steering_limits(mu_arr, g, model)
    warnings = []
    binds = limits["car_limit_binds"]
    if binds.any():
        name = "STABLE" if model == "stable" else model
        if mu_arr.size == 1:
            where = f"phi_push {float(limits['steer_max_rad'][0]):.3f} rad"
        else:
            where = f"phi_push for mu >= {float(mu_arr[binds].min()):g} ({int(binds.sum())} of {mu_arr.size} values)"
        warnings.append(
            LimitWarning(
                "steer_max",
                f"{name} {where} exceeds the car's steering limit {g.steer_max:.3f} rad: the usable limit there is "
                f"{g.steer_max:.3f} rad (R_min {g.wheelbase / math.tan(g.steer_max):.3f} m)",
            )
        )
    high = mu_arr > STABLE_CONSERVATIVE_MU + 1e-9  # a range's float end 1.0000000001 is still 1
    if model == "stable" and high.any():
        a, d, e = g.half_side, g.axle_to_block, abs(g.lateral_offset)
        crossover = stable_crossover_mu(g)
        corners = e + d + 2.0 * a  # pivot bound with c^2 / a = 2a, all the weight on the corners
        own = e + d + g.c**2 / a
        pressure = f"{g.pressure} pressure" if isinstance(g.pressure, str) else f"c = {g.c:g} m"
        here = (
            f"mu {float(mu_arr[0]):g} > 1: its R_min {float(limits['r_min_m'][0]):.3f} m"
            if mu_arr.size == 1
            else f"mu > 1 ({int(high.sum())} of {mu_arr.size} values): its R_min"
        )
        warnings.append(
            LimitWarning(
                "mu",
                f"the STABLE bound is not conservative for {here} is below the ellipsoid model's pivot bound "
                f"D + c^2/a for all weight on the block's corners ({corners:.3f} m), and for the {pressure} "
                f"({own:.3f} m) above mu {crossover:.3g}: only STABLE's no-slip condition is modelled, "
                "not the tip-line and bisector conditions that exclude rotation centres close to the block, where it "
                "pivots about an end of the contact; do not rely on it as a bound there",
            )
        )
    return warnings


__all__ = [
    "FLOOR_MU",
    "MODELS",
    "STABLE_CONSERVATIVE_MU",
    "LimitWarning",
    "SpeedAwareLimit",
    "SteeringLimit",
    "limit_warnings",
    "speed_aware_limit",
    "speed_aware_limits",
    "speed_corrected_estimate",
    "stable_crossover_mu",
    "steer_from_radius",
    "steering_limit",
    "steering_limits",
]
