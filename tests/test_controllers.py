"""Every controller behind the one interface: built by name, the pushing steering limit, limits of the car."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushr.control.base import Command, Controller, Observation, RobotPlan
from pushr.control.factory import CONTROLLERS, make_controller, parse_controller_list
from pushr.control.reference import Reference
from pushr.util.errors import FieldError
from tests.control_helpers import CAR, closed_loop, plan_from_arcs

NAMES = list(CONTROLLERS)


@pytest.mark.parametrize("name", NAMES)
def test_built_by_name_and_called_like_any_controller(name: str) -> None:
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(1.0, 0.0, "approach"), (1.0, 0.0, "push")])
    controller = make_controller(name, plan)
    assert isinstance(controller, Controller) and controller.name == name
    others = np.array([[1.5, 0.8, -math.pi / 2], [3.0, -1.0, math.pi]])
    command = controller(Observation(0.0, np.array([0.0, 0.02, 0.0]), 0.0, others, np.array([[0.0, -0.3], [0.0, 0.0]])))
    assert math.isfinite(command.v) and math.isfinite(command.steer)
    assert abs(command.v) <= CAR.v_max + 1e-9 and abs(command.steer) <= CAR.steer_max + 1e-9
    assert controller.diagnostics.solve_ms > 0.0 and isinstance(controller.diagnostics.status, str)


class PushRecorder:
    """Wraps a controller; per call, the command and whether the robot was in its push phase by the controller's
    own rule: the plan's phase at that time (trackers), the delivery goal being active (NH-TTC, which ignores time)."""

    def __init__(self, controller: Controller, plan: RobotPlan) -> None:
        self.controller, self.name, self.reference = controller, controller.name, Reference(plan)
        self.diagnostics = controller.diagnostics
        self.calls: list[tuple[Command, bool]] = []

    def __call__(self, obs: Observation) -> Command:
        command = self.controller(obs)
        self.diagnostics = self.controller.diagnostics
        if self.name == "nhttc":
            pushing = self.diagnostics.extra.get("goal_role") == "delivery"
        else:
            pushing = self.reference.phase_at_time(obs.t) == "push"
        self.calls.append((command, pushing))
        return command


@pytest.mark.parametrize("name", NAMES)
def test_no_controller_exceeds_the_pushing_limit(name: str) -> None:
    # A short approach, then a left push arc (radius 2.5 m); started 8 cm off and turned, so correcting wants more.
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(0.6, 0.0, "approach"), (3.0, 0.4, "push")])
    recorder = PushRecorder(make_controller(name, plan), plan)
    closed_loop(recorder, (0.0, -0.08, 0.15), plan.duration + 4.0)
    pushed = [c for c, pushing in recorder.calls if pushing]
    assert len(pushed) > 200
    assert max(abs(c.steer) for c in pushed) <= CAR.steer_push + 1e-9
    assert min(c.v for c in pushed) >= -1e-9  # and never in reverse


def test_unknown_names_are_field_errors() -> None:
    with pytest.raises(FieldError, match="controller"):
        make_controller("mppi", plan_from_arcs((0.0, 0.0, 0.0), [(1.0, 0.0, "approach")]))
    assert parse_controller_list("sampling, gp,sampling") == ["sampling", "gp"]
    with pytest.raises(FieldError, match="^controllers: unknown controller 'nope'"):
        parse_controller_list("sampling,nope")  # the domain's field; the CLI names its flag (test_cli_mpc)
