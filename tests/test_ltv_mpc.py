"""The OSQP LTV-MPC and its cvxpy twin: model and Jacobians, tracking, bounds, collision avoidance, equivalence,
diagnostics and fallbacks."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest
from numpy.typing import NDArray

from pushr.control.base import Command, Controller, Diagnostics, Observation
from pushr.control.ltv_mpc import LTVMPC, CvxpyLTVMPC, arc_jacobians, arc_rollout
from pushr.models.kinematics import rollout, step
from pushr.models.pose import wrap_angle
from pushr.planning.plan import RobotPlan
from tests.control_helpers import CAR, Recorder, arc_plan, closed_loop, cross_track, plan_from_arcs, straight_plan

SETTLE = 2.0  # s skipped before checking the cross-track error
CENTRE = 0.5 * (CAR.front - CAR.rear_overhang)  # rear axle to body centre, m
TIGHT = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 100000}  # OSQP settings for the equivalence checks
CLASSES = {"ltv": LTVMPC, "ltv-cvxpy": CvxpyLTVMPC}

PLANS = {
    "straight": lambda: straight_plan(2.0, hold=2),
    "arc": lambda: arc_plan(radius=2.0, angle=math.pi / 3, hold=2),
    "push-arc": lambda: arc_plan(radius=2.5, angle=math.pi / 4, phase="push", hold=2),
    # An approach, then a push: the per-step steering limit changes inside the horizon.
    "approach-push": lambda: plan_from_arcs((0.0, 0.0, 0.0), [(1.0, 0.5, "approach"), (1.2, 1 / 2.5, "push")]),
}


@dataclass(frozen=True)
class Run:
    plan: RobotPlan
    times: NDArray[np.float64]
    poses: NDArray[np.float64]
    commands: list[Command]
    rec: Recorder


@cache
def tracking_run(cls_name: str, plan_name: str) -> Run:
    """One closed-loop run (50 Hz, one-step delay) from a 5 cm lateral offset; cached across tests."""
    plan = PLANS[plan_name]()
    rec = Recorder(CLASSES[cls_name](plan))
    times, poses, commands = closed_loop(rec, (0.0, 0.05, 0.0), plan.duration)
    return Run(plan, times, poses, commands, rec)


def centres(poses: NDArray[np.float64]) -> NDArray[np.float64]:
    return poses[..., :2] + CENTRE * np.stack([np.cos(poses[..., 2]), np.sin(poses[..., 2])], -1)


# ---- construction, model ---------------------------------------------------------------------------------------


def test_model_and_jacobians() -> None:
    """The linearized model is the exact arc step (to 1e-12) and its Jacobians match central differences (1e-7)."""
    rng = np.random.default_rng(0)
    n, dt, L = 40, 0.125, CAR.wheelbase
    x = np.column_stack([rng.normal(size=(n, 2)), rng.uniform(-math.pi, math.pi, n)])
    u = np.column_stack([rng.uniform(-CAR.v_max, CAR.v_max, n), rng.uniform(-CAR.steer_max, CAR.steer_max, n)])
    u[:3] = [[0.0, 0.2], [0.3, 0.0], [0.3, 1e-7]]  # standing, straight, nearly straight
    f, a02, a12, B = arc_jacobians(x, u, dt, L)
    exact = step(x, u[:, 0], u[:, 1], dt, L)
    assert np.abs(f[:, :2] - exact[:, :2]).max() < 1e-12
    assert np.abs(wrap_angle(f[:, 2] - exact[:, 2])).max() < 1e-12
    eps = 1e-6
    for j in range(2):
        du = np.zeros(2)
        du[j] = eps
        fd = (arc_jacobians(x, u + du, dt, L)[0] - arc_jacobians(x, u - du, dt, L)[0]) / (2 * eps)
        assert np.abs(fd - B[:, :, j]).max() < 1e-7
    dx = np.array([0.0, 0.0, eps])
    fd = (arc_jacobians(x + dx, u, dt, L)[0] - arc_jacobians(x - dx, u, dt, L)[0]) / (2 * eps)
    assert np.abs(fd[:, 0] - a02).max() < 1e-7
    assert np.abs(fd[:, 1] - a12).max() < 1e-7
    assert np.abs(fd[:, 2] - 1.0).max() < 1e-7
    # The unwrapped rollout is pushr.models.kinematics.rollout (up to the yaw wrap).
    states = arc_rollout(x[0], u[:12], dt, L)
    ref = rollout(x[0], u[:12], dt, L)
    assert np.abs(states[:, :2] - ref[:, :2]).max() < 1e-12
    assert np.abs(wrap_angle(states[:, 2] - ref[:, 2])).max() < 1e-12


# ---- tracking and bounds ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("plan_name", ["straight", "arc", "push-arc"])
@pytest.mark.parametrize("cls_name", list(CLASSES))
def test_tracks_from_lateral_offset(cls_name: str, plan_name: str) -> None:
    """From a 5 cm offset: cross-track error < 2 cm after 2 s, final position within 2 cm of the plan's end."""
    run = tracking_run(cls_name, plan_name)
    cte = cross_track(run.plan, run.poses)
    assert cte[run.times > SETTLE].max() < 0.02
    assert float(np.hypot(*(run.poses[-1, :2] - run.plan.poses[-1, :2]))) < 0.02
    assert all(not d.extra["fallback"] for d in run.rec.diags)


