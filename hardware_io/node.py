"""A robot's node: the onboard loop (:mod:`.onboard`) driven by the coordinator's messages (:mod:`.messages`).

Messages handled: ``plan`` (``{"robot", "trial", "controller", "options", "plan": pushr-plan/1 document}``: the
document is read with the one plan loader (:meth:`pushr.planning.plan.Plan.from_dict`: a plan whose format is
broken is refused, ``stopped`` with the loader's one-line reason, and nothing is loaded), the robot's controller,
with its options (its spec's params, :mod:`pushr.control.params`; may be absent), is built from its part of the
plan with :func:`pushr.control.factory.make_controller`, the same object as in simulation, the plan's other
robots become the neighbours tracked; then the controller is warmed up
(:func:`pushr.control.base.warm_up`: its kernels compiled or loaded on the plan's start, so that its first
call after the start signal takes milliseconds, not the seconds that would leave the pose stale and the robot
late), and only then is ``loaded`` reported, with ``warmup_ms``; ``warming`` is reported before it starts;
a ``plan`` of the running trial with a ``revision`` above the loaded one, and ``plan_start`` (s on the trial
clock), is a repair (:mod:`pushr.control.supervisor`): its controller is made by the same factory, told the time
since ``plan_start`` (:class:`~pushr.control.supervisor.Rebased`), and driven from the next period on without
stopping the car or warming up (the first plan warmed the kernels); a broken one stops the car, ``stopped``
with ``failure`` ``"fault"``),
``start`` (``{"trial", "start_at"}``: the common start, on the coordinator's wall clock, converted to this
machine's monotonic clock; the status echoes ``start_at`` at once, so the coordinator knows every robot has
the same start), ``abort`` (``{"reason"}``: stop and drop the plan).  Status (``{"trial", "state", "reason",
"t", "finished", "warmup_ms", "start_at", "statuses", "revision"}``) goes out five times a second (at once
after a plan, a start or a repair):
``state`` is ``idle``, ``warming``, ``loaded`` (warm, waiting for the start), ``driving`` or ``stopped`` (with
the reason, and ``failure``: ``"fault"`` for a stop while driving, e.g. a stale pose, or ``"controller_error"``
when the controller raised, the reason then ``"<ExcType>: <message>"``), ``finished`` once the plan's time is
over (its current plan's start + duration + 2 s, as in simulation) or the controller has no goal left;
``statuses`` counts the controller's status per period it drove ({status: periods}); the periodic status adds
``commands``, the commands sent to the VESC since the previous one (``[t s since the start, v m/s, steer
rad]`` each, from the start on).  A controller that raises
ends the node (the onboard loop stops the car and re-raises) after that last status.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hardware_io.messages import RobotBus
from hardware_io.onboard import OnboardLoop
from pushr.control.base import Controller, start_observation, warm_up
from pushr.control.block_path import BlockPathTracking
from pushr.control.factory import make_controller
from pushr.control.guard import CollisionGuard
from pushr.control.supervisor import Rebased
from pushr.planning.plan import Plan, RobotPlan
from pushr.planning.timing import FINISH_SETTLE_S
from pushr.util.errors import FieldError

STATUS_PERIOD = 0.2  # s


class RobotNode:
    """One robot: its loop and its bus (module docstring)."""

    def __init__(self, loop: OnboardLoop, bus: RobotBus) -> None:
        self.loop, self.bus = loop, bus
        self.trial: str | None = None
        self.plan: RobotPlan | None = None
        self.warmup_ms: float | None = None
        self.start_wall: float | None = None  # the coordinator's start time (its wall clock, s)
        self._last_status = -1.0
        self.revision = 0  # the plan's revision: 0 the trial's first plan, then one per repair of this robot's
        self.plan_start = 0.0  # s on the trial clock (since the start signal) at which the current plan starts
        self.refused = ""  # why a repaired plan of this trial was refused (the car stopped; reported as a fault)

    def handle(self, messages: list[Any]) -> None:
        for m in messages:
            if m.kind == "plan" and m.body.get("trial") != self.trial:
                trial = str(m.body.get("trial"))
                # Building and warming up the controller keep the loop from stepping (seconds when the kernels
                # compile): the coordinator is told first, so that it does not resend the plan meanwhile.
                self.bus.send_status({"trial": trial, "state": "warming", "reason": "", "t": None, "finished": False})
                try:
                    whole = Plan.from_dict(m.body.get("plan"))  # validated here: a robot runs no unchecked plan
                    plan = whole.robot_plan(self.loop.robot)
                    controller = _controller(m.body, plan, whole.arena, whole.obstacle_boxes())
                    others = [whole.start_pose(r) for r in whole.paths if r != plan.robot]
                except (KeyError, TypeError, ValueError, FieldError) as exc:
                    self.bus.send_status({"trial": trial, "state": "stopped", "reason": f"bad plan: {exc}"})
                    continue
                self.loop.hold("warming up")  # the car stands still while it warms up
                self.warmup_ms = warm_up(controller, start_observation(plan, others))
                self.trial, self.plan, self.start_wall = trial, plan, None
                self.revision, self.plan_start, self.refused = 0, 0.0, ""
                # The neighbours to avoid are the plan's other robots (motion capture tracks them all).
                self.loop.tracker.robots = list(dict.fromkeys([self.loop.robot, *whole.paths]))
                self.loop.track_blocks(_block_sizes(plan))  # the blocks observed (and the bumper's offset)
                self.loop.load(controller, None)
                self._last_status = -1.0  # report at once
            elif m.kind == "plan" and self.plan is not None and _revision(m.body) > self.revision:  # a repair
                # (only of this trial: a message of another trial took the branch above)
                self._repair(m.body)
            elif m.kind == "start" and m.body.get("trial") == self.trial and self.loop.start_at is None:
                self.start_wall = float(m.body["start_at"])
                self.loop.start(self.loop.clock() + (self.start_wall - time.time()))
                self._last_status = -1.0  # acknowledge the start at once
            elif m.kind == "abort":
                self.loop.abort(str(m.body.get("reason", "aborted")))
                self.plan = None

    def _repair(self, body: dict[str, Any]) -> None:
        """Switch to a repaired plan of this trial without stopping: its controller made by the same factory,
        told the time since the new plan's start (``plan_start``, s on the trial clock; :class:`Rebased`), not
        warmed up (its kind's kernels are: the first plan's warm-up), so the car drives on."""
        try:
            whole = Plan.from_dict(body.get("plan"))
            plan = whole.robot_plan(self.loop.robot)
            start = float(body["plan_start"])
            controller = _controller(body, plan, whole.arena, whole.obstacle_boxes())
        except (KeyError, TypeError, ValueError, FieldError) as exc:  # the car stops: the others' plans assume it
            self.refused = f"bad repaired plan: {exc}"
            self.loop.abort(self.refused)
            self.plan = None
            self._last_status = -1.0
            return
        self.plan, self.revision, self.plan_start = plan, _revision(body), start
        self.loop.track_blocks(_block_sizes(plan))  # a repair may give it other blocks
        self.loop.switch(Rebased(controller, start))
        self._last_status = -1.0  # acknowledge the revision at once

    def status(self) -> dict[str, Any]:
        loop = self.loop
        now = loop.clock()
        t = now - loop.start_at if loop.start_at is not None else None
        finished = False
        if self.plan is not None and t is not None:
            done = loop.controller is not None and loop.controller.diagnostics.status == "done"
            finished = done or t > self.plan_start + self.plan.duration + FINISH_SETTLE_S
        reason = loop.state_reason
        failure: str | None = None
        error = loop.controller_error
        if error is not None:
            state, failure, reason = "stopped", "controller_error", f"{type(error).__name__}: {error}"
        elif self.refused:
            state, failure, reason = "stopped", "fault", self.refused
        elif loop.controller is None:
            state = "idle"
        elif loop.start_at is None:
            state = "loaded"
        else:
            state = "stopped" if reason else "driving"
            if reason and reason != "waiting for the start signal":
                failure = "fault"
        return {
            "trial": self.trial,
            "state": state,
            "reason": reason,
            "failure": failure,
            "t": t,
            "finished": finished,
            "warmup_ms": self.warmup_ms,
            "start_at": self.start_wall if loop.start_at is not None else None,
            "statuses": dict(loop.statuses),
            "revision": self.revision,
        }

    def step(self) -> None:
        self.handle(self.bus.receive(0.0))
        self.loop.step()
        now = self.loop.clock()
        if now - self._last_status >= STATUS_PERIOD:
            # with the commands sent to the VESC since the last status (a session recording's, hardware_io.bag)
            self.bus.send_status(self.status() | {"commands": self.loop.drain_sent()})
            self._last_status = now

    def run(self, stop: threading.Event | None = None) -> None:
        """Step at the loop's rate until ``stop`` is set (or Ctrl-C, or an error); the car is stopped on the way
        out (:meth:`OnboardLoop.run`'s safety), and the plan dropped."""
        try:
            self.loop.run(until=stop.is_set if stop is not None else None, step=self.step)
        except Exception:
            if self.loop.controller_error is not None:  # the coordinator is told why (the car is stopped)
                self.bus.send_status(self.status())
            raise
        finally:
            self.loop.abort("node stopped")
            self.loop.step()  # sends the stop for the dropped plan


def _revision(body: dict[str, Any]) -> int:
    """A plan message's revision (0: a trial's first plan; a repair's count up from 1)."""
    try:
        return int(body.get("revision", 0))
    except (TypeError, ValueError):
        return 0


def _block_sizes(plan: RobotPlan) -> dict[str, float]:
    """The sizes (m) of the blocks of ``plan``'s world (every one it lists, and those it pushes), by id: the loop
    tracks them all (the guard keeps the car off the others' blocks too)."""
    ids = dict.fromkeys([*plan.axle_to_block, *(b for b in plan.blocks if b is not None)])
    return {b: plan.size_for(b) for b in ids}


def _controller(
    body: Mapping[str, Any], plan: RobotPlan, arena: Sequence[float], obstacles: NDArray[np.float64] | None = None
) -> Controller:
    """The controller a ``plan`` message asks for, on ``plan``: its kind and options, guarded against the other
    robots and the ``arena``'s edge (the plan's; :class:`~pushr.control.guard.CollisionGuard`) where the message
    says so (a trial with recovery)."""
    controller = make_controller(str(body["controller"]), plan, None, body.get("options") or None)
    if not body.get("guard"):
        return controller
    # the stack the simulator's trials with recovery run (pushr.trial.run): the block's path tracked (from the
    # offset on the bumper the loop observes by motion capture), guarded
    return CollisionGuard(BlockPathTracking(controller, plan), plan, arena=arena, obstacles=obstacles)
