"""Controllers by name: what ``pushr mpc compare``, ``pushr mpc bench`` and the systems build per robot.

=================  ================================================================================================
name               controller
=================  ================================================================================================
``sampling``       the paper's sampling MPC (:class:`~pushr.control.sampling_mpc.SamplingMPC`, a_col = 15)
``gp``             the same without the collision term (a_col = 0): the GP baseline's controller
``nmpc``           nonlinear MPC, CasADi + IPOPT (:class:`~pushr.control.nmpc.NonlinearMPC`)
``pushing-nmpc``   the NMPC with the block's motion cone as constraints while pushing (mu 0.25 assumed,
                   the block's offset as observed; :class:`~pushr.control.pushing_nmpc.PushingNMPC`)
``ltv``            linear time-varying MPC, OSQP with a fixed sparsity (:class:`~pushr.control.ltv_mpc.LTVMPC`)
``ltv-cvxpy``      the same QP written in cvxpy (:class:`~pushr.control.ltv_mpc.CvxpyLTVMPC`; readable, slower)
``nhttc``          the NH-TTC local controller of the lc / ta-lc baselines
                   (:class:`~pushr.control.nhttc.NHTTCController`)
=================  ================================================================================================

Imports are lazy: CasADi, OSQP and cvxpy are only loaded when a controller that needs them is built.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

from pushr.control.base import Controller, RobotPlan
from pushr.util.errors import FieldError


def _sampling(plan: RobotPlan, params: Any) -> Controller:
    from pushr.control.sampling_mpc import SamplingMPC

    return SamplingMPC(plan, params)


def _gp(plan: RobotPlan, params: Any) -> Controller:
    from pushr.control.sampling_mpc import SamplingMPC

    return SamplingMPC.gp(plan, params)


def _nmpc(plan: RobotPlan, params: Any) -> Controller:
    from pushr.control.nmpc import NonlinearMPC

    return NonlinearMPC(plan, **(params or {}))


def _pushing_nmpc(plan: RobotPlan, params: Any) -> Controller:
    from pushr.control.pushing_nmpc import PushingNMPC

    return PushingNMPC(plan, **(params or {}))


def _ltv(plan: RobotPlan, params: Any) -> Controller:
    from pushr.control.ltv_mpc import LTVMPC

    return LTVMPC(plan)


def _ltv_cvxpy(plan: RobotPlan, params: Any) -> Controller:
    from pushr.control.ltv_mpc import CvxpyLTVMPC

    return CvxpyLTVMPC(plan)


def _nhttc(plan: RobotPlan, params: Any) -> Controller:
    from pushr.control.nhttc import NHTTCController

    return NHTTCController(plan)


# (plan, the controller's parameters: SamplingMPCParams for sampling / gp, keyword options for pushing-nmpc)
CONTROLLERS: dict[str, Callable[[RobotPlan, Any], Controller]] = {
    "sampling": _sampling,
    "gp": _gp,
    "nmpc": _nmpc,
    "pushing-nmpc": _pushing_nmpc,
    "ltv": _ltv,
    "ltv-cvxpy": _ltv_cvxpy,
    "nhttc": _nhttc,
}


SAMPLING_WEIGHTS = ("a_cte", "a_time", "a_col")
# Options per controller (``make_controller(..., options=)``), with what each must be.
OPTIONS: dict[str, dict[str, str]] = {
    "sampling": {"push_steer": "the pushing steering clip, rad in (0, steer_max]"},
    "gp": {"push_steer": "the pushing steering clip, rad in (0, steer_max]"},
    "nmpc": {
        "collision": "whether to keep d_safe from the neighbours, true or false",
        "d_safe": "the distance kept between body centres, > 0 m",
    },
    "pushing-nmpc": {
        "collision": "whether to keep d_safe from the neighbours, true or false",
        "d_safe": "the distance kept between body centres, > 0 m",
        "mu": "the assumed bumper-block friction, > 0",
        "offset": "'observed' or 'centred'",
        "block_weight": "the block position cost, >= 0",
        "pressure": "a pressure distribution name or the moment arm c in m",
    },
}


def check_option_names(name: str, options: Mapping[str, Any], field: str | None = None) -> None:
    """A :class:`FieldError` (on ``field``, default ``options.KEY``) for an option controller ``name`` lacks."""
    allowed = OPTIONS.get(name, {})
    for key in options:
        if key not in allowed:
            choices = ", ".join(allowed) if allowed else "none"
            raise FieldError(field or f"options.{key}", f"{key!r} is not an option of controller {name!r} ({choices})")


def _checked_options(name: str, plan: RobotPlan, options: Mapping[str, Any]) -> dict[str, Any]:
    allowed = OPTIONS.get(name, {})
    check_option_names(name, options)
    out = dict(options)
    in_range: dict[str, Callable[[float], bool]] = {
        "push_steer": lambda value: 0.0 < value <= plan.car.steer_max,
        "mu": lambda value: value > 0.0,
        "block_weight": lambda value: value >= 0.0,
        "d_safe": lambda value: value > 0.0,
    }
    for key, ok in in_range.items():
        if key not in out:
            continue
        try:
            value = float(out[key])
        except (TypeError, ValueError):
            raise FieldError(f"options.{key}", f"expected a number, got {out[key]!r}") from None
        if not (math.isfinite(value) and ok(value)):
            raise FieldError(f"options.{key}", f"must be {allowed[key].split(', ', 1)[-1]}, got {out[key]!r}")
        out[key] = value
    if "collision" in out and not isinstance(out["collision"], bool):
        raise FieldError("options.collision", f"must be true or false, got {out['collision']!r}")
    if "offset" in out and out["offset"] not in ("observed", "centred"):
        raise FieldError("options.offset", f"must be 'observed' or 'centred', got {out['offset']!r}")
    return out


def make_controller(
    name: str,
    plan: RobotPlan,
    weights: Mapping[str, float] | None = None,
    options: Mapping[str, Any] | None = None,
) -> Controller:
    """Build controller ``name`` (see :data:`CONTROLLERS`) for one robot's plan.

    ``weights``: cost weights of the sampling MPC (``a_cte``, ``a_time``, ``a_col``) instead of the paper's;
    for ``gp`` the collision weight stays 0 (that is what the baseline is).  ``options``: the controller's
    settings of :data:`OPTIONS` (e.g. ``{"mu": 0.3}`` for ``pushing-nmpc``, ``{"push_steer": 0.17}`` for
    ``sampling``); a :class:`FieldError` names any that does not apply or is out of range."""
    try:
        build = CONTROLLERS[name]
    except KeyError:
        raise FieldError("controller", f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}") from None
    checked = _checked_options(name, plan, options or {})
    if weights and name not in ("sampling", "gp"):
        raise FieldError("weights", f"cost weights apply to the sampling MPC (sampling, gp), not to {name!r}")
    if name not in ("sampling", "gp"):
        return build(plan, checked)
    unknown = sorted(set(weights or {}) - set(SAMPLING_WEIGHTS))
    if unknown:
        raise FieldError(f"weights.{unknown[0]}", f"unknown weight; choose from {', '.join(SAMPLING_WEIGHTS)}")
    from pushr.control.sampling_mpc import SamplingMPCParams

    base = SamplingMPCParams()
    weights = weights or {}
    params = replace(
        base,
        a_cte=float(weights.get("a_cte", base.a_cte)),
        a_time=float(weights.get("a_time", base.a_time)),
        a_col=float(weights.get("a_col", base.a_col)),
        push_steer=checked.get("push_steer"),
    )
    return build(plan, params)


def parse_controller_list(text: str, field: str = "--controllers") -> list[str]:
    """A comma-separated list of controller names, checked (duplicates dropped, order kept)."""
    names = [part.strip() for part in text.split(",") if part.strip()]
    if not names:
        raise FieldError(field, "no controller given")
    for name in names:
        if name not in CONTROLLERS:
            raise FieldError(field, f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    return list(dict.fromkeys(names))
