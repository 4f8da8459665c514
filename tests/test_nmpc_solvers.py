"""The NMPCs' fast NLP solvers (``solver="sqp"`` and ``"sqp-rti"``) against the IPOPT reference, and the
never-active rows that keep an active-set QP's working set regular."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np
import pytest

from pushr.control.base import Command, Diagnostics, Observation
from pushr.control.nmpc import RTI_MAX_VIOLATION, SOLVERS, NonlinearMPC
from pushr.control.params import NLPSolver
from pushr.control.pushing_nmpc import PushingNMPC
from tests.control_helpers import CAR, arc_plan, closed_loop, cross_track, plan_from_arcs

FALLBACK = "fallback"


class Shadowed:
    """Drives the loop with ``leader``'s commands and asks ``follower`` (another solver) the same observations:
    the command differences per call, and the follower's statuses."""

    def __init__(self, leader: NonlinearMPC, follower: NonlinearMPC) -> None:
        self.leader, self.follower = leader, follower
        self.name = leader.name
        self.dv: list[float] = []
        self.dsteer: list[float] = []
        self.statuses: list[str] = []

    def __call__(self, obs: Observation) -> Command:
        cmd = self.leader(obs)
        other = self.follower(replace(obs, pose=np.array(obs.pose, dtype=float)))  # a controller may write into it
        self.diagnostics = self.leader.diagnostics
        self.dv.append(abs(cmd.v - other.v))
        self.dsteer.append(abs(cmd.steer - other.steer))
        self.statuses.append(self.follower.diagnostics.status)
        return cmd


def neighbour(t: float) -> tuple[np.ndarray, np.ndarray]:
    """A robot parked 1 m to the left of the path's start, so one collision slot is used and two are not."""
    return np.array([[1.5, 1.0, 0.0]]), np.zeros((1, 2))


PUSH_ARC = plan_from_arcs((0.0, 0.0, 0.0), [(0.8, 0.0, "approach"), (2.5, 1.0 / 2.0, "push")])


@pytest.mark.parametrize(
    "solver, dv_max, dsteer_max",
    [
        ("sqp", 1e-3, 1e-3),  # converged to the same optimum: the tolerances of the two solvers'
        ("sqp-rti", 0.05, 0.02),  # one QP per call: it lags the optimum while the reference changes
    ],
)
def test_a_fast_solver_commands_what_ipopt_commands(solver: NLPSolver, dv_max: float, dsteer_max: float) -> None:
    shadow = Shadowed(NonlinearMPC(PUSH_ARC), NonlinearMPC(PUSH_ARC, solver=solver))
    closed_loop(shadow, (0.0, 0.05, 0.0), 4.0, others=neighbour)  # the approach, into the push arc
    assert not any(s.startswith(FALLBACK) for s in shadow.statuses), set(shadow.statuses)
    dv, dsteer = np.array(shadow.dv[5:]), np.array(shadow.dsteer[5:])  # after the first calls' start-up
    assert np.median(dv) < dv_max / 10 and dv.max() < dv_max, (np.median(dv), dv.max())
    assert np.median(dsteer) < dsteer_max / 10 and dsteer.max() < dsteer_max, (np.median(dsteer), dsteer.max())


@pytest.mark.parametrize("solver", ["sqp", "sqp-rti"])
def test_a_fast_solver_tracks_with_delay_and_keeps_the_push_limit(solver: NLPSolver) -> None:
    controller = NonlinearMPC(PUSH_ARC, solver=solver)
    times, poses, commands = closed_loop(controller, (0.0, 0.05, 0.0), PUSH_ARC.duration + 0.5, delay_steps=1)
    assert cross_track(PUSH_ARC, poses[times > 2.0]).max() < 0.02  # m, as IPOPT's (tests/test_nmpc.py)
    pushing = [controller.reference.phase_at_time(t) == "push" for t in times]
    assert all(
        abs(c.steer) <= CAR.steer_push + 1e-9 and c.v >= 0.0 for c, p in zip(commands, pushing, strict=True) if p
    )


