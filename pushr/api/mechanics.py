"""The stable-pushing steering limit for any friction, block and car (``pushr mechanics derive|sweep``).

The limit answers "how tightly may the car turn while pushing this block without losing it": the minimum rear-axle
turning radius R_min (m) and the steering limit phi_push = atan(L / R_min) (rad), for the ``ellipsoid`` model
(Lynch & Mason with an ellipsoidal limit surface) and the conservative ``stable`` bound, and the *usable* limit
min(phi_push, phi_max) once the car's own steering limit applies; at a push speed (m/s), the speed-aware limit
(the bumper also supplies the block's centripetal force).  docs/pushing.md derives it.

The geometry arguments of every function: ``block_size`` (cube side, m), ``wheelbase`` (L, m), ``bumper_offset``
(front axle to bumper face, m), ``bumper_width`` (m), ``steer_max`` (the car's phi_max, rad), ``offset`` (block
centre along the bumper, + left, m), ``pressure`` (the block-floor pressure: ``uniform-square``, ``disc``,
``corners`` or the moment arm c in m); defaults: the MuSHR car and the paper's 0.1 m cube, centred.
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pushr.api._fields import mechanics_fields
from pushr.models.car import CarParams
from pushr.util.errors import FieldError

if TYPE_CHECKING:
    import numpy as np
    import pandas as pd
    from matplotlib.figure import Figure
    from numpy.typing import NDArray

    from pushing_mechanics.geometry import PusherGeometry
    from pushing_mechanics.limits import LimitWarning, SpeedAwareLimit, SteeringLimit

CAR = CarParams()  # the MuSHR car: the geometry's defaults
MODELS = ("ellipsoid", "stable")
FLOOR_MU = 0.3  # pushing_mechanics.limits.FLOOR_MU: the speed-aware limit's default block-floor friction
GRAVITY = 9.81  # pushing_mechanics.derivation.GRAVITY_M_S2 (m/s^2)

# The speed-aware limit's keys in a derived row: the quasistatic key's name with ``_speed_aware`` before the unit.
SPEED_AWARE_KEYS = {
    "r_min_m": "r_min_speed_aware_m",
    "steer_max_rad": "steer_max_speed_aware_rad",
    "r_min_left_m": "r_min_left_speed_aware_m",
    "r_min_right_m": "r_min_right_speed_aware_m",
    "steer_left_rad": "steer_left_speed_aware_rad",
    "steer_right_rad": "steer_right_speed_aware_rad",
    "binding": "binding_speed_aware",
    "binding_left": "binding_left_speed_aware",
    "binding_right": "binding_right_speed_aware",
    "usable_steer_rad": "usable_steer_speed_aware_rad",
    "usable_r_min_m": "usable_r_min_speed_aware_m",
    "car_limit_binds": "car_limit_binds_speed_aware",
}
# A sweep's columns (one row per mu, or per mu x speed), and with speeds those of the speed-aware limit.
SWEEP_COLUMNS = (
    "mu",
    "ellipsoid_r_min_m",
    "ellipsoid_steer_rad",
    "ellipsoid_binding",
    "stable_r_min_m",
    "stable_steer_rad",
    "ellipsoid_usable_steer_rad",
    "ellipsoid_car_limit_binds",
    "stable_usable_steer_rad",
    "stable_car_limit_binds",
)
SPEED_COLUMNS = (
    "speed_m_s",
    "ellipsoid_r_min_speed_aware_m",
    "ellipsoid_steer_speed_aware_rad",
    "ellipsoid_binding_speed_aware",
    "ellipsoid_usable_steer_speed_aware_rad",
    "ellipsoid_car_limit_binds_speed_aware",
    "speed_corrected_estimate_m",
)


def pusher_geometry(
    *,
    block_size: float = 0.1,
    wheelbase: float = CAR.wheelbase,
    bumper_offset: float = CAR.bumper_offset,
    bumper_width: float = CAR.width,
    steer_max: float = CAR.steer_max,
    offset: float = 0.0,
    pressure: str | float = "uniform-square",
) -> PusherGeometry:
    """The car-and-block geometry the limit is derived for (module docstring); a ``FieldError`` on the argument
    at fault (a block wider than the bumper is one on ``block_size``)."""
    from pushing_mechanics.geometry import PusherGeometry as _Geometry

    with mechanics_fields():
        return _Geometry(
            wheelbase, bumper_offset, block_size, offset, pressure, bumper_width=bumper_width, steer_max=steer_max
        )


def _check_mu(values: Sequence[float]) -> None:
    for v in values:
        if isinstance(v, bool) or not (math.isfinite(v) and v > 0):
            raise FieldError("mu", f"friction coefficient must be a finite number > 0, got {v:g}")


def _check_speeds(values: Sequence[float]) -> None:
    for v in values:
        if isinstance(v, bool) or not (math.isfinite(v) and v >= 0):
            raise FieldError("speed", f"push speed must be a finite number >= 0 m/s, got {v:g}")


def _speed_parameters(speed: Any, floor_mu: float | None, gravity: float | None) -> tuple[float, float]:
    """(floor_mu, gravity) for the speed-aware limit; either given without a speed is refused (it would be
    ignored)."""
    for name, value in (("floor_mu", floor_mu), ("gravity", gravity)):
        if value is not None and speed is None:
            raise FieldError(name, "is used only with --speed (the speed-aware limit)")
        if value is not None and not value > 0:
            raise FieldError(name, f"must be > 0, got {value:g}")
    return (FLOOR_MU if floor_mu is None else floor_mu), (GRAVITY if gravity is None else gravity)


@dataclass(frozen=True)
class DerivedLimits:
    """The limit for one friction ``mu`` (:func:`derive_limit`): per model its
    :class:`~pushing_mechanics.limits.SteeringLimit` (``r_min_m``, ``steer_max_rad``, per side, ``binding``,
    ``usable_steer_rad``, ``usable_r_min_m``, ``car_limit_binds``) in ``limits``, the cautions per model in
    ``warnings``, and at a push speed the ellipsoid model's speed-aware limit (``speed_aware``)."""

    mu: float
    geometry: PusherGeometry
    limits: dict[str, SteeringLimit]
    warnings: dict[str, tuple[LimitWarning, ...]]
    speed_aware: SpeedAwareLimit | None = None

    @property
    def ellipsoid(self) -> SteeringLimit:
        """The ellipsoid model's limit (a ``FieldError`` on ``model`` if it was not derived)."""
        return self._model("ellipsoid")

    @property
    def stable(self) -> SteeringLimit:
        """The STABLE bound (a ``FieldError`` on ``model`` if it was not derived)."""
        return self._model("stable")

    def _model(self, name: str) -> SteeringLimit:
        if name not in self.limits:
            raise FieldError("model", f"the {name} limit was not derived (model={', '.join(self.limits)})")
        return self.limits[name]

    def rows(self) -> list[dict[str, Any]]:
        """One record per model, keyed as ``pushr mechanics derive --json`` prints them: the limit's fields,
        the geometry's ``c_m``, ``axle_to_block_m``, ``bumper_width_m``, the ``warnings`` (``field: problem``
        lines), and on the ellipsoid row at a speed the speed-aware keys (``r_min_speed_aware_m``, ...)."""
        g = self.geometry
        out = []
        for name, limit in self.limits.items():
            row = limit.to_dict()
            row["c_m"] = g.c
            row["axle_to_block_m"] = g.axle_to_block
            row["block_offset_m"] = g.axle_to_block  # the old key, kept for one release
            row["bumper_width_m"] = g.bumper_width
            row["warnings"] = [str(w) for w in self.warnings[name]]
            if name == "ellipsoid" and self.speed_aware is not None:
                fast = self.speed_aware.to_dict()
                row.update(speed_m_s=fast["speed_m_s"], floor_mu=fast["floor_mu"], gravity_m_s2=fast["gravity_m_s2"])
                row.update({new: fast[old] for old, new in SPEED_AWARE_KEYS.items()})
                row["speed_corrected_estimate_m"] = fast["speed_corrected_estimate_m"]
            out.append(row)
        return out

    def to_json(self) -> str:
        """:meth:`rows` as strict JSON, two-space indent."""
        return json.dumps(self.rows(), indent=2, allow_nan=False)


