"""The paper's sampling MPC: its control library, tracking, the pushing limit, collision avoidance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushr.control.base import Command, Observation
from pushr.control.sampling_mpc import SamplingMPC, SamplingMPCParams, dispersion_library, hausdorff
from pushr.models.kinematics import rollout
from tests.control_helpers import (
    CAR,
    arc_plan,
    closed_loop,
    closed_loop_many,
    cross_track,
    plan_from_arcs,
    straight_plan,
)

P = SamplingMPCParams()
SPEED = CAR.v_max


def library_paths(steer: np.ndarray) -> np.ndarray:
    controls = np.stack([np.full(steer.shape, SPEED), steer], axis=-1)
    return rollout(np.zeros(3), controls, P.dt, CAR.wheelbase)[:, 1:, :2]


def min_pairwise(paths: np.ndarray) -> float:
    d = hausdorff(paths, paths)
    return float(d[~np.eye(len(paths), dtype=bool)].min())


def test_library_is_deterministic_and_shaped() -> None:
    args = (P.K, P.T, P.samples, P.steer_range, P.blocks, CAR.wheelbase, SPEED, P.dt)
    first = dispersion_library(*args).copy()
    dispersion_library.cache_clear()
    second = dispersion_library(*args)
    np.testing.assert_array_equal(first, second)
    assert first.shape == (30, 12)
    np.testing.assert_array_equal(first[0], 0.0)  # straight ahead first
    assert np.abs(first).max() <= P.steer_range + 1e-12
    # piecewise constant in 3 blocks of 4 steps, values from the 9-point grid
    blocks = first.reshape(30, 3, 4)
    assert np.all(blocks == blocks[:, :, :1])
    grid = np.linspace(-P.steer_range, P.steer_range, P.samples)
    assert np.all(np.min(np.abs(first[..., None] - grid), axis=-1) < 1e-12)
    assert len({tuple(row) for row in first}) == 30  # no duplicates


def test_library_is_more_dispersed_than_random_subsets() -> None:
    chosen = dispersion_library(P.K, P.T, P.samples, P.steer_range, P.blocks, CAR.wheelbase, SPEED, P.dt)
    grid = np.linspace(-P.steer_range, P.steer_range, P.samples)
    import itertools

    everything = np.repeat(np.array(list(itertools.product(grid, repeat=3))), 4, axis=1)  # the 729 candidates
    rng = np.random.default_rng(7)
    ours = min_pairwise(library_paths(chosen))
    random_best = max(
        min_pairwise(library_paths(everything[rng.choice(len(everything), P.K, replace=False)])) for _ in range(50)
    )
    assert ours >= random_best
    assert ours > 0.02  # m: a real spread, not a tie at zero


def test_hausdorff_closed_form() -> None:
    a = np.array([[[0.0, 0.0], [1.0, 0.0]]])
    b = np.array([[[0.0, 0.5], [1.0, 0.5]], [[0.0, 0.0], [3.0, 0.0]]])
    np.testing.assert_allclose(hausdorff(a, b), [[0.5, 2.0]], atol=1e-12)


@pytest.mark.parametrize(
    "plan",
    [
        straight_plan(4.0),
        arc_plan(radius=2.0),
        arc_plan(radius=2.5, phase="push"),
        plan_from_arcs((0.0, 0.0, 0.0), [(-2.0, 0.0, "approach")]),  # reversing
        plan_from_arcs((0.0, 0.0, 0.0), [(1.5, 0.5, "approach"), (1.5, -0.5, "approach")]),  # S-curve
    ],
    ids=["straight", "arc", "push-arc", "reverse", "s-curve"],
)
def test_tracks_from_an_offset(plan) -> None:  # type: ignore[no-untyped-def]
    times, poses, _ = closed_loop(SamplingMPC(plan), (0.0, 0.05, 0.0), plan.duration + 1.0)
    cte = cross_track(plan, poses)
    assert cte[times > 2.0].max() < 0.02  # m, after settling
    assert np.hypot(*(poses[-1, :2] - plan.poses[-1, :2])) < 0.03  # m at the end


def test_reverse_segments_are_driven_in_reverse() -> None:
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(-2.0, 0.0, "approach")])
    _, poses, commands = closed_loop(SamplingMPC(plan), (0.0, 0.0, 0.0), 3.0)
    v = np.array([c.v for c in commands])
    assert np.all(v[5:100] < 0.0)
    assert poses[-1, 0] < -1.0
    np.testing.assert_allclose(poses[:, 2], 0.0, atol=0.02)  # backed straight, not turned around


def test_a_car_that_overshoots_the_start_of_a_reverse_plan_backs_up() -> None:
    # A repaired plan that starts by backing off, taken over while the car still rolls forward: the car comes
    # to rest a few centimetres past the path's start (along-track s < 0), where the path still runs in reverse.
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(-0.6, 0.0, "backoff"), (1.0, 0.0, "approach")])
    controller = SamplingMPC(plan)
    assert controller.reference.direction_at_s(-0.05) == -1 == controller.reference.direction_at_s(0.0)
    overshot = Observation(0.5, np.array([0.05, 0.0, 0.0]), 0.0)
    assert controller(overshot).v < 0.0  # before the fix: 0 (every forward rollout worse), for ever


def test_push_phase_never_exceeds_the_pushing_limit() -> None:
    # An approach, then a push along a curve, started 10 cm off so the tracker wants to steer hard.
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(1.0, 0.0, "approach"), (3.0, 1.0 / 2.0, "push")])
    controller = SamplingMPC(plan)
    times, _, commands = closed_loop(controller, (0.0, 0.10, 0.2), plan.duration)
    observed_t = times - 1.0 / 50.0  # commands are computed at the start of each step
    steer = np.array([c.steer for c in commands])
    in_push = np.array([controller.reference.phase_at_time(t) == "push" for t in observed_t])
    assert in_push.sum() > 100
    assert np.abs(steer[in_push]).max() <= CAR.steer_push + 1e-12
    assert np.abs(steer[~in_push]).max() > CAR.steer_push  # the approach did need more (the test can fail)
    assert all(c.v >= 0.0 for c, p in zip(commands, in_push, strict=True) if p)


def test_push_limit_holds_when_the_robot_is_late_into_the_push() -> None:
    # Time says "approach" but the robot is already on the push part of its path: the limit by position applies.
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(0.4, 0.0, "approach"), (3.0, 0.5, "push")])
    controller = SamplingMPC(plan)
    controller.s_est = 1.0
    pose = controller.reference.pose_at_s(1.0) + np.array([0.0, 0.08, 0.0])
    command = controller(Observation(0.0, pose, 0.4))
    assert abs(command.steer) <= CAR.steer_push + 1e-12
    assert controller.diagnostics.extra["steer_limit"] == pytest.approx(CAR.steer_push)


def head_on_min_distance(a_col: float, offset: float = 0.3) -> float:
    """Two robots on parallel lines ``offset`` apart, driving head-on at each other, both running the MPC."""
    a = plan_from_arcs((0.0, 0.0, 0.0), [(4.0, 0.0, "approach")])
    b = plan_from_arcs((4.0, offset, math.pi), [(4.0, 0.0, "approach")], robot="car2")
    params = SamplingMPCParams(a_col=a_col)
    _, poses, _ = closed_loop_many([SamplingMPC(a, params), SamplingMPC(b, params)], [a.poses[0], b.poses[0]], 10.0)
    return float(np.hypot(*(poses[:, 0, :2] - poses[:, 1, :2]).T).min())


def test_collision_term_keeps_robots_apart_head_on() -> None:
    without = head_on_min_distance(0.0)
    with_col = head_on_min_distance(400.0)
    assert without == pytest.approx(0.3, abs=0.01)  # they pass at their lines' spacing
    assert with_col > without + 0.3
    assert with_col > P.d_thr  # both swerve until the cost is off


def test_paper_weights_do_not_swerve_head_on() -> None:
    # A documented property (docs/mpc.md): with a_col = 15 < a_cte = 200 leaving the path never pays.
    assert head_on_min_distance(15.0) == pytest.approx(head_on_min_distance(0.0), abs=1e-6)


def test_collision_term_cost_closed_form() -> None:
    plan = straight_plan(4.0)
    controller = SamplingMPC(plan)
    other = np.array([[1.0, 0.0, math.pi]])
    obs = Observation(0.0, np.zeros(3), 0.0, other, np.zeros((1, 2)))
    speed = np.zeros((1, P.T))
    steer = np.zeros((1, P.T))
    total, j_cte, j_time, j_col = controller._costs(obs, speed, steer)
    # standing still 1 m from a static robot: no collision cost (d_thr = 0.6); time error grows 0.05 m per step
    assert j_col[0] == pytest.approx(0.0)
    assert j_time[0] == pytest.approx(sum(0.05 * k for k in range(1, 13)), abs=1e-9)
    assert j_cte[0] == pytest.approx(0.0, abs=1e-12)
    close = Observation(0.0, np.zeros(3), 0.0, np.array([[0.5, 0.0, math.pi]]), np.zeros((1, 2)))
    assert controller._costs(close, speed, steer)[3][0] == pytest.approx(12 * 0.1)
    assert total[0] == pytest.approx(P.a_time * j_time[0])


def test_gp_is_sampling_without_collision_term() -> None:
    gp = SamplingMPC.gp(straight_plan())
    assert gp.name == "gp" and gp.params.a_col == 0.0
    assert SamplingMPC(straight_plan()).params.a_col == 15.0


def test_diagnostics_and_stop_at_the_end() -> None:
    plan = straight_plan(1.0)
    controller = SamplingMPC(plan)
    command = controller(Observation(0.0, np.zeros(3), 0.0))
    d = controller.diagnostics
    assert isinstance(command, Command) and command.v > 0.0
    assert d.solve_ms > 0.0 and d.status == "ok"
    assert set(d.cost_terms) == {"cte", "time", "collision", "total"}
    assert d.cost_terms["total"] == pytest.approx(
        d.cost_terms["cte"] + d.cost_terms["time"] + d.cost_terms["collision"]
    )
    # long after the plan's end, sitting on the goal: stop
    controller(Observation(plan.duration + 5.0, plan.poses[-1], 0.0))
    assert controller.diagnostics.status == "stop"
