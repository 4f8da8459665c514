"""Controllers by name: a registry of specs that ``pushr run``, ``pushr mpc``, the trials and the lab build from.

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

A :class:`ControllerSpec` says how to build a controller (``build(plan, options, weights)``), which settings it
takes (``params``, a dataclass of :mod:`pushr.control.params`: its fields are the option keys, a nested
dataclass field ``weights`` gives ``weights.NAME`` keys), what it needs (``"plan"``: a time-stamped plan to
track; ``"goals"``: only the plan's goals) and whether it tracks the plan's timing.  Options are parsed and
checked from the dataclass's fields (type, range) into one-line :class:`FieldError` s naming the option;
:func:`register` adds a controller (e.g. a test's).

Imports are lazy: CasADi, OSQP and cvxpy are only loaded when a controller that needs them is built.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any, Literal

from pushr.control import params as P
from pushr.control.base import Controller
from pushr.planning.plan import RobotPlan
from pushr.util.errors import FieldError

# (plan, the checked options -- an instance of the spec's params --, the sampling MPC's cost weights) -> controller
Builder = Callable[[RobotPlan, Any, Mapping[str, float]], Controller]


@dataclass(frozen=True)
class ControllerSpec:
    """One controller of the registry.

    ``name``: its name (``--controller``); ``build``: a :data:`Builder`; ``params``: its options' dataclass;
    ``needs``: ``"plan"`` (tracks a time-stamped plan) or ``"goals"`` (drives to the plan's goals only: works
    without a global plan); ``tracks_time``: it follows the plan's timing (a trial counts it finished a settle
    time after its plan ends); ``weights``: it takes the sampling MPC's cost weights (a_cte, a_time, a_col);
    ``description``: one line.
    """

    name: str
    build: Builder
    params: type[Any]
    needs: Literal["plan", "goals"] = "plan"
    tracks_time: bool = True
    weights: bool = False
    description: str = ""


CONTROLLERS: dict[str, ControllerSpec] = {}


def register(spec: ControllerSpec, replace_existing: bool = False) -> ControllerSpec:
    """Add ``spec`` to the registry (a ValueError for a name taken, unless ``replace_existing``)."""
    if spec.name in CONTROLLERS and not replace_existing:
        raise ValueError(f"a controller named {spec.name!r} is registered already")
    if not dataclasses.is_dataclass(spec.params):
        raise TypeError(f"{spec.name}: params must be a dataclass, got {spec.params!r}")
    CONTROLLERS[spec.name] = spec
    return spec


def unregister(name: str) -> None:
    """Remove controller ``name`` from the registry (if there)."""
    CONTROLLERS.pop(name, None)


def controller_spec(name: str, field: str = "controller") -> ControllerSpec:
    """The spec of controller ``name``; a :class:`FieldError` on ``field`` if there is none."""
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise FieldError(field, f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}") from None


# ---- the built-in controllers -------------------------------------------------------------------------------


SAMPLING_WEIGHTS = ("a_cte", "a_time", "a_col")


def _sampling_params(options: P.SamplingOptions, weights: Mapping[str, float]) -> Any:
    from pushr.control.sampling_mpc import SamplingMPCParams

    unknown = sorted(set(weights) - set(SAMPLING_WEIGHTS))
    if unknown:
        raise FieldError(f"weights.{unknown[0]}", f"unknown weight; choose from {', '.join(SAMPLING_WEIGHTS)}")
    base = SamplingMPCParams()
    return replace(
        base,
        a_cte=float(weights.get("a_cte", base.a_cte)),
        a_time=float(weights.get("a_time", base.a_time)),
        a_col=float(weights.get("a_col", base.a_col)),
        push_steer=options.push_steer,
    )


def _sampling(plan: RobotPlan, options: P.SamplingOptions, weights: Mapping[str, float]) -> Controller:
    from pushr.control.sampling_mpc import SamplingMPC

    return SamplingMPC(plan, _sampling_params(options, weights))


def _gp(plan: RobotPlan, options: P.SamplingOptions, weights: Mapping[str, float]) -> Controller:
    from pushr.control.sampling_mpc import SamplingMPC

    return SamplingMPC.gp(plan, _sampling_params(options, weights))


def _keywords(options: Any) -> dict[str, Any]:
    """An options dataclass as the controller's keyword arguments (its fields are the constructor's names; nested
    dataclasses such as ``weights`` stay objects)."""
    return {f.name: getattr(options, f.name) for f in dataclasses.fields(options)}


def _nmpc(plan: RobotPlan, options: P.NMPCOptions, weights: Mapping[str, float]) -> Controller:
    from pushr.control.nmpc import NonlinearMPC

    return NonlinearMPC(plan, **_keywords(options))


def _pushing_nmpc(plan: RobotPlan, options: P.PushingNMPCOptions, weights: Mapping[str, float]) -> Controller:
    from pushr.control.pushing_nmpc import PushingNMPC

    return PushingNMPC(plan, **_keywords(options))


def _ltv(plan: RobotPlan, options: P.LTVOptions, weights: Mapping[str, float]) -> Controller:
    from pushr.control.ltv_mpc import LTVMPC

    return LTVMPC(plan, **_keywords(options))


def _ltv_cvxpy(plan: RobotPlan, options: P.LTVOptions, weights: Mapping[str, float]) -> Controller:
    from pushr.control.ltv_mpc import CvxpyLTVMPC

    return CvxpyLTVMPC(plan, **_keywords(options))


def _nhttc(plan: RobotPlan, options: P.NHTTCParams, weights: Mapping[str, float]) -> Controller:
    from pushr.control.nhttc import NHTTCController

    return NHTTCController(plan, options)


for _spec in (
    ControllerSpec("sampling", _sampling, P.SamplingOptions, weights=True, description="the paper's sampling MPC"),
    ControllerSpec("gp", _gp, P.SamplingOptions, weights=True, description="the sampling MPC with a_col = 0"),
    ControllerSpec("nmpc", _nmpc, P.NMPCOptions, description="nonlinear MPC, CasADi + IPOPT"),
    ControllerSpec("pushing-nmpc", _pushing_nmpc, P.PushingNMPCOptions, description="the NMPC with motion cones"),
    ControllerSpec("ltv", _ltv, P.LTVOptions, description="linear time-varying MPC, OSQP"),
    ControllerSpec("ltv-cvxpy", _ltv_cvxpy, P.LTVOptions, description="the LTV QP in cvxpy"),
    ControllerSpec(
        "nhttc", _nhttc, P.NHTTCParams, needs="goals", tracks_time=False, description="the NH-TTC local controller"
    ),
):
    register(_spec)


# ---- options: parsed and checked from the params dataclass ----------------------------------------------------


def option_names(params: type[Any], prefix: str = "") -> list[str]:
    """The option keys of a params dataclass: its fields, a nested dataclass's as ``FIELD.NAME``."""
    hints = typing.get_type_hints(params)
    out: list[str] = []
    for f in dataclasses.fields(params):
        kind = hints[f.name]
        if dataclasses.is_dataclass(kind):
            out += option_names(kind, f"{prefix}{f.name}.")  # type: ignore[arg-type]
        else:
            out.append(prefix + f.name)
    return out


