"""The executor: runs one controller per robot against a plant at a fixed rate and logs the trial.

The plan is "published" at t = 0.  Each period: the plant is measured; every robot's controller gets an
:class:`~pushr.control.base.Observation` with the time since then, its own measured pose and speed, and the
*other* robots' measured poses and velocities (never their plans); the commands are applied together and the
plant advances one period.  Logged per period: time, true robot poses, commands, solve times and solver
statuses, and the blocks' poses and contact state.  An optional ``monitor`` looks at the plant after every
period and may end the run early with a reason (a collision, or the work being done).  After every control
call it raises a Ctrl-C or SIGTERM that arrived meanwhile (:func:`pushr.util.interrupt.check`), even one the
controller's solver swallowed.

A controller that raises (a programming error: solver failures are the controller's own fallbacks, reported in
its diagnostics) ends the run at once with ``end_reason = "controller_error"`` and ``end_detail`` naming the
robot and the exception; Ctrl-C and SIGTERM (:class:`KeyboardInterrupt`) and ``SystemExit`` still propagate.

An optional ``supervisor`` (:class:`~pushr.control.base.PlanSupervisor`) is asked every period, after the
measurement and before the controllers, whether a plan must change: it is given the measured robot poses and the
blocks' observed poses (the measurement's, else the plant's), and the controllers it returns replace those robots'
controllers from this period on; the run lasts until its (possibly extended) ``time_limit``.

Before the first period every controller is warmed up (:func:`pushr.control.base.warm_up`, on the true start
poses, standing: the plant is not measured, so its noise stream is untouched): the first call's compile/load
time is not spent inside the first control period, and it is logged apart (``warmup_ms``), never in
``solve_ms``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.control.base import Controller, Observation, PlanSupervisor, warm_up
from pushr.sim.blocks import bumper_offsets
from pushr.sim.plant import Plant
from pushr.util import interrupt

Monitor = Callable[[float, Plant], str | None]  # (time after the period, plant) -> reason to stop, or None


CONTROLLER_ERROR = "controller_error"  # the end reason of a run a controller's exception stopped


@dataclass(kw_only=True)
class TrialLog:
    """What happened, per control period k (``times[k]`` s after the plan was published, before the step).

    ``poses[k]`` ``(n, 3)`` true robot poses at ``times[k]``; ``commands[k]`` ``(n, 2)`` what each controller
    returned from that period's measurement; ``solve_ms[k]`` ``(n,)``; ``block_poses[k]`` ``(m, 3)`` and
    ``block_contact[k]`` ``(m,)`` (index of the robot pushing each block, -1 = none) at ``times[k]``;
    ``statuses[i]`` counts robot i's solver statuses and ``fallbacks[i]`` its calls that fell back
    (``diagnostics.extra["fallback"]``).  ``final_*`` is the state after the last step, at ``end_time``;
    ``end_reason`` is the monitor's reason, ``controller_error`` (``end_detail``: "<robot>: <ExcType>: <message>"),
    or ``time limit``.  The ``all_*`` properties append the
    final state to the per-period arrays (``K + 1`` rows).
    """

    robots: tuple[str, ...]
    times: NDArray[np.float64]
    poses: NDArray[np.float64]
    commands: NDArray[np.float64]
    solve_ms: NDArray[np.float64]
    final_poses: NDArray[np.float64]
    statuses: list[dict[str, int]] = field(default_factory=list)
    block_poses: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 3)))
    block_contact: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int64))
    final_block_poses: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    end_time: float = 0.0
    end_reason: str = "time limit"
    final_block_contact: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    warmup_ms: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))  # (n,) each controller's warm-up
    end_detail: str = ""
    fallbacks: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # (n,)
    repairs: list[Any] = field(default_factory=list)  # the supervisor's records (pushr.control.supervisor.Repair)

    @property
    def all_poses(self) -> NDArray[np.float64]:
        """True poses at every period boundary, including after the last step: ``(K + 1, n, 3)``."""
        return np.concatenate([self.poses, self.final_poses[None]], axis=0)

    @property
    def all_times(self) -> NDArray[np.float64]:
        return np.append(self.times, self.end_time)

    @property
    def all_block_poses(self) -> NDArray[np.float64]:
        """Block poses at every period boundary, including after the last step: ``(K + 1, m, 3)``."""
        return np.concatenate([self.block_poses, self.final_block_poses[None]], axis=0)

    @property
    def all_block_contact(self) -> NDArray[np.int64]:
        """Block contact at every period boundary, including after the last step: ``(K + 1, m)``."""
        final = self.final_block_contact
        if final.shape != self.block_contact.shape[1:]:  # a log made without it: contact after the end unknown
            final = np.full(self.block_contact.shape[1:], -1, dtype=np.int64)
        return np.concatenate([self.block_contact, final[None]], axis=0)


def execute(
    robots: Sequence[str],
    controllers: Sequence[Controller],
    plant: Plant,
    duration: float,
    progress: Callable[[int], None] | None = None,
    hold_s: Sequence[float] | None = None,
    monitor: Monitor | None = None,
    warm: bool = True,
    supervisor: PlanSupervisor | None = None,
    block_ids: Sequence[str] = (),
) -> TrialLog:
    """Run ``controllers`` (one per robot, in the plant's robot order) for up to ``duration`` seconds.

    ``progress(k)`` is called every period (e.g. to advance a progress bar).  The rate is the plant's ``dt``.
    ``hold_s[i]`` (s) holds robot i's motors stopped until that time, a disturbance the controller is not told
    about (a robot that starts late): it is still called, its commands are logged, but stops are applied.
    ``monitor(t, plant)`` after each period may return a reason to stop early.  ``warm``: warm every controller
    up before the first period (module docstring); False leaves the compile/load to the first call.
    ``supervisor``: repairs the plans as the run goes (module docstring); ``duration`` then grows with its
    ``time_limit``.  ``block_ids``: the plant's blocks' ids, in its order; given, every observation carries the
    blocks as measured (``Observation.blocks``, what the supervisor is given; the collision guard keeps cars off
    them).
    """
    if len(robots) != len(controllers):
        raise ValueError(f"{len(robots)} robots but {len(controllers)} controllers")
    controllers = list(controllers)  # a supervisor's repairs replace entries
    block_ids = tuple(block_ids)
    if block_ids and len(block_ids) != len(plant.block_poses):
        raise ValueError(f"{len(block_ids)} block ids but the plant has {len(plant.block_poses)} blocks")
    steps = int(round(duration / plant.dt))
    n = len(controllers)
    m = len(plant.block_poses)
    times = np.arange(steps, dtype=float) * plant.dt
    poses = np.empty((steps, n, 3))
    commands = np.empty((steps, n, 2))
    solve_ms = np.empty((steps, n))
    block_poses = np.empty((steps, m, 3))
    block_contact = np.empty((steps, m), dtype=np.int64)
    statuses: list[dict[str, int]] = [{} for _ in range(n)]
    fallbacks = np.zeros(n, dtype=np.int64)
    index = np.arange(n)
    no_offsets = np.full(n, np.nan)
    hold = np.zeros(n) if hold_s is None else np.asarray(hold_s, dtype=float)
    warmup_ms = np.zeros(n)
    if warm:
        start = plant.true_poses
        for i, controller in enumerate(controllers):
            rest = index != i
            obs = Observation(0.0, start[i].copy(), 0.0, start[rest].copy(), np.zeros((n - 1, 2)))
            warmup_ms[i] = warm_up(controller, obs)
    reason, detail = "time limit", ""
    k = 0
    while k < steps:
        poses[k] = plant.true_poses
        block_poses[k] = plant.block_poses
        block_contact[k] = plant.block_contact
        meas = plant.measure()
        seen = getattr(meas, "block_poses", None)
        if seen is None or len(seen) != m:
            seen = block_poses[k]
        if supervisor is not None:
            switched = supervisor(float(times[k]), meas.poses, seen)
            for i, controller in switched.items():
                controllers[i] = controller
            more = int(round(supervisor.time_limit / plant.dt)) - steps
            if more > 0:  # a repair extended the run: room for it
                steps += more
                times = np.arange(steps, dtype=float) * plant.dt
                poses, commands, solve_ms, block_poses, block_contact = (
                    _grown(a, more) for a in (poses, commands, solve_ms, block_poses, block_contact)
                )
        offsets = bumper_offsets(poses[k], block_poses[k], block_contact[k]) if m else no_offsets
        for i, controller in enumerate(controllers):
            rest = index != i
            offset = None if math.isnan(offsets[i]) else float(offsets[i])
            obs = Observation(
                float(times[k]),
                meas.poses[i],
                float(meas.speeds[i]),
                meas.poses[rest],
                meas.velocities[rest],
                offset,
                seen if block_ids else _NO_BLOCKS,
                block_ids,
            )
            try:
                cmd = controller(obs)
            except Exception as exc:  # a bug in the controller: the trial fails with it, it is not hidden
                reason, detail = CONTROLLER_ERROR, f"{robots[i]}: {type(exc).__name__}: {exc}"
                break
            interrupt.check()  # a Ctrl-C a solver swallowed (CasADi does) stops the run here, not at its end
            commands[k, i] = (cmd.v, cmd.steer)
            diag = controller.diagnostics
            solve_ms[k, i] = diag.solve_ms
            statuses[i][diag.status] = statuses[i].get(diag.status, 0) + 1
            fallbacks[i] += bool(diag.extra.get("fallback", False))
        if reason == CONTROLLER_ERROR:  # the period is not applied: the log ends before it
            break
        plant.apply(np.where((times[k] < hold)[:, None], 0.0, commands[k]))
        if progress is not None:
            progress(k)
        if monitor is not None:
            why = monitor(float(times[k]) + plant.dt, plant)
            if why is not None:
                reason = why
                k += 1
                break
        k += 1
    done = k
    return TrialLog(
        robots=tuple(robots),
        times=times[:done],
        poses=poses[:done],
        commands=commands[:done],
        solve_ms=solve_ms[:done],
        final_poses=plant.true_poses,
        statuses=statuses,
        block_poses=block_poses[:done],
        block_contact=block_contact[:done],
        final_block_poses=plant.block_poses,
        end_time=done * plant.dt,
        end_reason=reason,
        end_detail=detail,
        final_block_contact=np.array(plant.block_contact, dtype=np.int64),
        warmup_ms=warmup_ms,
        fallbacks=fallbacks,
        repairs=list(supervisor.repairs) if supervisor is not None else [],
    )


_NO_BLOCKS = np.zeros((0, 3))


def _grown(array: NDArray[Any], more: int) -> NDArray[Any]:
    """``array`` with ``more`` uninitialized rows appended."""
    return np.concatenate([array, np.empty((more, *array.shape[1:]), dtype=array.dtype)])
