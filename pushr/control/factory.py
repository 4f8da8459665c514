"""Controllers by name: what ``pushr mpc compare``, ``pushr mpc bench`` and the systems build per robot.

=============  ==========================================================================================
name           controller
=============  ==========================================================================================
``sampling``   the paper's sampling MPC (:class:`~pushr.control.sampling_mpc.SamplingMPC`, a_col = 15)
``gp``         the same without the collision term (a_col = 0): the GP baseline's controller
``nmpc``       nonlinear MPC, CasADi + IPOPT (:class:`~pushr.control.nmpc.NonlinearMPC`)
``ltv``        linear time-varying MPC, OSQP with a fixed sparsity (:class:`~pushr.control.ltv_mpc.LTVMPC`)
``ltv-cvxpy``  the same QP written in cvxpy (:class:`~pushr.control.ltv_mpc.CvxpyLTVMPC`; readable, slower)
``nhttc``      the NH-TTC local controller of the lc / ta-lc baselines
               (:class:`~pushr.control.nhttc.NHTTCController`)
=============  ==========================================================================================

Imports are lazy: CasADi, OSQP and cvxpy are only loaded when a controller that needs them is built.
"""

from __future__ import annotations

from collections.abc import Callable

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
    "ltv": _ltv,
    "ltv-cvxpy": _ltv_cvxpy,
    "nhttc": _nhttc,
}


def make_controller(name: str, plan: RobotPlan) -> Controller:
    """Build controller ``name`` (see :data:`CONTROLLERS`) for one robot's plan."""
    try:
        build = CONTROLLERS[name]
    except KeyError:
        raise FieldError("controller", f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}") from None
    return build(plan)


def parse_controller_list(text: str, field: str = "--controllers") -> list[str]:
    """A comma-separated list of controller names, checked (duplicates dropped, order kept)."""
    names = [part.strip() for part in text.split(",") if part.strip()]
    if not names:
        raise FieldError(field, "no controller given")
    for name in names:
        if name not in CONTROLLERS:
            raise FieldError(field, f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    return list(dict.fromkeys(names))
