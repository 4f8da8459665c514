"""Controller warm-up (pushr.control.base.warm_up): compiled before the clock starts, the same trajectories as
without it, and its time kept out of the per-call solve times (executor, ``mpc compare``, ``mpc bench``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments.studies.synthetic import plan_from_arcs
from experiments.studies.tracking_trial import run_controller
from pushr.control.base import Command, Diagnostics, Observation, start_observation, warm_up
from pushr.control.factory import CONTROLLERS, make_controller
from pushr.planning.plan import RobotPlan
from pushr.sim.executor import execute
from pushr.sim.plant import KinematicPlant

ROOT = Path(__file__).resolve().parents[1]
WARMED = ["sampling", "gp", "nmpc", "pushing-nmpc", "nhttc", "ltv"]  # every controller (ltv-cvxpy is ltv's twin)


def two_robot_plans() -> list[RobotPlan]:
    """Two robots driving towards each other on parallel lanes 0.7 m apart (the collision terms are active)."""
    return [
        plan_from_arcs((0.0, 0.0, 0.0), [(0.8, 0.0, "approach"), (0.8, 0.0, "push")], robot="car1"),
        plan_from_arcs((2.0, 0.7, np.pi), [(0.8, 0.0, "approach"), (0.8, 0.0, "push")], robot="car2"),
    ]


@pytest.mark.parametrize("name", WARMED)
def test_warm_up_leaves_the_controllers_trajectory_unchanged(name: str) -> None:
    plans = two_robot_plans()
    logs = []
    for warm in (False, True):
        controllers = [make_controller(name, p) for p in plans]
        plant = KinematicPlant(np.array([p.poses[0] for p in plans]), plans[0].car, 0.02, 1, None, seed=7)
        logs.append(execute(["car1", "car2"], controllers, plant, 2.0, warm=warm))
    cold, warm_log = logs
    assert hasattr(make_controller(name, plans[0]), "warm_up")
    # bit for bit: the warm-up changed nothing of the controllers' state nor the plant's noise stream
    assert np.array_equal(cold.commands, warm_log.commands)
    assert np.array_equal(cold.poses, warm_log.poses)
    assert cold.warmup_ms.tolist() == [0.0, 0.0] and np.all(warm_log.warmup_ms > 0.0)
    assert np.abs(warm_log.commands[:, :, 0]).max() > 0.1  # and they drove


class SlowFirstCall:
    """A controller whose first call "compiles" (it reports 1000 ms) unless warmed up; then 1 ms per call."""

    name = "slow-first"

    def __init__(self, plan: RobotPlan) -> None:
        self.compiled = False
        self.warmed_with: list[Observation] = []
        self.calls = 0
        self.diagnostics = Diagnostics()

    def warm_up(self, obs: Observation) -> None:
        assert self.calls == 0, "warm-up after the first call"
        self.warmed_with.append(obs)
        self.compiled = True

    def __call__(self, obs: Observation) -> Command:
        self.calls += 1
        self.diagnostics = Diagnostics(solve_ms=1.0 if self.compiled else 1000.0)
        self.compiled = True
        return Command(0.1, 0.0)


def test_the_executor_warms_up_before_the_first_period_and_keeps_it_out_of_solve_ms() -> None:
    plans = two_robot_plans()
    controllers = [SlowFirstCall(p) for p in plans]
    plant = KinematicPlant(np.array([p.poses[0] for p in plans]), plans[0].car, 0.02, 1, None, seed=0)
    log = execute(["car1", "car2"], controllers, plant, 0.2)
    assert log.solve_ms.max() == 1.0  # no call paid the compile
    assert log.warmup_ms.shape == (2,)
    for i, c in enumerate(controllers):
        (obs,) = c.warmed_with  # once, at t = 0 at its true start, standing, the other robot standing too
        assert obs.t == 0.0 and obs.speed == 0.0
        np.testing.assert_array_equal(obs.pose, plans[i].poses[0])
        np.testing.assert_array_equal(obs.others, [plans[1 - i].poses[0]])
        np.testing.assert_array_equal(obs.others_velocity, np.zeros((1, 2)))


def test_mpc_compare_rows_report_warm_up_apart(monkeypatch: pytest.MonkeyPatch) -> None:
    from pushr.control.factory import ControllerSpec
    from pushr.control.params import SamplingOptions
    from pushr.models.scenario_io import load_scenario
    from pushr.planning.pipeline import plan_document

    spec = ControllerSpec("slow-first", lambda plan, options, weights: SlowFirstCall(plan), SamplingOptions)
    monkeypatch.setitem(CONTROLLERS, "slow-first", spec)
    result = run_controller(plan_document(load_scenario("S2.a")), "slow-first", seed=0, settle_s=0.0)
    row = result.row("sha")
    assert row["solve_ms_max"] == 1.0 and row["solve_ms_median"] == 1.0
    assert row["warmup_ms"] >= 0.0 and "warmup_ms" in row


def test_warm_up_calls_the_hook_and_a_controller_without_one_is_left_alone() -> None:
    class Plain:
        name = "plain"
        diagnostics = Diagnostics()

        def __call__(self, obs: Observation) -> Command:
            raise AssertionError("warm-up must not call a controller without a hook")

    plan = plan_from_arcs((0.0, 0.0, 0.0), [(1.0, 0.0, "approach")])
    assert warm_up(Plain(), start_observation(plan)) >= 0.0
    recorder = SlowFirstCall(plan)
    warm_up(recorder, start_observation(plan))
    assert recorder.compiled and recorder.calls == 0


def test_after_warm_up_a_trial_compiles_nothing_more() -> None:
    """In a fresh process (nothing compiled yet): the warm-up on the start observation compiles every kernel
    signature a closed-loop run then uses -- no call of the run compiles (numba's dispatchers' signatures)."""
    script = """
import json
import numpy as np
from pushr.control import horizon_kernel, ltv_kernel, nhttc_kernel, projection_kernel, sampling_kernel
from pushr.control.base import start_observation, warm_up
from pushr.control.factory import make_controller
from pushr.sim.executor import execute
from pushr.sim.plant import KinematicPlant
from tests.test_warm_up import two_robot_plans

kernels = [sampling_kernel.sequence_costs, projection_kernel.project_points, nhttc_kernel.evaluate_candidates,
           horizon_kernel.step_bounds, ltv_kernel.linearize, ltv_kernel.half_planes, ltv_kernel.assemble,
           ltv_kernel.shifted_warm_start, ltv_kernel.project_controls, ltv_kernel.cost_terms]
out = {}
for name in ("ltv", "sampling", "nhttc"):
    plans = two_robot_plans()
    controllers = [make_controller(name, p) for p in plans]
    for i, (c, p) in enumerate(zip(controllers, plans)):
        warm_up(c, start_observation(p, [plans[1 - i].poses[0]]))
    after_warm_up = [len(k.signatures) for k in kernels]
    plant = KinematicPlant(np.array([p.poses[0] for p in plans]), plans[0].car, 0.02, 1, None, seed=1)
    execute(["car1", "car2"], controllers, plant, 1.0, warm=False)
    out[name] = [after_warm_up, [len(k.signatures) for k in kernels]]
print(json.dumps(out))
"""
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=300, check=True
    )
    out = json.loads(done.stdout)
    for name, (warmed, after_run) in out.items():
        assert warmed == after_run, name
    # each compiled its kernels in the warm-up (the LTV MPC its path projection's and its own)
    assert out["sampling"][0][0] >= 1 and out["nhttc"][0][2] >= 1 and min(out["ltv"][0][1:2] + out["ltv"][0][3:]) >= 1
