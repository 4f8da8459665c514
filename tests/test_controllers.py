"""Every controller behind the one interface: built by name, the pushing steering limit, limits of the car."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushr.control.base import Command, Controller, Observation
from pushr.control.factory import CONTROLLERS, make_controller, parse_controller_list
from pushr.control.reference import Reference
from pushr.planning.plan import RobotPlan
from pushr.util.errors import FieldError
from tests.control_helpers import CAR, LIMITS, closed_loop, plan_from_arcs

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


def test_options_are_read_from_each_controllers_params_dataclass() -> None:
    from pushr.control.factory import CONTROLLERS as SPECS
    from pushr.control.factory import check_options, option_names

    plan = plan_from_arcs((0.0, 0.0, 0.0), [(1.0, 0.0, "approach")])
    assert option_names(SPECS["sampling"].params) == ["push_steer"]
    assert {"collision", "d_safe", "weights.position", "weights.slack_quadratic"} <= set(
        option_names(SPECS["ltv"].params)
    )
    ltv = make_controller("ltv", plan, None, {"weights.position": 30, "d_safe": "0.5"})
    assert ltv.weights.position == 30.0 and ltv.weights.heading == 1.0 and ltv.d_safe == 0.5  # type: ignore[attr-defined]
    nhttc = make_controller("nhttc", plan, None, {"max_ttc": 2.0, "avoid_blocks": False, "max_iterations": 4.0})
    assert (nhttc.params.max_ttc, nhttc.params.avoid_blocks, nhttc.params.max_iterations) == (2.0, False, 4)  # type: ignore[attr-defined]
    for name, options, message in [
        ("ltv", {"weights.position": -1.0}, "options.weights.position: must be >= 0, got -1.0"),
        ("ltv", {"weights.nope": 1.0}, "options.weights.nope: 'weights.nope' is not an option of controller 'ltv'"),
        ("nhttc", {"max_ttc": 0.0}, "options.max_ttc: NHTTCParams.max_ttc must be > 0, got 0.0"),
        ("nhttc", {"grid_steers": 2.5}, "options.grid_steers: must be a whole number, got 2.5"),
        ("nmpc", {"d_safe": float("inf")}, "options.d_safe: must be > 0 m, got inf"),
        ("sampling", {"push_steer": 2.0}, "options.push_steer: must be in (0, 0.314] rad, got 2.0"),
    ]:
        with pytest.raises(FieldError) as info:
            make_controller(name, plan, None, options)
        assert str(info.value).startswith(message), str(info.value)
    check_options("sampling", {"push_steer": 2.0})  # the car's bound needs the plan: checked when built
    with pytest.raises(FieldError, match="^--option: 'mu' is not an option of controller 'sampling'"):
        check_options("sampling", {"mu": 0.3}, "--option")


def _reverse_first(back: float) -> RobotPlan:
    """Back straight ``back`` m from the origin, then forward 0.4 m, then wait: a plan's cusp ``back`` m in."""
    x = [0.0, -back, 0.2 - back, 0.4 - back, 0.4 - back]
    return RobotPlan(
        "car1",
        np.arange(5) * 0.5,
        np.array([[xi, 0.0, 0.0] for xi in x]),
        ("approach", "approach", "approach", "wait", "wait"),
        (None,) * 5,
        LIMITS,
        CAR,
    )


@pytest.mark.parametrize(("back", "stretch", "direction"), [(0.03, 1, 1), (0.049, 1, 1), (0.1, 0, -1)])
def test_a_stretch_shorter_than_5_cm_is_not_driven(back: float, stretch: int, direction: int) -> None:
    """A 3 cm (and a 4.9 cm) reverse before the cusp counts as reached from its start: the stretch after it is the
    reference and the sampling MPC drives forward at once, with a robot 0.45 m behind it (inside its 0.6 m
    collision distance).  A 10 cm one is driven, backwards."""
    plan = _reverse_first(back)
    reference = Reference(plan)
    assert reference.stretch_of(0.0) == stretch
    s, _ = reference.project(np.array([0.0, 0.0]), 0.0, back=0.5, ahead=1.0)
    assert reference.direction_at_s(float(s)) == direction
    controller = make_controller("sampling", plan, None, None)
    behind = np.array([[-0.45, 0.0, 0.0]])
    command = controller(Observation(0.0, np.zeros(3), 0.0, behind, np.zeros((1, 2))))
    assert np.sign(command.v) == direction