def derive_limit(
    mu: float,
    *,
    model: str = "both",
    speed: float | None = None,
    floor_mu: float | None = None,
    gravity: float | None = None,
    block_size: float = 0.1,
    wheelbase: float = CAR.wheelbase,
    bumper_offset: float = CAR.bumper_offset,
    bumper_width: float = CAR.width,
    steer_max: float = CAR.steer_max,
    offset: float = 0.0,
    pressure: str | float = "uniform-square",
) -> DerivedLimits:
    """R_min and phi_push for the bumper-block friction ``mu`` (``pushr mechanics derive``).

    ``model``: ``ellipsoid``, ``stable`` or ``both`` (default); ``speed``: a push speed (m/s, >= 0): also the
    speed-aware limit (the ellipsoid model's), with the block-floor friction ``floor_mu`` (default 0.3) and
    ``gravity`` (m/s^2, default 9.81); the geometry arguments as in the module docstring."""
    from pushing_mechanics.limits import limit_warnings, speed_aware_limit, steering_limit

    _check_mu([mu])
    if model not in (*MODELS, "both"):
        raise FieldError("model", f"unknown model {model!r}; choose from ellipsoid, stable, both")
    if speed is not None:
        _check_speeds([speed])
        if model == "stable":
            raise FieldError(
                "speed", "the speed-aware limit is derived for the ellipsoid model (use --model ellipsoid)"
            )
    floor, g = _speed_parameters(speed, floor_mu, gravity)
    geometry = pusher_geometry(
        block_size=block_size,
        wheelbase=wheelbase,
        bumper_offset=bumper_offset,
        bumper_width=bumper_width,
        steer_max=steer_max,
        offset=offset,
        pressure=pressure,
    )
    names = MODELS if model == "both" else (model,)
    with mechanics_fields():
        limits = {name: steering_limit(mu, geometry, name) for name in names}
        warnings = {name: tuple(limit_warnings(mu, geometry, name)) for name in names}
        fast = None if speed is None else speed_aware_limit(mu, speed, geometry, floor, g)
    return DerivedLimits(float(mu), geometry, limits, warnings, fast)


