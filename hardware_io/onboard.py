"""The onboard loop of one car: the newest motion-capture poses -> the robot's controller -> the VESC, at 50 Hz.

The controller is the same object as in simulation (:func:`pushr.control.factory.make_controller` on the
robot's plan); the loop only builds its :class:`~pushr.control.base.Observation` from motion capture instead
of a plant.  ``t`` is the time since the common start signal (``start_at`` on the loop's clock).

Safety: every period that cannot command a fresh, planned motion commands zero speed and neutral steering
instead, and the reason is logged once when it begins (``events``):

- no plan loaded, or the plan was withdrawn (:meth:`OnboardLoop.abort`): ``no plan``;
- before the start signal: ``waiting for the start signal``;
- the robot's own pose missing or older than ``max_age`` (100 ms) at the start of the period: ``pose stale`` /
  ``pose missing`` (a motion-capture dropout stops the car within one control period of the pose going stale);
- the VESC link down: the commands are dropped by the link and reported (``vesc link down``); the VESC's own
  command timeout stops the motor, and the link reconnects when the port comes back;
- an exception in the controller, or Ctrl-C, in :meth:`OnboardLoop.run`: zero speed and neutral steering are
  sent, the reason logged, and the loop ends (the exception is re-raised).

Neighbours whose poses are missing or stale are left out of the observation (and counted in ``stale_others``).
The blocks given to :meth:`OnboardLoop.track_blocks` (a node gives its plan's world's) are tracked too: the
observation's ``lateral_offset`` is the offset along the bumper of the one on it
(:func:`pushr.models.car.bumper_offset`), as a simulator gives it from its contact state, or None; its ``blocks``
and ``block_ids`` are those with a fresh pose (a block whose pose is missing or stale is left out).
Commands are always clamped to the car's limits before the VESC calibration's own clamps.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from hardware_io.mocap.sources import MocapSource
from hardware_io.mocap.tracker import PoseTracker, PoseUnavailable
from pushr.control.base import Command, Controller, Observation
from pushr.models.car import CarParams, bumper_offset

RATE_HZ = 50.0
SENT_KEPT = 500  # commands kept for the node's status (10 s at 50 Hz; a node reports them five times a second)
Pose = tuple[float, float, float]  # (x, y, yaw): world frame, m, rad


class Motor(Protocol):
    """What the loop drives: :class:`hardware_io.vesc.link.VescDriver` (or a test double)."""

    def command(self, v: float, steer: float) -> bool: ...

    def stop(self) -> bool: ...


@dataclass(frozen=True)
class LoopEvent:
    """Something the loop did: ``kind`` ``stop`` (zero speed sent from now on, ``reason`` why) or ``drive``
    (commanding the controller's output again); ``t`` on the loop's clock (s)."""

    t: float
    kind: str
    reason: str


class OnboardLoop:
    """One robot's loop (module docstring)."""

    def __init__(
        self,
        robot: str,
        motor: Motor,
        source: MocapSource,
        tracker: PoseTracker,
        car: CarParams | None = None,
        rate_hz: float = RATE_HZ,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if robot not in tracker.robots:
            raise ValueError(f"the tracker does not track {robot!r}")
        self.robot, self.motor, self.source, self.tracker = robot, motor, source, tracker
        self.car = car or CarParams()
        self.period = 1.0 / rate_hz
        self.clock, self.sleep = clock, sleep
        self.controller: Controller | None = None
        self.start_at: float | None = None
        self.events: list[LoopEvent] = []
        self.stale_others = 0
        self.periods = 0
        self.statuses: dict[str, int] = {}  # the loaded controller's status per period it drove (as the executor)
        self._state = ""  # "" = driving; else the reason of the current stop
        self.controller_error: Exception | None = None  # what the controller raised, if it did
        self._plan_reason = "no plan"
        self.block_sizes: dict[str, float] = {}  # the tracked blocks' sizes (m), by id
        self._blocks: PoseTracker | None = None
        # the commands sent since the start (t, v, steer), until a node reports them (:meth:`drain_sent`)
        self.sent: deque[tuple[float, float, float]] = deque(maxlen=SENT_KEPT)

    def track_blocks(self, sizes: Mapping[str, float]) -> None:
        """Track these blocks (id -> size, m) from motion capture, with the robots' calibration, to tell the
        controller where they are and the offset of the one on the bumper (module docstring)."""
        if dict(sizes) == self.block_sizes:
            return
        self.block_sizes = dict(sizes)
        calibration, max_age = self.tracker.calibration, self.tracker.max_age
        self._blocks = PoseTracker(list(sizes), calibration, max_age) if sizes else None

    def _observed_blocks(self, now: float) -> dict[str, Pose]:
        """The tracked blocks' fresh poses, by id (in the order they were given)."""
        seen: dict[str, Pose] = {}
        if self._blocks is None:
            return seen
        for block in self.block_sizes:
            try:
                seen[block] = self._blocks.latest(block, now).pose
            except PoseUnavailable:
                continue
        return seen

    def _bumper_offset(
        self, pose: tuple[float, float, float], seen: Mapping[str, tuple[float, float, float]]
    ) -> float | None:
        """The lateral offset (m) of the observed block on the bumper of the car at ``pose`` (the one nearest the
        bumper's centre), or None."""
        offset = None
        for block, where in seen.items():
            e = bumper_offset(self.car, pose, where[:2], self.block_sizes[block])
            if e is not None and (offset is None or abs(e) < abs(offset)):
                offset = e
        return offset

    @property
    def state_reason(self) -> str:
        """Why the car is stopped now ("" while it drives the controller's commands)."""
        return self._state

    # ---- from the coordinator ----
    def load(self, controller: Controller, start_at: float | None = None) -> None:
        """A plan's controller; it drives from ``start_at`` (the loop's clock; None: wait for :meth:`start`)."""
        self.controller, self.start_at = controller, start_at
        self.statuses = {}

    def start(self, start_at: float) -> None:
        self.start_at = start_at

    def switch(self, controller: Controller) -> None:
        """Drive a repaired plan's controller from the next period on, without stopping: the start and the
        statuses counted so far stay (the trial goes on; only its plan changed)."""
        self.controller = controller

    def abort(self, reason: str = "no plan") -> None:
        """Withdraw the plan: the car stops and stays stopped."""
        self.controller, self.start_at, self._plan_reason = None, None, reason

    def hold(self, reason: str) -> None:
        """Withdraw the plan and command a stop now (without reading motion capture): before something that
        keeps the loop from stepping for a while, e.g. a controller's warm-up."""
        self.abort(reason)
        self._stop(self.clock(), reason)

    # ---- the loop ----
    def _stop(self, now: float, reason: str) -> Command:
        if self._state != reason:
            self.events.append(LoopEvent(now, "stop", reason))
            self._state = reason
        if not self.motor.stop():
            self._note_link(now)
        return Command(0.0, 0.0)

    def _note_link(self, now: float) -> None:
        if not self.events or self.events[-1].reason != "vesc link down":
            self.events.append(LoopEvent(now, "fault", "vesc link down"))

    def drain_sent(self) -> list[tuple[float, float, float]]:
        """The commands sent since the start signal and the previous call: (t s since the start, v m/s, steer
        rad) each, oldest first (at most the last ``SENT_KEPT``)."""
        sent = list(self.sent)
        self.sent.clear()
        return sent

    def step(self) -> Command:
        """One control period: read motion capture, decide, command the VESC; the command sent."""
        self.periods += 1
        # The period's time first, then the newest frame: a pose's age is how old it was when the period began,
        # so a loop that is itself delayed (preempted on a loaded computer) between reading motion capture and
        # deciding does not take the newest pose for a stale one and stop the car.
        now = self.clock()
        command = self._period(now)
        if self.start_at is not None and now >= self.start_at:
            self.sent.append((now - self.start_at, command.v, command.steer))
        return command

    def _period(self, now: float) -> Command:
        """:meth:`step`'s work at ``now`` (the period's start, the loop's clock)."""
        frame = self.source.next_frame(0.0)
        if frame is not None:
            self.tracker.update(frame)
            if self._blocks is not None:
                self._blocks.update(frame)
        if self.controller is None:
            return self._stop(now, self._plan_reason)
        if self.start_at is None or now < self.start_at:
            return self._stop(now, "waiting for the start signal")
        try:
            own = self.tracker.latest(self.robot, now)
        except PoseUnavailable as exc:
            return self._stop(now, f"pose {exc.reason}")
        poses, velocities = [], []
        for other in self.tracker.robots:
            if other == self.robot:
                continue
            try:
                p = self.tracker.latest(other, now)
            except PoseUnavailable:
                self.stale_others += 1
                continue
            poses.append(p.pose)
            velocities.append(p.velocity)
        blocks = self._observed_blocks(now)
        obs = Observation(
            now - self.start_at,
            np.array(own.pose),
            own.speed,
            np.array(poses).reshape(-1, 3),
            np.array(velocities).reshape(-1, 2),
            self._bumper_offset(own.pose, blocks),
            np.array(list(blocks.values()), dtype=np.float64).reshape(-1, 3),
            tuple(blocks),
        )
        try:
            command = self.controller(obs).clipped(self.car)
        except Exception as exc:
            self.controller_error = exc  # the node reports it as the controller's (run stops the car, re-raises)
            raise
        status = self.controller.diagnostics.status
        self.statuses[status] = self.statuses.get(status, 0) + 1
        if self._state:
            self.events.append(LoopEvent(now, "drive", f"after: {self._state}"))
            self._state = ""
        if not self.motor.command(command.v, command.steer):
            self._note_link(now)
        return command

    def run(
        self,
        until: Callable[[], bool] | None = None,
        duration: float | None = None,
        step: Callable[[], object] | None = None,
    ) -> None:
        """Step at the loop's rate until ``until()`` is true or ``duration`` s have passed; on Ctrl-C or an
        exception the car is stopped (zero speed, neutral steering) before the loop ends.  ``step``: what one
        period does (default :meth:`step`; a node adds its messages around it)."""
        period_work = step if step is not None else self.step
        started = self.clock()
        next_tick = started
        try:
            while (until is None or not until()) and (duration is None or self.clock() - started < duration):
                period_work()
                next_tick += self.period
                delay = next_tick - self.clock()
                if delay > 0.0:
                    self.sleep(delay)
                else:
                    next_tick = self.clock()  # late: do not try to catch up with a burst
        except KeyboardInterrupt:
            self._stop(self.clock(), "interrupted (Ctrl-C)")
            raise
        except Exception as exc:
            self._stop(self.clock(), f"error: {type(exc).__name__}: {exc}")
            raise
        self._stop(self.clock(), "loop ended")