@pytest.mark.parametrize("cls_name", list(CLASSES))
def test_push_phase_steering_and_no_reverse(cls_name: str) -> None:
    """While pushing, no command and no predicted control steers beyond steer_push or reverses."""
    run = tracking_run(cls_name, "push-arc")
    steer = np.array([c.steer for c in run.commands])
    v = np.array([c.v for c in run.commands])
    pushing = np.array([run.rec.mpc.reference.pushing(o.t) for o in run.rec.observations])
    assert pushing.sum() > 100
    assert np.abs(steer[pushing]).max() <= CAR.steer_push + 1e-9
    assert v[pushing].min() >= 0.0
    predicted = np.array(run.rec.controls)[pushing]
    assert np.abs(predicted[..., 1]).max() <= CAR.steer_push + 1e-9
    assert predicted[..., 0].min() >= 0.0


@pytest.mark.parametrize(
    "cls_name, plan_name",
    [("ltv", "straight"), ("ltv", "arc"), ("ltv", "push-arc"), ("ltv", "approach-push"), ("ltv-cvxpy", "arc")],
)
def test_commands_and_predictions_within_bounds(cls_name: str, plan_name: str) -> None:
    """Every returned and predicted control: |v| <= v_max, v >= v_min_k and |steer| <= limit_k (within 1e-6)."""
    run = tracking_run(cls_name, plan_name)
    rec, tol = run.rec, 1e-6
    for cmd, lim, vmin, us in zip(run.commands, rec.steer_limits, rec.v_min, rec.controls, strict=True):
        assert abs(cmd.v) <= CAR.v_max + tol and cmd.v >= vmin[0] - tol
        assert abs(cmd.steer) <= lim[0] + tol
        assert np.all(np.abs(us[:, 0]) <= CAR.v_max + tol) and np.all(us[:, 0] >= vmin - tol)
        assert np.all(np.abs(us[:, 1]) <= lim + tol)
    if plan_name == "approach-push":  # the horizon really did see both limits at once
        mixed = [lim for lim in rec.steer_limits if lim.min() < lim.max() - 1e-9]
        assert mixed and all(lim.min() == pytest.approx(CAR.steer_push) for lim in mixed)


def test_prediction_matches_exact_model() -> None:
    """The QP's predicted states are the exact rollout of its controls to < 2 mm / 2 mrad (linearization error)."""
    run = tracking_run("ltv", "arc")
    worst_xy = worst_yaw = 0.0
    for obs, xs, us in zip(run.rec.observations, run.rec.states, run.rec.controls, strict=True):
        exact = arc_rollout(np.asarray(obs.pose, dtype=float), us, 0.125, CAR.wheelbase)
        worst_xy = max(worst_xy, float(np.abs(xs[:, :2] - exact[:, :2]).max()))
        worst_yaw = max(worst_yaw, float(np.abs(xs[:, 2] - exact[:, 2]).max()))
    assert worst_xy < 2e-3 and worst_yaw < 2e-3


# ---- collision avoidance ---------------------------------------------------------------------------------------


