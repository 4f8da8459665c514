"""The one controller interface: built per robot from its plan, called at a fixed rate, returns (v, steer).

A controller sees only its own robot's plan (:class:`pushr.planning.plan.RobotPlan`), its own
measured pose and speed, and the other robots' measured poses and velocities
(:class:`Observation`) -- never their plans, and never whether it runs in a
simulator or the lab.  Each call returns a :class:`Command` and leaves
:class:`Diagnostics` (cost terms, solve time, solver status) in
``controller.diagnostics``.

Warm-up: the first call of some controllers compiles or loads code (the numba kernels of the sampling MPC and
NH-TTC, once per process; IPOPT's plugin and the CasADi functions' memory) and takes seconds instead of
milliseconds.  :func:`warm_up` runs that path before a trial's clock starts, on a representative input
(:func:`start_observation`), through a controller's ``warm_up(obs)`` where it has one
(:class:`CopyWarmUp`: a call of a deep copy, so the controller's own state -- estimates, warm starts, stall
timers, diagnostics -- is as if it had not happened).  Warm-up time is reported on its own (``warmup_ms``),
never in the per-call ``solve_ms``.

Frames and units: world frame, metres, seconds, radians, CCW yaw in (-pi, pi];
a pose is the rear-axle centre; ``v`` is the rear-axle speed (m/s, negative =
reverse), ``steer`` the front-wheel angle (rad, positive = left).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from pushr.models.car import CarParams
from pushr.planning.plan import RobotPlan

DEFAULT_RATE_HZ = 50.0


@dataclass(frozen=True)
class Observation:
    """What a controller is told at each call.

    ``t``: seconds since the plan was published; ``pose``: own measured pose
    ``(3,)``; ``speed``: own measured signed speed (m/s); ``others``: the
    other robots' measured poses ``(n, 3)``; ``others_velocity``: their
    measured world-frame velocities ``(n, 2)`` (m/s); ``lateral_offset``: the
    lateral offset ``e`` (m, car frame +y) of the block's centre along this robot's bumper
    (a simulator, from its contact state; the lab's onboard loop, from motion
    capture), else None (no block on the bumper); ``blocks``: the blocks' observed poses ``(m, 3)`` (centres
    and yaws) and ``block_ids`` their ids, in the same order (empty where blocks are not observed; their sizes are
    in the plan, :meth:`~pushr.planning.plan.RobotPlan.size_for`).
    """

    t: float
    pose: NDArray[np.float64]
    speed: float
    others: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    others_velocity: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    lateral_offset: float | None = None
    blocks: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    block_ids: tuple[str, ...] = ()


@dataclass(frozen=True)
class Command:
    v: float  # m/s
    steer: float  # rad

    def clipped(self, car: CarParams, steer_limit: float | None = None, allow_reverse: bool = True) -> Command:
        """Within the car's limits (and a tighter steering limit, e.g. pushing)."""
        limit = car.steer_max if steer_limit is None else min(car.steer_max, steer_limit)
        # min/max on floats: np.clip on scalars costs ~10 microseconds, and this runs every control call.
        v = min(max(float(self.v), -car.v_max if allow_reverse else 0.0), car.v_max)
        return Command(v, min(max(float(self.steer), -limit), limit))


@dataclass
class Diagnostics:
    """Per-call diagnostics: solve time (ms), solver status, the chosen solution's cost terms, anything else."""

    solve_ms: float = 0.0
    status: str = "ok"
    cost_terms: dict[str, float] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class Controller(Protocol):
    """What the executor (simulator or lab) calls.  ``name`` identifies the formulation."""

    name: str
    diagnostics: Diagnostics

    def __call__(self, obs: Observation) -> Command: ...


@runtime_checkable
class PlanSupervisor(Protocol):
    """What the executor (simulator or lab) asks, once per control period, before the controllers run: given the
    time since the first plan's publication (s), the robots' measured poses ``(n, 3)`` and the blocks' observed
    poses ``(m, 3)``, the controllers to switch to now by robot index (a repaired plan's; empty: none).
    ``time_limit`` (s) is the run's limit, which repairs may extend; ``repairs`` their records
    (:class:`pushr.control.supervisor.Supervisor` is the one implementation)."""

    time_limit: float
    repairs: list[Any]

    def __call__(
        self, t: float, robot_poses: NDArray[np.float64], block_poses: NDArray[np.float64]
    ) -> dict[int, Controller]: ...


class CopyWarmUp:
    """Mixin giving a controller ``warm_up(obs)``: two calls (``obs`` and one period later) of a deep copy.

    What is compiled or loaded once per process (numba kernels, IPOPT's plugin) or shared by the copy (the
    CasADi functions) is ready afterwards; the copy's state changes are dropped with it.  Two calls, because
    some controllers take a different path on their first call (a cold solve) than later (a warm-started one).
    """

    def _shared_in_warm_up(self) -> tuple[object, ...]:
        """What the copy shares with this controller instead of copying it: code, not state (e.g. compiled
        solvers that keep nothing between calls but what they are given, whose first run is the warm-up)."""
        return ()

    def warm_up(self, obs: Observation) -> None:
        twin = copy.deepcopy(self, {id(shared): shared for shared in self._shared_in_warm_up()})
        twin(obs)  # type: ignore[operator]
        twin(replace(obs, t=obs.t + 1.0 / DEFAULT_RATE_HZ))  # type: ignore[operator]


def start_observation(plan: RobotPlan, others: Sequence[NDArray[np.float64]] = ()) -> Observation:
    """A representative first input: at t = 0, at the plan's start, standing, the other robots (their start
    poses ``(3,)`` each) standing too; what :func:`warm_up` is given where no measurement is taken yet."""
    return Observation(
        0.0,
        np.array(plan.poses[0], dtype=np.float64),
        0.0,
        np.array(others, dtype=np.float64).reshape(-1, 3),
        np.zeros((len(others), 2)),
    )


def warm_up(controller: Controller, obs: Observation) -> float:
    """Run ``controller``'s compile/load path on ``obs`` (its ``warm_up(obs)``; nothing for a controller without
    one) and return the time it took (ms): the warm-up, kept apart from the per-call solve times.  The
    controller's later commands are the same as without it (tests/test_controllers.py)."""
    watch = Stopwatch()
    hook = getattr(controller, "warm_up", None)
    if hook is not None:
        hook(obs)
    return watch.ms()


class Stopwatch:
    """Measures a call's solve time into a :class:`Diagnostics`."""

    def __init__(self) -> None:
        self.start = time.perf_counter()

    def ms(self) -> float:
        return 1e3 * (time.perf_counter() - self.start)
