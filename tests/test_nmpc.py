"""The CasADi nonlinear MPC: model, tracking, steering and speed bounds by phase, soft collision avoidance,
warm starts, diagnostics and fallbacks."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from numpy.typing import NDArray

from pushr.control.base import Command, Controller, Observation
from pushr.control.nmpc import NMPCWeights, NonlinearMPC
from pushr.control.params import NLPSolver
from pushr.control.reference import Reference
from pushr.models.kinematics import step
from pushr.planning.plan import RobotPlan
from tests.control_helpers import (
    CAR,
    Recorder,
    arc_plan,
    closed_loop,
    closed_loop_many,
    cross_track,
    plan_from_arcs,
    straight_plan,
)

SETTLE = 1.0  # s skipped before checking the cross-track error
CENTRE = 0.5 * (CAR.front - CAR.rear_overhang)  # rear axle to body centre, m


def centres(poses: NDArray[np.float64]) -> NDArray[np.float64]:
    return poses[..., :2] + CENTRE * np.stack([np.cos(poses[..., 2]), np.sin(poses[..., 2])], -1)


def test_is_a_controller() -> None:
    mpc = NonlinearMPC(straight_plan(1.0))
    assert isinstance(mpc, Controller)
    assert mpc.name == "nmpc"


def test_arc_model_is_exact_for_straight_and_stopped_inputs() -> None:
    mpc = NonlinearMPC(straight_plan(1.0))
    for u in ((0.4, 0.0), (-0.4, 0.0), (0.0, 0.3), (0.4, -0.314)):
        x = np.array([0.3, -0.2, 2.5])
        got = np.asarray(mpc.model(x, u)).ravel()
        np.testing.assert_allclose(got, step(x, u[0], u[1], mpc.dt, CAR.wheelbase), atol=1e-12)


@pytest.mark.parametrize("integrator", ["arc", "rk4"])
def test_discrete_model_matches_the_exact_car(integrator: str) -> None:
    controller = NonlinearMPC(straight_plan(), integrator=integrator)  # type: ignore[arg-type]
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.uniform([-2, -2, -math.pi], [2, 2, math.pi])
        u = rng.uniform([-CAR.v_max, -CAR.steer_max], [CAR.v_max, CAR.steer_max])
        got = np.asarray(controller.model(x, u)).ravel()
        want = step(x, u[0], u[1], controller.dt, CAR.wheelbase)
        tol = 1e-9 if integrator == "arc" else 1e-6  # exact arc vs RK4 over a 5 cm step
        np.testing.assert_allclose(got[:2], want[:2], atol=tol)
        assert math.remainder(got[2] - want[2], 2 * math.pi) == pytest.approx(0.0, abs=tol)


@pytest.mark.parametrize(
    "plan",
    [straight_plan(4.0), arc_plan(radius=2.0), arc_plan(radius=2.5, phase="push")],
    ids=["straight", "arc", "push-arc"],
)
def test_tracks_from_an_offset(plan: RobotPlan) -> None:
    times, poses, _ = closed_loop(NonlinearMPC(plan), (0.0, 0.05, 0.0), plan.duration + 1.0)
    cte = cross_track(plan, poses)
    assert cte[times > 2.0].max() < 0.02  # m, after settling
    assert np.hypot(*(poses[-1, :2] - plan.poses[-1, :2])) < 0.01


def test_bounds_hold_within_solver_tolerance() -> None:
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(1.0, 0.0, "approach"), (3.0, 1.0 / 2.0, "push")])
    controller = NonlinearMPC(plan)
    seen_push = 0
    rate = 50.0
    pose = np.array([0.0, 0.10, 0.2])
    pending = None
    for k in range(int(plan.duration * rate)):
        t = k / rate
        cmd = controller(Observation(t, pose.copy(), 0.0))
        us = controller.predicted_controls
        assert np.all(np.abs(us[:, 0]) <= CAR.v_max + 1e-6)
        assert np.all(np.abs(us[:, 1]) <= controller.steer_limits + 1e-6)
        assert np.all(us[:, 0] >= controller.v_min - 1e-6)
        if controller.reference.phase_at_time(t) == "push":
            seen_push += 1
            assert abs(cmd.steer) <= CAR.steer_push + 1e-9
            assert cmd.v >= 0.0
            assert np.all(controller.steer_limits <= CAR.steer_push + 1e-12)  # the whole horizon while pushing
        applied = pending or cmd
        pending = cmd
        pose = step(pose, applied.v, applied.steer, 1.0 / rate, CAR.wheelbase)
    assert seen_push > 100


def test_upcoming_push_is_anticipated() -> None:
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(0.8, 0.0, "approach"), (2.0, 0.4, "push")])  # push starts at t = 2 s
    controller = NonlinearMPC(plan)
    controller(Observation(1.5, controller.reference.pose_at(1.5), 0.4))
    limits = controller.steer_limits
    assert limits[0] == pytest.approx(CAR.steer_max)
    assert limits[-1] == pytest.approx(CAR.steer_push)  # 1.5 s ahead lies in the push phase
    assert np.all(controller.v_min[-4:] == 0.0)  # no reverse once pushing


def head_on_min_distance(collision: bool, offset: float = 0.3) -> float:
    a = plan_from_arcs((0.0, 0.0, 0.0), [(4.0, 0.0, "approach")])
    b = plan_from_arcs((4.0, offset, math.pi), [(4.0, 0.0, "approach")], robot="car2")
    robots = [NonlinearMPC(a, collision=collision), NonlinearMPC(b, collision=collision)]
    _, poses, _ = closed_loop_many(robots, [a.poses[0], b.poses[0]], 10.0)
    return float(np.hypot(*(poses[:, 0, :2] - poses[:, 1, :2]).T).min())


@pytest.mark.slow
def test_soft_collision_constraints_keep_robots_apart_head_on() -> None:
    without = head_on_min_distance(False)
    with_col = head_on_min_distance(True)
    assert without == pytest.approx(0.3, abs=0.02)
    assert with_col > without + 0.15


@pytest.mark.parametrize("solver", ["ipopt", "sqp"])
def test_warm_start_needs_fewer_iterations(solver: NLPSolver) -> None:
    plan = arc_plan(radius=2.0)
    controller = NonlinearMPC(plan, solver=solver)
    pose = np.array([0.0, 0.05, 0.0])
    controller(Observation(0.0, pose, 0.0))
    cold = controller.diagnostics.extra["iterations"]
    warm = []
    for k in range(1, 30):
        t = k / 50.0
        controller(Observation(t, controller.predicted_states[0] * 0 + controller.reference.pose_at(t), 0.4))
        warm.append(controller.diagnostics.extra["iterations"])
    assert np.median(warm) < cold
    assert not controller.diagnostics.status.startswith("fallback")


# (Straight lines and approach arcs from an offset are covered by test_tracks_from_an_offset above.)
PLANS = {
    "arc r=2 push": arc_plan(2.0, math.pi / 2, phase="push"),
    "arc r=1.75 push, right turn": plan_from_arcs((0.0, 0.0, 0.0), [(2.5, -1.0 / 1.75, "push")]),
    "reverse straight then arc": plan_from_arcs((0.0, 0.0, 0.0), [(-1.0, 0.0, "approach"), (-1.5, 0.8, "approach")]),
}


@pytest.mark.parametrize("name", list(PLANS))
def test_tracks_the_path_with_actuation_delay(name: str) -> None:
    plan = PLANS[name]
    rec = Recorder(NonlinearMPC(plan))
    times, poses, _ = closed_loop(rec, plan.poses[0], plan.duration + 0.5, delay_steps=1)
    cte = cross_track(plan, poses[times > SETTLE])
    assert cte.max() < 0.02, f"{name}: max cross-track {cte.max():.4f} m"
    assert not any(d.status.startswith("fallback") for d in rec.diags)
    # Close to the plan's timing too: the along-track lag is about the delay's 8 mm.
    ref = Reference(plan)
    lag = [abs(float(ref.s_at(t)) - d.extra["s"]) for t, d in zip(times, rec.diags, strict=True)]
    assert max(lag[int(SETTLE * 50) :]) < 0.05


@pytest.mark.parametrize(
    "plan, offset, converges",
    [
        (straight_plan(3.0, phase="push"), 0.3, True),
        (straight_plan(3.0, phase="push"), -0.3, True),
        (arc_plan(2.0, math.pi / 2, phase="push"), -0.3, True),  # outside the left turn
        # Inside the turn: the push limit (radius 1.69 m) leaves only 0.09 1/m of curvature over the path's 0.5,
        # so regaining the heading after swinging out takes longer than the plan lasts -- only the limit is tested.
        (arc_plan(2.0, math.pi / 2, phase="push"), 0.3, False),
    ],
    ids=["straight+", "straight-", "arc outside", "arc inside"],
)
def test_push_never_exceeds_push_steering_limit_from_off_path(plan: RobotPlan, offset: float, converges: bool) -> None:
    rec = Recorder(NonlinearMPC(plan))
    times, poses, commands = closed_loop(rec, (0.0, offset, 0.0), plan.duration + 1.0)
    steer = np.array([c.steer for c in commands])
    assert np.all(np.abs(steer) <= CAR.steer_push)
    assert np.max(np.abs(steer)) > 0.9 * CAR.steer_push  # the limit is actually reached: the check is not vacuous
    # Every step of every predicted horizon, not only the first control, is held to the push limit.
    assert max(np.abs(u[:, 1]).max() for u in rec.controls) <= CAR.steer_push + 1e-6
    assert all(c.v >= 0.0 for c in commands)
    assert all(not d.extra["fallback"] for d in rec.diags)
    if converges:
        assert cross_track(plan, poses[-1:])[0] < 0.03


def test_bounds_and_anticipated_push_limit_with_reverse_run_in() -> None:
    """Reverse, then approach (wide steering) -> push: every predicted control within its step's bounds."""
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(-0.6, 0.0, "approach"), (1.0, 1.0, "approach"), (1.2, 0.5, "push")])
    mpc = NonlinearMPC(plan)
    rec = Recorder(mpc)
    _, _, commands = closed_loop(rec, (0.05, 0.1, 0.05), plan.duration + 0.5)
    ref = Reference(plan)
    tol = 1e-6
    push_steps = 0
    for obs, u, lim, vmin, cmd in zip(
        rec.observations, rec.controls, rec.steer_limits, rec.v_min, commands, strict=True
    ):
        assert np.all(np.abs(u[:, 0]) <= CAR.v_max + tol)
        assert np.all(np.abs(u[:, 1]) <= lim + tol)
        assert np.all(u[:, 0] >= vmin - tol)
        assert abs(cmd.steer) <= lim[0] and vmin[0] <= cmd.v <= CAR.v_max
        for k in range(mpc.horizon):
            phase = ref.phase_at_time(obs.t + k * mpc.dt)
            assert vmin[k] == (-CAR.v_max if plan.limits[phase].reverse and vmin[0] < 0 else 0.0)
            if phase == "push":  # steps that will be pushing are limited before the push begins
                push_steps += 1
                assert lim[k] <= CAR.steer_push
        if ref.pushing(obs.t):
            assert np.all(lim <= CAR.steer_push)
    assert push_steps > 0
    assert min(c.v for c in commands) < -0.3  # the reverse run-in is driven in reverse


