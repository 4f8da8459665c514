"""Steering limits while pushing: the one function planners and simulators call.

``steering_limit(mu, geometry, model)`` answers "how tightly may this car turn
while pushing this block without losing it": the minimum rear-axle turning
radius R_min (m) and the steering limit phi_push = atan(L / R_min) (rad), per
side and overall, for the ``ellipsoid`` model (Lynch & Mason with an
ellipsoidal limit surface) or the conservative ``stable`` bound.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .derivation import evaluate
from .errors import MechanicsInputError
from .geometry import PusherGeometry

MODELS = ("ellipsoid", "stable")


@dataclass(frozen=True, slots=True)
class SteeringLimit:
    """The result of :func:`steering_limit`; radii in m, angles in rad.

    ``r_min_m`` / ``steer_max_rad`` hold for both turning directions (the larger
    of the two radii); the ``_left`` / ``_right`` values differ when the block
    sits off-centre.  ``binding`` names the constraint that sets ``r_min_m``:
    ``friction`` (the contact would slide along the bumper, R >= D / mu) or
    ``rotation`` (the block would pivot about one end of the contact, R >= D + c^2 / a).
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
) -> dict[str, NDArray[np.float64]]:
    """Vectorized :func:`steering_limit` over an array of friction coefficients.

    Returns arrays ``r_min_left_m``, ``r_min_right_m``, ``r_min_m``, ``steer_max_rad``,
    ``steer_left_rad``, ``steer_right_rad`` and, for the ellipsoid model, the
    per-constraint radii ``r_{left,right}_{friction,rotation}_m``.
    """
    g = geometry or PusherGeometry()
    if model not in MODELS:
        raise MechanicsInputError("model", f"unknown model {model!r} (use {', '.join(MODELS)})")
    mu_arr = np.asarray(mu, dtype=float)
    _check_mu(np.atleast_1d(mu_arr))
    out: dict[str, NDArray[np.float64]] = {}
    if model == "ellipsoid":
        left, right, fl, rl, fr, rr = evaluate("ellipsoid", mu_arr, g.half_side, g.block_offset, g.lateral_offset, g.c)
        out.update(r_left_friction_m=fl, r_left_rotation_m=rl, r_right_friction_m=fr, r_right_rotation_m=rr)
    else:
        left, right = evaluate("stable", mu_arr, g.half_side, g.block_offset, g.lateral_offset)
    out["r_min_left_m"] = left
    out["r_min_right_m"] = right
    out["r_min_m"] = np.maximum(left, right)
    out["steer_max_rad"] = steer_from_radius(g.wheelbase, out["r_min_m"])
    out["steer_left_rad"] = steer_from_radius(g.wheelbase, left)
    out["steer_right_rad"] = steer_from_radius(g.wheelbase, right)
    return out


def steering_limit(mu: float, geometry: PusherGeometry | None = None, model: str = "ellipsoid") -> SteeringLimit:
    """R_min and phi_push for friction ``mu`` (bumper-block) and a car/block ``geometry``.

    >>> round(steering_limit(0.214).r_min_m, 3), round(steering_limit(0.214).steer_max_rad, 3)
    (1.916, 0.15)
    """
    if isinstance(mu, bool) or not isinstance(mu, (int, float)):
        raise MechanicsInputError("mu", f"expected a number, got {mu!r}")
    values = {k: float(v) for k, v in steering_limits(float(mu), geometry, model).items()}

    def side(name: str) -> str:
        if model == "stable":
            return "friction"
        return "friction" if values[f"r_{name}_friction_m"] >= values[f"r_{name}_rotation_m"] else "rotation"

    left, right = values["r_min_left_m"], values["r_min_right_m"]
    return SteeringLimit(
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
    )


__all__ = ["MODELS", "SteeringLimit", "steer_from_radius", "steering_limit", "steering_limits"]
