"""Errors surface: a controller's programming error fails its trial as ``controller_error`` with the message (in
simulation and in the fake lab); a solver's failure is a counted fallback, never a hidden exception."""

from __future__ import annotations

import re
from collections.abc import Iterator

import numpy as np
import pytest

from pushr.control.base import Command, Diagnostics, Observation
from pushr.control.factory import CONTROLLERS, ControllerSpec, make_controller, register, unregister
from pushr.control.nmpc import NonlinearMPC
from pushr.control.params import SamplingOptions
from pushr.metrics.trial import FAILURE_REASONS
from pushr.models.scenario_io import load_scenario
from pushr.planning.plan import RobotPlan
from pushr.sim.executor import execute
from pushr.sim.plant import KinematicPlant, PlantNoise
from pushr.trial.run import TrialConfig, run_trial
from pushr.trial.systems import get_system

from .control_helpers import straight_plan

BROKEN = "broken-on-purpose"


class Broken:
    """A controller with a bug: every call raises a TypeError."""

    name = BROKEN

    def __init__(self, plan: RobotPlan) -> None:
        self.plan = plan
        self.diagnostics = Diagnostics()

    def __call__(self, obs: Observation) -> Command:
        raise TypeError("broken on purpose")


@pytest.fixture
def broken() -> Iterator[str]:
    register(ControllerSpec(BROKEN, lambda plan, options, weights: Broken(plan), SamplingOptions))
    try:
        yield BROKEN
    finally:
        unregister(BROKEN)


def test_the_registry_takes_a_new_controller(broken: str) -> None:
    plan = straight_plan(1.0)
    assert isinstance(make_controller(broken, plan), Broken)
    with pytest.raises(ValueError, match="registered already"):
        register(CONTROLLERS[broken])
    assert get_system("gp", broken).controller == broken  # it needs a plan: a planning system takes it


def test_a_broken_controller_ends_its_simulated_trial_as_controller_error(broken: str) -> None:
    result = run_trial(load_scenario("S2.a"), get_system("gp", broken), TrialConfig(seed=0))
    assert (result.success, result.failure_reason) == (False, "controller_error")
    assert "controller_error" in FAILURE_REASONS
    assert result.failure_detail == "car1: TypeError: broken on purpose"  # the first robot called, at t = 0
    assert result.log is not None and result.log.end_reason == "controller_error" and len(result.log.times) == 0
    assert result.summary()["failure_detail"] == "car1: TypeError: broken on purpose"


def test_a_type_error_in_the_nmpc_set_up_is_not_swallowed() -> None:
    class BadSetUp(NonlinearMPC):
        def _limits(self, t: float, s_now: float) -> tuple[np.ndarray, np.ndarray]:
            raise TypeError("a bug in the problem set-up")

    plan = straight_plan(2.0)
    with pytest.raises(TypeError, match="a bug in the problem set-up"):
        BadSetUp(plan)(Observation(0.0, np.zeros(3), 0.0))
    plant = KinematicPlant(np.zeros((1, 3)), plan.car, 0.02, 1, PlantNoise.none(), seed=0)
    log = execute(["car1"], [BadSetUp(plan)], plant, 0.2, warm=False)
    assert (log.end_reason, log.end_detail) == ("controller_error", "car1: TypeError: a bug in the problem set-up")
    assert len(log.times) == 0 and log.end_time == 0.0


def test_a_solver_failure_is_a_counted_fallback() -> None:
    plan = straight_plan(2.0)
    # One IPOPT iteration from a start 0.5 m off the path leaves an infeasible iterate: every call falls back.
    start = np.array([[0.0, 0.5, 0.8]])
    plant = KinematicPlant(start, plan.car, 0.02, 1, PlantNoise.none(), seed=0)
    log = execute(["car1"], [NonlinearMPC(plan, max_iter=1)], plant, 0.1, warm=False)
    assert log.end_reason == "time limit"  # a fallback is no error: the run goes on (standing still)
    fallbacks = {status: n for status, n in log.statuses[0].items() if status.startswith("fallback: ")}
    assert sum(fallbacks.values()) == int(log.fallbacks[0]) == 5
    assert np.allclose(log.commands, 0.0)  # nothing usable yet: a stop
    good = execute(["car1"], [NonlinearMPC(plan)], KinematicPlant(np.zeros((1, 3)), plan.car, 0.02), 0.1)
    assert int(good.fallbacks[0]) == 0 and not any(s.startswith("fallback") for s in good.statuses[0])


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")  # the node ends by re-raising
def test_a_broken_controller_ends_its_lab_trial_as_controller_error(broken: str) -> None:
    from hardware_io.lab import FakeLab, LabCoordinator
    from hardware_io.messages import CoordinatorBus

    scenario = load_scenario("S2.a")
    secret = b"a test secret for the fake lab"
    bus = CoordinatorBus(secret)
    try:
        with FakeLab(scenario, secret, bus) as lab:
            system = get_system("pushr", broken)
            coordinator = LabCoordinator(scenario, system, ["car1", "car2"], lab.mocap(), bus, "fake-lab")
            row = coordinator.run_trial(0, "h").row
        assert (row["success"], row["failure_reason"]) == (False, "controller_error")
        # both robots' controllers raise and each node reports its own: the trial ends on the first report(s) in
        parts = row["failure_detail"].split("; ")
        assert parts and all(re.fullmatch(r"car[12]: TypeError: broken on purpose", part) for part in parts), parts
        assert lab.final_commands == {"car1": pytest.approx((0.0, 0.0)), "car2": pytest.approx((0.0, 0.0))}
    finally:
        bus.close()


def test_an_ipopt_exception_inside_the_solve_is_a_fallback_with_its_message() -> None:
    class Raises:
        """Stands in for IPOPT failing inside the solve (CasADi raises RuntimeError from the solver call)."""

        def __call__(self, **args: object) -> object:
            raise RuntimeError("Error in Function::call for 'nmpc_cold' [IpoptInterface]")

    mpc = NonlinearMPC(straight_plan(2.0))
    mpc._solver_cold = Raises()  # type: ignore[assignment]
    cmd = mpc(Observation(0.0, np.zeros(3), 0.0))
    assert cmd == Command(0.0, 0.0) and mpc.diagnostics.extra["fallback"] is True
    assert mpc.diagnostics.status == "fallback: RuntimeError: Error in Function::call for 'nmpc_cold' [IpoptInterface]"