def _oncoming(t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Another robot driving at 0.4 m/s along our path towards us, 12 cm to the side (it does not avoid)."""
    return np.array([[4.5 - 0.4 * t, 0.12, math.pi]]), np.array([[-0.4, 0.0]])


def _min_centre_distance(mpc: LTVMPC | CvxpyLTVMPC, duration: float = 7.0) -> float:
    times, poses, _ = closed_loop(mpc, (0.0, 0.0, 0.0), duration, others=_oncoming)
    other = np.array([_oncoming(t)[0][0] for t in times])
    return float(np.min(np.hypot(*(centres(poses) - centres(other)).T)))


def test_head_on_collision_avoidance() -> None:
    """Head-on: with the collision constraints the closest approach is far larger than without (0.12 m)."""
    plan = straight_plan(5.0)
    without = _min_centre_distance(LTVMPC(plan, collision=False))
    with_ = _min_centre_distance(LTVMPC(plan, collision=True))
    assert without < 0.2
    assert with_ > without + 0.25
    assert with_ > 0.4


def test_head_on_collision_avoidance_cvxpy() -> None:
    plan = straight_plan(5.0)
    assert _min_centre_distance(CvxpyLTVMPC(plan, collision=True), duration=5.5) > 0.4


def test_four_robot_crossing_keeps_apart() -> None:
    """Four robots whose plans cross at the centre at the same time, each avoiding the other three (which it
    predicts at constant velocity): no contact (centres > 0.4 m apart; bodies are 0.25 m x 0.44 m) and no solver
    fallback.  Regression: with the plain tangent linearization (normals not held) two robots came 0.26 m close."""
    rate, delay = 50.0, 1
    starts = []
    ctrls = []
    for i in range(4):
        a = i * math.pi / 2 + 0.15
        start = (-2.0 * math.cos(a), -2.0 * math.sin(a), a)
        starts.append(start)
        ctrls.append(LTVMPC(plan_from_arcs(start, [(4.0, 0.0, "approach")], robot=f"car{i}")))
    poses = np.array(starts)
    velocity = np.zeros((4, 2))
    pending = [[Command(0.0, 0.0)] * delay for _ in ctrls]
    closest = np.inf
    for k in range(int(7.0 * rate)):
        applied = []
        for i, mpc in enumerate(ctrls):
            rest = np.arange(4) != i
            pending[i].append(
                mpc(Observation(k / rate, poses[i].copy(), 0.0, poses[rest].copy(), velocity[rest].copy()))
            )
            applied.append(pending[i].pop(0))
            assert not mpc.diagnostics.extra["fallback"], mpc.diagnostics.status
        new = step(poses, [c.v for c in applied], [c.steer for c in applied], 1.0 / rate, CAR.wheelbase)
        velocity = (new[:, :2] - poses[:, :2]) * rate
        poses = new
        c = centres(poses)
        gaps = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
        closest = min(closest, float(gaps[np.triu_indices(4, 1)].min()))
    assert closest > 0.4, closest


# ---- the cvxpy twin solves the same QP ------------------------------------------------------------------------------

OBSERVATIONS = [
    Observation(0.0, np.array([0.0, 0.05, 0.0]), 0.0),
    Observation(
        1.3,
        np.array([0.5, 0.12, 0.2]),
        0.3,
        np.array([[1.5, 0.6, 2.5], [0.4, -0.7, 0.0], [1.0, 0.2, 3.0]]),
        np.array([[-0.3, 0.0], [0.2, 0.1], [-0.2, 0.0]]),
    ),
    Observation(2.0, np.array([0.9, 0.0, -0.1]), 0.4, np.array([[1.6, 0.1, math.pi]]), np.array([[-0.4, 0.0]])),
]


@pytest.mark.parametrize("phase", ["approach", "push"])
def test_cvxpy_matches_osqp_first_command(phase: str) -> None:
    """Same observation, cold controllers: the first commands agree to 1e-6 (tight settings); at the default
    accuracy the speeds agree to 2e-3 m/s and the motions they cause over one step to 1 mm / 1 mrad."""
    plan = arc_plan(radius=2.5, angle=math.pi / 3, phase=phase)
    for settings, tol in ((TIGHT, 1e-6), ({}, 2e-3)):
        a, b = LTVMPC(plan, osqp_settings=settings), CvxpyLTVMPC(plan, osqp_settings=settings)
        for obs in OBSERVATIONS:
            a.reset()
            b.reset()
            ca, cb = a(obs), b(obs)
            assert not a.diagnostics.extra["fallback"] and not b.diagnostics.extra["fallback"]
            assert ca.v == pytest.approx(cb.v, abs=tol)
            # At default accuracy the steering of a standing car is barely determined (only its weak input and
            # rate costs see it), so compare what the command does: the motion over one step, to 1 mm.
            pa, pb = (step(obs.pose, c.v, c.steer, 0.125, CAR.wheelbase) for c in (ca, cb))
            assert float(np.hypot(*(pa[:2] - pb[:2]))) < 1e-3 and abs(wrap_angle(pa[2] - pb[2])) < 1e-3
            if settings is TIGHT:
                assert ca.steer == pytest.approx(cb.steer, abs=tol)
                assert np.abs(a.predicted_controls - b.predicted_controls).max() < 1e-5
                for key, value in a.diagnostics.cost_terms.items():
                    assert value == pytest.approx(b.diagnostics.cost_terms[key], rel=1e-6, abs=1e-6)


def test_cvxpy_matches_osqp_along_a_run() -> None:
    """Fed the same observations (warm, linearized about their previous solutions), both agree call by call."""
    plan = straight_plan(2.0)
    others = np.array([[1.6, 0.45, math.pi]])
    rec = Recorder(LTVMPC(plan))
    closed_loop(rec, (0.0, 0.05, 0.0), 1.0, others=lambda t: (others, np.zeros((1, 2))))
    a, b = LTVMPC(plan, osqp_settings=TIGHT), CvxpyLTVMPC(plan, osqp_settings=TIGHT)
    worst = 0.0
    for obs in rec.observations:
        ca, cb = a(obs), b(obs)
        worst = max(worst, abs(ca.v - cb.v), abs(ca.steer - cb.steer))
    assert worst < 1e-5


# ---- diagnostics and fallbacks -----------------------------------------------------------------------------------


@pytest.mark.parametrize("cls_name", list(CLASSES))
def test_diagnostics_filled(cls_name: str) -> None:
    mpc = CLASSES[cls_name](straight_plan(2.0))
    assert isinstance(mpc, Controller) and mpc.name == cls_name
    mpc(OBSERVATIONS[1])
    d = mpc.diagnostics
    assert d.solve_ms > 0.0
    assert isinstance(d.status, str) and d.status in ("solved", "optimal")
    assert set(d.cost_terms) == {"tracking", "input", "rate", "slack"}
    assert all(math.isfinite(v) and v >= 0.0 for v in d.cost_terms.values())
    for key in ("iterations", "qp_ms", "update_ms", "setup_ms", "build_ms", "s", "steer_limit", "max_slack"):
        assert key in d.extra
    assert d.extra["neighbours"] == 3 and d.extra["fallback"] is False
    assert d.extra["iterations"] > 0 and d.extra["qp_ms"] > 0.0
    assert d.extra["steer_limit"] == pytest.approx(CAR.steer_max)


def test_fallback_on_solver_failure_replays_previous_solution() -> None:
    plan = straight_plan(2.0)
    mpc = LTVMPC(plan)
    for k in range(5):
        mpc(Observation(0.02 * k, np.array([0.008 * k, 0.03, 0.0]), 0.4))
    previous = mpc.predicted_controls.copy()

    def fail(d: object, diag: Diagnostics) -> tuple[None, str]:
        return None, "forced failure"

    mpc._solve_qp = fail  # type: ignore[method-assign]
    cmd = mpc(Observation(0.2, np.array([0.08, 0.03, 0.0]), 0.4))
    assert mpc.diagnostics.status == "fallback: forced failure" and mpc.diagnostics.extra["fallback"] is True
    k = int((0.2 - 0.08) / 0.125)  # the interval of the previous solution (at t = 0.08 s) containing t = 0.2 s
    assert (cmd.v, cmd.steer) == pytest.approx((previous[k, 0], previous[k, 1]))


def test_fallback_stops_when_nothing_usable() -> None:
    plan = straight_plan(2.0)
    mpc = LTVMPC(plan, osqp_settings={"max_iter": 1, "check_termination": 1})
    cmd = mpc(OBSERVATIONS[1])
    assert mpc.diagnostics.status.startswith("fallback: ") and cmd == Command(0.0, 0.0)
    mpc = LTVMPC(plan)
    cmd = mpc(Observation(0.0, np.array([np.nan, 0.0, 0.0]), 0.0))
    assert mpc.diagnostics.status.startswith("fallback: non-finite pose") and cmd == Command(0.0, 0.0)
    assert mpc.diagnostics.solve_ms > 0.0