def test_no_reverse_phase_waits_instead_of_backing_up() -> None:
    """Started 0.3 m ahead of a forward push reference, the robot may not reverse: it waits for the plan."""
    plan = straight_plan(2.0, phase="push")
    rec = Recorder(NonlinearMPC(plan))
    times, poses, commands = closed_loop(rec, (0.3, 0.0, 0.0), 3.0)
    assert all(c.v >= 0.0 for c in commands)
    assert min(u[:, 0].min() for u in rec.controls) >= -1e-6
    assert np.max(poses[times < 0.5, 0]) < 0.32  # it (nearly) stands until the reference catches up
    assert poses[-1, 0] > 1.0  # then follows it


def _parked(pose: tuple[float, float, float]) -> Callable[[float], tuple[NDArray[np.float64], NDArray[np.float64]]]:
    def others(t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([pose]), np.zeros((1, 2))

    return others


@pytest.mark.parametrize("lateral, passes", [(0.2, True), (0.0, False)])
def test_collision_avoidance_keeps_distance_to_a_parked_robot(lateral: float, passes: bool) -> None:
    """A robot parked 0.2 m beside the path is passed at d_safe; one right on it is waited behind (deadlock)."""
    plan = straight_plan(4.0)
    parked = (2.5, lateral, math.pi)
    q = centres(np.array(parked))
    closest, final = {}, {}
    for collision in (False, True):
        rec = Recorder(NonlinearMPC(plan, collision=collision, d_safe=0.6))
        _, poses, _ = closed_loop(rec, plan.poses[0], plan.duration + 1.0, others=_parked(parked))
        closest[collision] = float(np.min(np.hypot(*(centres(poses) - q).T)))
        final[collision] = poses[-1]
        assert all(not d.extra["fallback"] for d in rec.diags)
        if collision:
            assert max(d.extra["max_slack"] for d in rec.diags) < 1e-3  # m^2: the soft constraint is not violated
    assert closest[False] < lateral + 0.01  # without avoidance it drives (nearly) through the parked car
    assert closest[True] > 0.58  # with it: d_safe = 0.6 m between body centres, up to the delay and tolerances
    assert np.hypot(*(final[False][:2] - plan.poses[-1, :2])) < 0.02
    if passes:  # swerves around it and returns onto the path
        assert np.hypot(*(final[True][:2] - plan.poses[-1, :2])) < 0.05
    else:  # stops in front of it
        assert final[True][0] < q[0] - 0.58


def test_holds_the_final_pose_after_the_plan() -> None:
    plan = arc_plan(2.0, math.pi / 4)
    rec = Recorder(NonlinearMPC(plan))
    times, poses, commands = closed_loop(rec, plan.poses[0], plan.duration + 2.0)
    late = [c for t, c in zip(times, commands, strict=True) if t > plan.duration + 1.0]
    assert max(abs(c.v) for c in late) < 0.01
    assert np.hypot(*(poses[-1, :2] - plan.poses[-1, :2])) < 0.02
    assert abs(math.remainder(poses[-1, 2] - plan.poses[-1, 2], 2 * math.pi)) < 0.03


def test_diagnostics_are_filled_after_warm_calls() -> None:
    plan = straight_plan(2.0)
    mpc = NonlinearMPC(plan)
    others, vel = (
        np.array([[1.0, 0.7, 0.0], [3.0, -1.0, 1.0], [-1.0, 0.0, 0.0]]),
        np.array([[0.1, 0.0], [0, 0], [0, 0]]),
    )
    for k in range(3):
        mpc(Observation(0.02 * k, np.array([0.0, 0.0, 0.0]), 0.0, others, vel))
    d = mpc.diagnostics
    assert d.solve_ms > 0.0
    assert d.status == "Solve_Succeeded"  # the default solver's (sqpmethod's) word for converged
    assert set(d.cost_terms) == {"tracking", "input", "rate", "slack"}
    assert all(math.isfinite(v) for v in d.cost_terms.values())
    assert isinstance(d.extra["iterations"], int) and d.extra["iterations"] >= 0
    assert d.extra["max_slack"] >= 0.0 and d.extra["neighbours"] == 3
    assert d.extra["warm_start"] is True and d.extra["fallback"] is False


def test_solver_failure_falls_back_and_never_raises() -> None:
    plan = straight_plan(2.0)
    mpc = NonlinearMPC(plan, max_iter=1)
    # One IPOPT iteration from a start 0.5 m off the path leaves an infeasible iterate: fall back to a stop.
    cmd = mpc(Observation(0.0, np.array([0.0, 0.5, 0.8]), 0.0))
    assert mpc.diagnostics.status.startswith("fallback")
    assert cmd == Command(0.0, 0.0)
    mpc = NonlinearMPC(plan)
    good = mpc(Observation(0.0, np.zeros(3), 0.0))
    bad = mpc(Observation(0.02, np.array([np.nan, 0.0, 0.0]), 0.0))
    assert mpc.diagnostics.status.startswith("fallback: non-finite pose")
    assert bad == good  # the previous solution's control for t = 0.02 (same interval of the horizon)
    mismatched = Observation(0.04, np.zeros(3), 0.0, np.zeros((2, 3)) + [[1.0, 0.0, 0.0]], np.zeros((1, 2)))
    assert math.isfinite(mpc(mismatched).v)  # velocities missing for some neighbours: treated as parked


def test_weights_are_used() -> None:
    plan = arc_plan(2.0, math.pi / 2)
    stiff = NonlinearMPC(plan, weights=NMPCWeights(rate_steer=1e3))
    free = NonlinearMPC(plan)
    obs = Observation(1.0, np.array([0.4, 0.15, 0.2]), 0.4)
    a, b = stiff(obs), free(obs)
    assert abs(a.steer) < abs(b.steer)  # a heavy steering-rate penalty keeps the first steer near the previous (0)


@pytest.mark.parametrize("name", ["nmpc", "ltv"])
def test_a_late_robot_finishes_its_push_before_backing_off(name: str) -> None:
    """The plan pushes 1.2 m, then backs off 0.6 m.  A robot held for 1 s is late: when the plan's timing has
    reached the backoff it is still pushing, may not reverse yet, and must not stop short of the push's end
    (the reference waits there: pushr.control.horizon.forward_stretch_end), then backs off (S3.c's car1 stopped
    5 cm short of a push's end for good, its block 21 cm from the goal)."""
    from experiments.studies.synthetic import plan_from_arcs
    from pushr.control.factory import make_controller
    from pushr.control.horizon import forward_stretch_end, horizon_reference

    plan = plan_from_arcs((0.0, 0.0, 0.0), [(1.2, 0.0, "push"), (-0.6, 0.0, "backoff")])
    ref = Reference(plan)
    assert forward_stretch_end(ref, 0.5) == pytest.approx(1.2, abs=1e-9)
    assert forward_stretch_end(ref, 1.5) is None  # in the backoff: reversing is allowed
    late = horizon_reference(ref, 3.6, 10, 0.1, s_now=1.0)[0]  # by the clock it backs off; the robot is at 1.0 m
    assert np.allclose(late[:, 0], 1.2, atol=1e-9)
    assert horizon_reference(ref, 3.6, 10, 0.1)[0][-1, 0] < 1.1  # the clock's reference backs away
    controller = make_controller(name, plan)
    pose, xs = np.zeros(3), []
    for k in range(int(9.0 * 50)):
        t = k / 50
        cmd = controller(Observation(t, pose, 0.0, np.zeros((0, 3)), np.zeros((0, 2))))
        if t >= 1.0:  # held for the first second
            pose = step(pose, cmd.v, cmd.steer, 0.02, 0.29)
        xs.append(pose[0])
    # It finishes the push (within 5 cm: the backoff runs back along the same line, and the projection takes the
    # robot for backing off from there) and then backs off; with the clock's reference it stopped at 0.78 m.
    assert max(xs) > 1.14
    assert pose[0] < max(xs) - 0.1