def _binding(limits: dict[str, Any]) -> Any:
    """Per point, the facet group (``friction`` / ``rotation``) that sets the larger side's radius."""
    import numpy as np

    return np.where(
        np.maximum(limits["r_left_friction_m"], limits["r_right_friction_m"])
        >= np.maximum(limits["r_left_rotation_m"], limits["r_right_rotation_m"]),
        "friction",
        "rotation",
    )


def _cell(value: Any) -> str:
    """A CSV / table cell: numbers to 6 decimals, booleans as true / false."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6f}"
    return str(value)


@dataclass(frozen=True)
class LimitSweep:
    """The limits over a range of friction (and of push speed) (:func:`sweep_limits`): ``columns`` (name ->
    one value per row; rows are mu x speed, mu outer: :data:`SWEEP_COLUMNS`, then with speeds
    :data:`SPEED_COLUMNS`), the ``mu_values`` and ``speeds`` (m/s, None: quasistatic) swept, the ``geometry``,
    the speed-aware limit's ``floor_mu`` and ``gravity`` (m/s^2), and the cautions in ``warnings``."""

    columns: dict[str, list[Any]]
    mu_values: NDArray[np.float64] = field(repr=False)
    speeds: NDArray[np.float64] | None = field(repr=False)
    geometry: PusherGeometry
    floor_mu: float
    gravity: float
    warnings: tuple[LimitWarning, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """The column names, in order."""
        return tuple(self.columns)

    def __len__(self) -> int:
        return len(self.columns["mu"])

    @property
    def frame(self) -> pd.DataFrame:
        """The table as a DataFrame, one row per (mu, speed)."""
        import pandas as pd

        return pd.DataFrame(self.columns)

    def cells(self) -> list[tuple[str, ...]]:
        """The rows as text cells, as the CSV and the command's table write them (mu to 6 significant digits,
        numbers to 6 decimals, booleans ``true``/``false``)."""
        names = self.names
        return [(f"{m:.6g}", *(_cell(self.columns[c][i]) for c in names[1:])) for i, m in enumerate(self.columns["mu"])]

    def write_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the table as CSV (a header line, then :meth:`cells`) atomically; returns the path."""
        from pushr.util.atomic import write_text

        buffer = io.StringIO()
        buffer.write(",".join(self.names) + "\n")
        buffer.writelines(",".join(r) + "\n" for r in self.cells())
        return write_text(path, buffer.getvalue(), field="path")

    def figure(self, steer_push: float | None = CAR.steer_push) -> Figure:
        """R_min and phi_push against mu for both models with the car's limit (and the planner's default
        ``steer_push`` in rad, None: not drawn); with one speed also the speed-aware limit there; with several
        speeds the speed-aware limit against speed, one curve per mu."""
        from pushing_mechanics.figures import speed_sweep_figure, sweep_figure

        if self.speeds is not None and len(self.speeds) > 1:
            return speed_sweep_figure(self.mu_values, self.speeds, self.geometry, self.floor_mu, self.gravity)
        import numpy as np

        speed = None if self.speeds is None else float(self.speeds[0])
        mu = np.asarray(self.columns["mu"], dtype=float)
        return sweep_figure(
            mu, self.geometry, steer_push=steer_push, speed=speed, floor_mu=self.floor_mu, gravity=self.gravity
        )


def sweep_limits(
    mu: float | Sequence[float] | NDArray[np.float64],
    *,
    speed: float | Sequence[float] | NDArray[np.float64] | None = None,
    floor_mu: float | None = None,
    gravity: float | None = None,
    block_size: float = 0.1,
    wheelbase: float = CAR.wheelbase,
    bumper_offset: float = CAR.bumper_offset,
    bumper_width: float = CAR.width,
    steer_max: float = CAR.steer_max,
    offset: float = 0.0,
    pressure: str | float = "uniform-square",
) -> LimitSweep:
    """Both models' limits for every friction in ``mu`` (``pushr mechanics sweep``), e.g.
    ``numpy.arange(0.1, 0.91, 0.01)``; with ``speed`` (one or more push speeds, m/s) also the speed-aware limit,
    one row per (mu, speed).  ``floor_mu``, ``gravity`` and the geometry as in :func:`derive_limit`."""
    import numpy as np

    from pushing_mechanics.limits import limit_warnings, speed_aware_limits, steering_limits

    mu_values = np.atleast_1d(np.asarray(mu, dtype=float))
    if mu_values.ndim != 1 or not len(mu_values):
        raise FieldError("mu", "expected one friction value or a non-empty list of them")
    _check_mu(mu_values.tolist())
    speeds = None if speed is None else np.atleast_1d(np.asarray(speed, dtype=float))
    if speeds is not None:
        if speeds.ndim != 1 or not len(speeds):
            raise FieldError("speed", "expected one push speed or a non-empty list of them")
        _check_speeds(speeds.tolist())
    floor, g = _speed_parameters(speed, floor_mu, gravity)
    geometry = pusher_geometry(
        block_size=block_size,
        wheelbase=wheelbase,
        bumper_offset=bumper_offset,
        bumper_width=bumper_width,
        steer_max=steer_max,
        offset=offset,
        pressure=pressure,
    )
    # Rows: mu x speed, mu outer (without speeds, or with one: one row per mu).
    rows_mu = mu_values if speeds is None else np.repeat(mu_values, len(speeds))
    with mechanics_fields():
        ell = steering_limits(rows_mu, geometry, "ellipsoid")
        stb = steering_limits(rows_mu, geometry, "stable")
        columns: dict[str, list[Any]] = {
            "mu": rows_mu.tolist(),
            "ellipsoid_r_min_m": ell["r_min_m"].tolist(),
            "ellipsoid_steer_rad": ell["steer_max_rad"].tolist(),
            "ellipsoid_binding": _binding(ell).tolist(),
            "stable_r_min_m": stb["r_min_m"].tolist(),
            "stable_steer_rad": stb["steer_max_rad"].tolist(),
            "ellipsoid_usable_steer_rad": ell["usable_steer_rad"].tolist(),
            "ellipsoid_car_limit_binds": ell["car_limit_binds"].tolist(),
            "stable_usable_steer_rad": stb["usable_steer_rad"].tolist(),
            "stable_car_limit_binds": stb["car_limit_binds"].tolist(),
        }
        if speeds is not None:
            row_speeds = np.tile(speeds, len(mu_values))
            fast = speed_aware_limits(rows_mu, row_speeds, geometry, floor, g)
            columns.update(
                {
                    "speed_m_s": row_speeds.tolist(),
                    "ellipsoid_r_min_speed_aware_m": fast["r_min_m"].tolist(),
                    "ellipsoid_steer_speed_aware_rad": fast["steer_max_rad"].tolist(),
                    "ellipsoid_binding_speed_aware": _binding(fast).tolist(),
                    "ellipsoid_usable_steer_speed_aware_rad": fast["usable_steer_rad"].tolist(),
                    "ellipsoid_car_limit_binds_speed_aware": fast["car_limit_binds"].tolist(),
                    "speed_corrected_estimate_m": fast["speed_corrected_estimate_m"].tolist(),
                }
            )
        warnings = tuple(w for m in MODELS for w in limit_warnings(mu_values, geometry, m))
    return LimitSweep(columns, mu_values, speeds, geometry, floor, g, warnings)