def test_the_pushing_nmpc_with_sqp_stays_in_the_motion_cone_beyond_the_clip() -> None:
    radius = 1.68  # tighter than the 0.17 rad clip (R 1.689 m), inside the stable set at mu 0.25 (1.64 m)
    car = replace(CAR, steer_push=math.atan(CAR.wheelbase / 1.64))
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(0.4, 0.0, "push"), (1.2, 1.0 / radius, "push")], car=car)
    controller = PushingNMPC(plan, mu=0.25, solver="sqp")
    _, poses, commands = closed_loop(controller, (0.0, 0.0, 0.0), 5.0)
    steer = np.array([abs(c.steer) for c in commands])
    limit = math.atan(CAR.wheelbase * 0.25 / controller.block_distance)  # R_min = D / mu for a centred block
    assert steer.max() > 0.1705  # it turned tighter than the clip where the plan needed it ...
    assert steer.max() <= limit + 1e-4  # ... and never beyond the stable set
    assert math.hypot(*(poses[-1, :2] - plan.poses[-1, :2])) < 0.05


def test_unused_collision_slots_do_not_change_the_solution() -> None:
    """Without neighbours every slot's row is 1 + S >= 0: the solution is the collision-free problem's."""
    plan = arc_plan(radius=2.0)
    obs = Observation(0.0, np.array([0.0, 0.05, 0.0]), 0.0)
    for solver in SOLVERS:
        with_slots = NonlinearMPC(plan, solver=solver)
        without = NonlinearMPC(plan, solver=solver, collision=False)
        with_slots(copy.deepcopy(obs))
        without(copy.deepcopy(obs))
        # 1e-5: IPOPT's barrier stops about 1e-6 short of the active speed bound, the SQPs on it
        np.testing.assert_allclose(with_slots.predicted_controls, without.predicted_controls, atol=1e-5)
        assert with_slots.diagnostics.extra["max_slack"] == 0.0


def test_rti_takes_one_qp_per_warm_call_and_accepts_its_iterate() -> None:
    controller = NonlinearMPC(PUSH_ARC, solver="sqp-rti")
    closed_loop(controller, (0.0, 0.05, 0.0), 0.1)  # a cold start, then warm calls
    extra = controller.diagnostics.extra
    assert extra["warm_start"] and extra["iterations"] == 1 and extra["nlp_solver"] == "sqp-rti"
    assert extra["violation"] < RTI_MAX_VIOLATION and not extra["fallback"]


def test_an_unknown_solver_is_refused() -> None:
    with pytest.raises(ValueError, match="solver must be one of ipopt, sqp, sqp-rti"):
        NonlinearMPC(arc_plan(), solver="fatrop")  # type: ignore[arg-type]


def test_a_tracking_trial_builds_its_controller_with_the_configs_options(monkeypatch: pytest.MonkeyPatch) -> None:
    """`pushr mpc compare --solver` reaches the controllers (a tracking trial once built them with defaults)."""
    from experiments.config import Overrides, TrialSpec
    from experiments.studies import tracking_trial

    built: list[tuple[object, object]] = []

    class Standing:
        name = "standing"
        diagnostics = Diagnostics()

        def __call__(self, obs: Observation) -> Command:
            return Command(0.0, 0.0)

    def recording(name: str, plan: object, weights: object = None, options: object = None) -> Standing:
        built.append((weights, options))
        return Standing()

    monkeypatch.setattr(tracking_trial, "make_controller", recording)
    options = {"solver": "sqp"}
    overrides = Overrides(controller="nmpc", controller_options=options, settle_s=0.0, recovery=False)
    spec = TrialSpec("hash", "S2.a", "tracking", "kinematic", 0, overrides, study="tracking")
    row = tracking_trial.run_spec(spec, {}, "host")
    assert built and all(o == options for _, o in built) and row["success"]
