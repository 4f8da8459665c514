"""The shell every formal MPC shares: a horizon of ``N`` steps of ``dt`` seconds, one solve per control call.

:class:`HorizonMPC` holds what :class:`~pushr.control.nmpc.NonlinearMPC`,
:class:`~pushr.control.pushing_nmpc.PushingNMPC` and the LTV MPCs (:mod:`pushr.control.ltv_mpc`) do alike: the
constructor's checks and shared fields, the state between calls (:meth:`HorizonMPC.reset`), the guarded control
call (the measured pose's check, its projection onto the path, the timing and diagnostics), the fallback and the
accepted solution's bookkeeping.  A subclass builds its solver once and implements :meth:`HorizonMPC._solve`:
one call's problem and solve, returning the solution or the solver's status.

Errors: a solver that fails (a status that is not "solved", a solver exception the subclass expects) makes the
call *fall back* -- the previous solution's control for the current time, else a stop -- with the status
``"fallback: <why>"`` and ``diagnostics.extra["fallback"] = True`` (counted per robot by the executor).  Any
other exception (a programming error: a ``TypeError`` in the problem set-up) propagates: the trial ends as
``controller_error`` (:func:`pushr.sim.executor.execute`).

World frame, metres, seconds, radians.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from pushr.control.base import Command, Diagnostics, Observation, Stopwatch
from pushr.control.horizon import plan_step_limits
from pushr.control.reference import Reference
from pushr.planning.plan import RobotPlan


class HorizonSettings(TypedDict, total=False):
    """The shell's settings a subclass takes as ``**shell: Unpack[HorizonSettings]`` and passes on
    (:class:`HorizonMPC`'s parameters; ``typing_extensions.Unpack``: ``typing.Unpack`` for ``**kwargs`` is 3.12)."""

    horizon: int
    dt: float
    weights: Any
    collision: bool
    d_safe: float
    max_neighbours: int


FloatArray = NDArray[np.float64]
FALLBACK = "fallback"  # the prefix of every fallback status ("fallback: <why>")


@dataclass
class HorizonSolution:
    """One accepted solve: predicted states ``(N+1, 3)`` at ``t + k dt`` (yaw unwrapped), controls ``(N, 2)``
    (m/s, rad), collision slacks ``(N, m)``, the cost terms and the solver's status."""

    states: FloatArray
    controls: FloatArray
    slacks: FloatArray
    status: str
    cost_terms: dict[str, float] = field(default_factory=dict)


class HorizonMPC(ABC):
    """The formal MPCs' shared shell (module docstring).

    ``plan``: this robot's plan; ``horizon`` steps of ``dt`` s; ``weights``: the subclass's cost weights
    (default ``weights_type()``); ``collision``: keep ``d_safe`` m between body centres from up to
    ``max_neighbours`` nearest other robots (0 without ``collision``).
    """

    name = "horizon-mpc"
    weights_type: type[Any] = object  # the subclass's weights dataclass

    def __init__(
        self,
        plan: RobotPlan,
        horizon: int = 12,
        dt: float = 0.125,
        weights: Any = None,
        collision: bool = True,
        d_safe: float = 0.6,
        *,
        max_neighbours: int = 4,
    ) -> None:
        if horizon < 1 or dt <= 0.0:
            raise ValueError(f"horizon must be >= 1 and dt > 0, got {horizon}, {dt}")
        self.plan = plan
        self.car = plan.car
        self.reference = Reference(plan)
        self.horizon = int(horizon)
        self.dt = float(dt)
        self.weights = weights if weights is not None else self.weights_type()
        self.collision = bool(collision)
        self.d_safe = float(d_safe)
        self.max_neighbours = int(max_neighbours) if collision else 0
        # The body centre (midway between rear bumper and front bumper face) ahead of the rear axle, m.
        self.centre_offset = 0.5 * (self.car.front - self.car.rear_overhang)
        # Per plan step: its phase's steering limit and whether reversing is allowed.
        self._step_steer, self._step_reverse = plan_step_limits(plan)
        self.diagnostics = Diagnostics()

    # ---- state between calls ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the previous solution (the next call is cold-started)."""
        self._prev_t: float | None = None
        self._prev_u: FloatArray | None = None  # the latest accepted solution's controls (N, 2)
        self._prev_cmd: Command | None = None
        self._s_hint: float | None = None
        #: The latest accepted solution: predicted states (N+1, 3) at t + k dt and controls (N, 2).
        self.predicted_states = np.zeros((self.horizon + 1, 3))
        self.predicted_controls = np.zeros((self.horizon, 2))
        #: Per step k of the latest call: the steering limit (rad) and the lowest speed (m/s) imposed.
        self.steer_limits = np.full(self.horizon, self.car.steer_max)
        self.v_min = np.full(self.horizon, -self.car.v_max)

    # ---- the subclass's part ---------------------------------------------------------------------------------
    @abstractmethod
    def _solve(
        self, obs: Observation, t: float, pose: FloatArray, s_now: float, diag: Diagnostics
    ) -> tuple[HorizonSolution | None, str]:
        """One call's problem and solve: the solution (None if the solver failed) and the solver's status.

        ``pose``: the measured pose (a copy, finite); ``s_now`` (m): its projection along the path.  Sets
        :attr:`steer_limits` and :attr:`v_min` to this call's bounds (the fallback clips to them) and fills
        ``diag.extra``; raises only for programming errors."""

    def _on_failure(self) -> None:  # noqa: B027 -- an optional hook: by default nothing to forget
        """Hook: forget solver warm starts after a fallback."""

    # ---- the control call -------------------------------------------------------------------------------------
    def __call__(self, obs: Observation) -> Command:
        """The command (rear-axle speed m/s, steering rad) for observation ``obs``; falls back on a solver failure
        (module docstring), raises on a programming error."""
        watch = Stopwatch()
        diag = Diagnostics()
        cmd = self._control(obs, diag)
        self._prev_cmd = cmd
        diag.solve_ms = watch.ms()
        self.diagnostics = diag
        return cmd

    def _control(self, obs: Observation, diag: Diagnostics) -> Command:
        t = float(obs.t)
        pose = np.asarray(obs.pose, dtype=float).copy()
        if not np.all(np.isfinite(pose)):  # a lost measurement: nothing to solve for
            return self._fall_back(t, diag, f"non-finite pose {pose}")
        ref = self.reference
        hint = self._s_hint if self._s_hint is not None else float(ref.s_at(t))
        s_now = float(ref.project(pose[:2], hint)[0])
        self._s_hint = s_now
        sol, status = self._solve(obs, t, pose, s_now, diag)
        if sol is None:
            return self._fall_back(t, diag, status)
        diag.status = sol.status
        diag.extra["fallback"] = False
        diag.cost_terms = sol.cost_terms
        ss = sol.slacks
        diag.extra["max_slack"] = max(float(ss.max()), 0.0) if ss.size else 0.0
        us = sol.controls
        self._prev_t, self._prev_u = t, us.copy()
        self.predicted_states, self.predicted_controls = sol.states, us
        lim, v_min = self.steer_limits, self.v_min
        return Command(float(us[0, 0]), float(us[0, 1])).clipped(self.car, float(lim[0]), bool(v_min[0] < 0.0))

    def _fall_back(self, t: float, diag: Diagnostics, why: str) -> Command:
        diag.status = f"{FALLBACK}: {why}"
        diag.extra["fallback"] = True
        self._on_failure()
        return self._fallback(t)

    def _fallback(self, t: float) -> Command:
        """The previous solution's control for time ``t`` (clipped to the latest limits), else stop."""
        if self._prev_u is None or self._prev_t is None or not 0.0 <= t - self._prev_t < self.horizon * self.dt:
            return Command(0.0, 0.0)
        k = min(int((t - self._prev_t) / self.dt), self.horizon - 1)
        allow_reverse = bool(self.v_min[0] < 0.0)
        u = self._prev_u[k]
        return Command(float(u[0]), float(u[1])).clipped(self.car, float(self.steer_limits[0]), allow_reverse)
