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

from collections.abc import Callable, Mapping
from dataclasses import replace

from ..errors import FieldError
from .base import Controller, RobotPlan


def _sampling(plan: RobotPlan) -> Controller:
    from .sampling_mpc import SamplingMPC

    return SamplingMPC(plan)


def _gp(plan: RobotPlan) -> Controller:
    from .sampling_mpc import SamplingMPC

    return SamplingMPC.gp(plan)


def _nmpc(plan: RobotPlan) -> Controller:
    from .nmpc import NonlinearMPC

    return NonlinearMPC(plan)


def _pushing_nmpc(plan: RobotPlan) -> Controller:
    from .pushing_nmpc import PushingNMPC

    return PushingNMPC(plan)


def _ltv(plan: RobotPlan) -> Controller:
    from .ltv_mpc import LTVMPC

    return LTVMPC(plan)


def _ltv_cvxpy(plan: RobotPlan) -> Controller:
    from .ltv_mpc import CvxpyLTVMPC

    return CvxpyLTVMPC(plan)


def _nhttc(plan: RobotPlan) -> Controller:
    from .nhttc import NHTTCController

    return NHTTCController(plan)


CONTROLLERS: dict[str, Callable[[RobotPlan], Controller]] = {
    "sampling": _sampling,
    "gp": _gp,
    "nmpc": _nmpc,
    "pushing-nmpc": _pushing_nmpc,
    "ltv": _ltv,
    "ltv-cvxpy": _ltv_cvxpy,
    "nhttc": _nhttc,
}


SAMPLING_WEIGHTS = ("a_cte", "a_time", "a_col")


def make_controller(name: str, plan: RobotPlan, weights: Mapping[str, float] | None = None) -> Controller:
    """Build controller ``name`` (see :data:`CONTROLLERS`) for one robot's plan.

    ``weights``: cost weights of the sampling MPC (``a_cte``, ``a_time``, ``a_col``) instead of the paper's;
    for ``gp`` the collision weight stays 0 (that is what the baseline is)."""
    try:
        build = CONTROLLERS[name]
    except KeyError:
        raise FieldError("controller", f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}") from None
    if not weights:
        return build(plan)
    if name not in ("sampling", "gp"):
        raise FieldError("weights", f"cost weights apply to the sampling MPC (sampling, gp), not to {name!r}")
    unknown = sorted(set(weights) - set(SAMPLING_WEIGHTS))
    if unknown:
        raise FieldError(f"weights.{unknown[0]}", f"unknown weight; choose from {', '.join(SAMPLING_WEIGHTS)}")
    from .sampling_mpc import SamplingMPC, SamplingMPCParams

    base = SamplingMPCParams()
    params = replace(
        base,
        a_cte=float(weights.get("a_cte", base.a_cte)),
        a_time=float(weights.get("a_time", base.a_time)),
        a_col=float(weights.get("a_col", base.a_col)),
    )
    return SamplingMPC.gp(plan, params) if name == "gp" else SamplingMPC(plan, params)


def parse_controller_list(text: str, field: str = "--controllers") -> list[str]:
    """A comma-separated list of controller names, checked (duplicates dropped, order kept)."""
    names = [part.strip() for part in text.split(",") if part.strip()]
    if not names:
        raise FieldError(field, "no controller given")
    for name in names:
        if name not in CONTROLLERS:
            raise FieldError(field, f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    return list(dict.fromkeys(names))