def check_option_names(name: str, options: Mapping[str, Any], field: str | None = None) -> None:
    """A :class:`FieldError` (on ``field``, default ``options.KEY``) for an option controller ``name`` lacks."""
    allowed = option_names(controller_spec(name).params)
    for key in options:
        if key not in allowed:
            choices = ", ".join(allowed) if allowed else "none"
            raise FieldError(field or f"options.{key}", f"{key!r} is not an option of controller {name!r} ({choices})")


def check_options(name: str, options: Mapping[str, Any], field: str | None = None) -> None:
    """Every option of controller ``name`` known (a :class:`FieldError` on ``field``, default ``options.KEY``)
    and valid (on ``options.KEY``) as far as it can be without the plan (bounds from the car are checked when the
    controller is built): for a config or the command line, before anything is planned."""
    check_option_names(name, options, field)
    parse_options(controller_spec(name).params, options, None)


def _bound(bound: P.Bound, plan: RobotPlan | None) -> float | None:
    if bound is None or isinstance(bound, int | float):
        return bound
    if plan is None:  # a bound from the car, checked once the plan is known
        return None
    return float(getattr(plan.car, bound))


def _number(
    key: str, value: Any, meta: Mapping[str, Any], plan: RobotPlan | None, integer: bool, default: Any
) -> float | int:
    if isinstance(value, bool):
        raise FieldError(f"options.{key}", f"expected a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise FieldError(f"options.{key}", f"expected a number, got {value!r}") from None
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    gt, ge, le = (_bound(meta.get(k), plan) for k in ("gt", "ge", "le"))
    lo = f"> {gt:g}" if gt is not None else f">= {ge:g}" if ge is not None else ""
    if gt is not None and le is not None:
        must = f"in ({gt:g}, {le:g}]{unit}"
    elif le is not None:
        must = f"<= {le:g}{unit}"
    else:
        must = f"{lo}{unit}" if lo else f"a finite number{unit}"
    infinite_ok = isinstance(default, float) and math.isinf(default)  # e.g. NHTTCParams.time_budget_ms
    if not (math.isfinite(number) or (infinite_ok and number > 0.0)):
        raise FieldError(f"options.{key}", f"must be {must}, got {value!r}")
    if (
        (gt is not None and not number > gt)
        or (ge is not None and not number >= ge)
        or (le is not None and number > le)
    ):
        raise FieldError(f"options.{key}", f"must be {must}, got {value!r}")
    if integer:
        if number != int(number):
            raise FieldError(f"options.{key}", f"must be a whole number, got {value!r}")
        return int(number)
    return number


def _value(key: str, kind: Any, value: Any, meta: Mapping[str, Any], plan: RobotPlan | None, default: Any) -> Any:
    """``value`` for a field of type ``kind``, checked and converted (``float | None``, ``str | float``, a
    ``Literal`` of names, ``bool``, ``int``, ``float``, ``str``)."""
    args = typing.get_args(kind)
    if typing.get_origin(kind) is Literal:
        if value not in args:
            choices = " or ".join(repr(a) for a in args)
            raise FieldError(f"options.{key}", f"must be {choices}, got {value!r}")
        return value
    if args and type(None) in args:  # optional: None stays None
        if value is None:
            return None
        rest = [a for a in args if a is not type(None)]
        kind = rest[0] if len(rest) == 1 else typing.Union[tuple(rest)]  # noqa: UP007 -- built at run time
        args = typing.get_args(kind)
    if args:  # a union such as str | float: a number if it is one, else the text
        if float in args and not isinstance(value, bool | str):
            return _number(key, value, meta, plan, False, default)
        if str in args and isinstance(value, str):
            return value
        return _number(key, value, meta, plan, False, default)
    if kind is bool:
        if not isinstance(value, bool):
            raise FieldError(f"options.{key}", f"must be true or false, got {value!r}")
        return value
    if kind is int or kind is float:
        return _number(key, value, meta, plan, kind is int, default)
    if kind is str:
        if not isinstance(value, str):
            raise FieldError(f"options.{key}", f"expected text, got {value!r}")
        return value
    raise TypeError(f"option {key}: unsupported field type {kind!r}")  # a params dataclass the factory cannot read


def parse_options(
    params: type[Any], options: Mapping[str, Any], plan: RobotPlan | None = None, prefix: str = ""
) -> Any:
    """An instance of dataclass ``params`` with ``options`` (keys as :func:`option_names`) over its defaults,
    each checked by its field's type and range (bounds from the car need ``plan``)."""
    hints = typing.get_type_hints(params)
    values: dict[str, Any] = {}
    for f in dataclasses.fields(params):
        key, kind = prefix + f.name, hints[f.name]
        if dataclasses.is_dataclass(kind):
            nested = {k: v for k, v in options.items() if k.startswith(key + ".")}
            if nested:
                values[f.name] = parse_options(kind, nested, plan, key + ".")  # type: ignore[arg-type]
        elif key in options:
            values[f.name] = _value(key, kind, options[key], f.metadata, plan, f.default)
    try:
        return params(**values)
    except ValueError as exc:  # the dataclass's own check (e.g. NHTTCParams.__post_init__)
        named = [k for k in options if k.rsplit(".", 1)[-1] in str(exc)]
        raise FieldError(f"options.{named[0]}" if named else "options", str(exc)) from None


def make_controller(
    name: str,
    plan: RobotPlan,
    weights: Mapping[str, float] | None = None,
    options: Mapping[str, Any] | None = None,
) -> Controller:
    """Build controller ``name`` (see :data:`CONTROLLERS`) for one robot's plan.

    ``weights``: cost weights of the sampling MPC (``a_cte``, ``a_time``, ``a_col``) instead of the paper's;
    for ``gp`` the collision weight stays 0 (that is what the baseline is).  ``options``: the controller's
    settings (the fields of its spec's ``params``, e.g. ``{"mu": 0.3}`` for ``pushing-nmpc``,
    ``{"push_steer": 0.17}`` for ``sampling``, ``{"weights.position": 30.0}`` for ``ltv``); a
    :class:`FieldError` names any that does not apply or is out of range."""
    spec = controller_spec(name)
    options = options or {}
    check_option_names(name, options)
    checked = parse_options(spec.params, options, plan)
    if weights and not spec.weights:
        with_weights = ", ".join(n for n, s in CONTROLLERS.items() if s.weights)
        raise FieldError("weights", f"cost weights apply to the sampling MPC ({with_weights}), not to {name!r}")
    return spec.build(plan, checked, weights or {})


def parse_controller_list(text: str, field: str = "controllers") -> list[str]:
    """A comma-separated list of controller names, checked (duplicates dropped, order kept)."""
    names = [part.strip() for part in text.split(",") if part.strip()]
    if not names:
        raise FieldError(field, "no controller given")
    for name in names:
        controller_spec(name, field)
    return list(dict.fromkeys(names))
