"""A robot's node: the onboard loop (:mod:`.onboard`) driven by the coordinator's messages (:mod:`.messages`).

Messages handled: ``plan`` (``{"robot", "trial", "controller", "options", "plan": pushr-plan/1 document}``: the
robot's controller, with its options (:data:`pushr.control.factory.OPTIONS`; may be absent), is built from its
part of the plan with :func:`pushr.control.factory.make_controller`, the same object as in simulation, the
plan's other robots become the neighbours tracked, and ``loaded`` is reported),
``start`` (``{"trial", "start_at"}``: the common start, on the coordinator's wall clock, converted to this
machine's monotonic clock), ``abort`` (``{"reason"}``: stop and drop the plan).  Status (``{"trial",
"state", "reason", "t", "finished"}``) goes out five times a second:
``state`` is ``idle``, ``loaded``, ``driving`` or ``stopped`` (with the reason), ``finished`` once the plan's
time is over (its duration + 2 s, as in simulation) or the controller has no goal left.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from pushr.control.base import RobotPlan
from pushr.control.factory import make_controller
from pushr.errors import FieldError

from .messages import RobotBus
from .onboard import OnboardLoop

STATUS_PERIOD = 0.2  # s
FINISH_SETTLE_S = 2.0  # s after the plan's end, as pushr.trial


class RobotNode:
    """One robot: its loop and its bus (module docstring)."""

    def __init__(self, loop: OnboardLoop, bus: RobotBus) -> None:
        self.loop, self.bus = loop, bus
        self.trial: str | None = None
        self.plan: RobotPlan | None = None
        self._last_status = -1.0

    def handle(self, messages: list[Any]) -> None:
        for m in messages:
            if m.kind == "plan" and m.body.get("trial") != self.trial:
                try:
                    plan = RobotPlan.from_plan(m.body["plan"], self.loop.robot)
                    controller = make_controller(str(m.body["controller"]), plan, None, m.body.get("options") or None)
                except (KeyError, TypeError, ValueError, FieldError) as exc:
                    self.bus.send_status(
                        {"trial": m.body.get("trial"), "state": "stopped", "reason": f"bad plan: {exc}"}
                    )
                    continue
                self.trial, self.plan = str(m.body["trial"]), plan
                # The neighbours to avoid are the plan's other robots (motion capture tracks them all).
                self.loop.tracker.robots = list(dict.fromkeys([self.loop.robot, *m.body["plan"]["robots"]]))
                self.loop.load(controller, None)
                self._last_status = -1.0  # report at once
            elif m.kind == "start" and m.body.get("trial") == self.trial and self.loop.start_at is None:
                start_wall = float(m.body["start_at"])
                self.loop.start(self.loop.clock() + (start_wall - time.time()))
            elif m.kind == "abort":
                self.loop.abort(str(m.body.get("reason", "aborted")))
                self.plan = None

    def status(self) -> dict[str, Any]:
        loop = self.loop
        now = loop.clock()
        t = now - loop.start_at if loop.start_at is not None else None
        finished = False
        if self.plan is not None and t is not None:
            done = loop.controller is not None and loop.controller.diagnostics.status == "done"
            finished = done or t > self.plan.duration + FINISH_SETTLE_S
        reason = loop.state_reason
        if loop.controller is None:
            state = "idle"
        elif loop.start_at is None:
            state = "loaded"
        else:
            state = "stopped" if reason else "driving"
        return {"trial": self.trial, "state": state, "reason": reason, "t": t, "finished": finished}

    def step(self) -> None:
        self.handle(self.bus.receive(0.0))
        self.loop.step()
        now = self.loop.clock()
        if now - self._last_status >= STATUS_PERIOD:
            self.bus.send_status(self.status())
            self._last_status = now

    def run(self, stop: threading.Event | None = None) -> None:
        """Step at the loop's rate until ``stop`` is set (or Ctrl-C, or an error); the car is stopped on the way
        out (:meth:`OnboardLoop.run`'s safety), and the plan dropped."""
        try:
            self.loop.run(until=stop.is_set if stop is not None else None, step=self.step)
        finally:
            self.loop.abort("node stopped")
            self.loop.step()  # sends the stop for the dropped plan
