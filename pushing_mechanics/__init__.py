"""Quasistatic pushing mechanics for a flat bumper pushing a block.

Friction cones, the composite wrench cone, the ellipsoidal limit surface
(derived symbolically in CasADi), the motion cone (stable set), the car's
turning-radius limit while pushing, the quasistatic sliding model and a
pybullet check.  Independent of :mod:`pushr` (it must not import it).

The entry points for planners and simulators::

    from pushing_mechanics import PusherGeometry, speed_aware_limit, steering_limit
    limit = steering_limit(0.25, PusherGeometry(), model="ellipsoid")
    limit.r_min_m, limit.steer_max_rad       # 1.64 m, 0.175 rad for MuSHR
    fast = speed_aware_limit(0.25, 0.4)      # at 0.4 m/s (block-floor friction 0.3): 1.875 m, 0.153 rad

Names are imported lazily so that importing the package stays cheap.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_EXPORTS = {
    "PusherGeometry": "geometry",
    "pressure_c": "geometry",
    "SteeringLimit": "limits",
    "steering_limit": "limits",
    "steering_limits": "limits",
    "limit_warnings": "limits",
    "LimitWarning": "limits",
    "stable_crossover_mu": "limits",
    "SpeedAwareLimit": "limits",
    "speed_aware_limit": "limits",
    "speed_aware_limits": "limits",
    "speed_corrected_estimate": "limits",
    "quasistatic_contact": "sliding",
    "car_pusher_twist": "sliding",
    "ContactResult": "sliding",
    "MechanicsInputError": "errors",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
