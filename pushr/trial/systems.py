"""The systems of the ablation (docs/conventions.md), as named configurations of the pipeline's three layers: the
paper's five and a sixth, PuSHR with the pushing-aware NMPC.

==============  ===============  ===========  ==================================================================
name            task assignment  global plan  controller (``pushr.control.factory`` name)
==============  ===============  ===========  ==================================================================
``lc``          manual           none         ``nhttc``: the NH-TTC local controller
``ta-lc``       ECBS-TA          none         ``nhttc``
``gp``          manual           CL-CBS       ``gp``: the sampling MPC with a_col = 0
``gp-ca``       manual           CL-CBS       ``sampling``: the sampling MPC with a_col = 15
``pushr``       ECBS-TA          CL-CBS       ``sampling``
``pushr-nmpc``  ECBS-TA          CL-CBS       ``pushing-nmpc``: the NMPC with the block's motion cone (mu 0.25)
==============  ===============  ===========  ==================================================================

"Manual" is the assignment ranked at the median of all assignments by the ECBS-TA cost. ``pushr-nmpc`` is not
in the paper (it has no paper values); it plans exactly as ``pushr`` (the same :func:`pushr.trial.run.plan_key`,
so a trial of each for one scenario and seed shares one plan). A system's controller can be swapped
(:meth:`System.with_controller`), e.g. PuSHR with the nonlinear MPC.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from pushr.control.factory import CONTROLLERS, controller_spec
from pushr.util.errors import FieldError


@dataclass(frozen=True)
class System:
    """One configuration: ``assignment`` (``manual`` or ``ecbs-ta``), whether CL-CBS plans (``plans``), the
    per-robot ``controller`` and its ``controller_options`` ((key, value) pairs; a config's
    ``controller_options`` are applied over them)."""

    name: str
    assignment: str
    plans: bool
    controller: str
    description: str
    controller_options: tuple[tuple[str, Any], ...] = ()

    def with_controller(self, controller: str | None) -> System:
        """The same system with another controller (``None``: unchanged)."""
        if controller is None or controller == self.controller:
            return self
        spec = controller_spec(controller)
        if not self.plans and spec.needs == "plan":
            goal_seekers = ", ".join(n for n, s in CONTROLLERS.items() if s.needs == "goals")
            raise FieldError(
                "controller", f"system {self.name!r} has no global plan to track; only {goal_seekers} works"
            )
        # the system's options are its own controller's: another controller starts from its defaults
        return replace(self, name=f"{self.name}+{controller}", controller=controller, controller_options=())


SYSTEMS: dict[str, System] = {
    s.name: s
    for s in (
        System("lc", "manual", False, "nhttc", "manual assignment, no global plan, NH-TTC local controller"),
        System("ta-lc", "ecbs-ta", False, "nhttc", "ECBS-TA, no global plan, NH-TTC local controller"),
        System("gp", "manual", True, "gp", "manual assignment, CL-CBS, sampling MPC without collision cost"),
        System("gp-ca", "manual", True, "sampling", "manual assignment, CL-CBS, sampling MPC with collision cost"),
        System("pushr", "ecbs-ta", True, "sampling", "ECBS-TA, CL-CBS, sampling MPC with collision cost"),
        # d_safe 0.4 m: the plans' side-by-side passes leave it; the controller's own 0.6 m swerves off S4.b's plan
        # (docs/mpc.md: 1/10 against 10/10)
        System(
            "pushr-nmpc",
            "ecbs-ta",
            True,
            "pushing-nmpc",
            "ECBS-TA, CL-CBS, pushing-aware NMPC (motion cones), d_safe 0.4 m",
            (("d_safe", 0.4),),
        ),
    )
}


def get_system(name: str, controller: str | None = None) -> System:
    """The system ``name`` (optionally with another controller); a :class:`FieldError` on ``system`` if unknown
    (on ``controller`` for a controller that is unknown or needs a plan the system does not make)."""
    try:
        system = SYSTEMS[name]
    except KeyError:
        raise FieldError("system", f"unknown system {name!r}; choose from {', '.join(SYSTEMS)}") from None
    return system.with_controller(controller)
