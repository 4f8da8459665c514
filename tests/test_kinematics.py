"""The rear-axle simple car: closed-form arcs, reverse, vectorized == scalar."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pushr.models.car import CarParams
from pushr.models.kinematics import arc_samples, arc_step, rollout, state_derivative, step
from pushr.models.pose import wrap_angle
from pushr.util.errors import InputError

L = CarParams().wheelbase


def test_full_circle_returns_to_start_in_one_step() -> None:
    start = np.array([1.0, -2.0, 0.7])
    steer = 0.3
    radius = L / math.tan(steer)
    v = 0.4
    dt = 2 * math.pi * radius / v
    end = step(start, v, steer, dt, L)
    assert end == pytest.approx(start, abs=1e-12)


def test_full_circle_in_many_steps_and_max_distance_is_diameter() -> None:
    steer, v, n = -0.17, 0.4, 500
    radius = L / math.tan(abs(steer))
    dt = 2 * math.pi * radius / v / n
    traj = rollout(np.zeros(3), np.tile([v, steer], (n, 1)), dt, L)
    assert traj[-1] == pytest.approx(np.zeros(3), abs=1e-9)
    assert np.max(np.linalg.norm(traj[:, :2], axis=1)) == pytest.approx(2 * radius, rel=1e-4)
    # a right turn from yaw 0 goes to negative y, centre at (0, -R)
    assert np.allclose(np.linalg.norm(traj[:, :2] - [0.0, -radius], axis=1), radius, atol=1e-9)


def test_quarter_circle_closed_form() -> None:
    radius = 1.6
    end = arc_step(np.array([0.0, 0.0, 0.0]), math.pi * radius / 2, 1 / radius)
    assert end == pytest.approx([radius, radius, math.pi / 2], abs=1e-12)


def test_straight_motion() -> None:
    start = np.array([0.5, 0.25, math.pi / 6])
    end = step(start, 0.4, 0.0, 2.5, L)
    assert end == pytest.approx([0.5 + math.cos(math.pi / 6), 0.25 + math.sin(math.pi / 6), math.pi / 6], abs=1e-12)


def test_reverse_moves_backwards_and_undoes_forward() -> None:
    start = np.array([2.0, 3.0, -1.0])
    back = step(start, -0.4, 0.0, 1.0, L)
    assert back[:2] == pytest.approx(start[:2] - 0.4 * np.array([math.cos(-1.0), math.sin(-1.0)]), abs=1e-12)
    # reversing along the same arc (same steering) returns to the start
    fwd = step(start, 0.4, 0.25, 1.3, L)
    assert step(fwd, -0.4, 0.25, 1.3, L) == pytest.approx(start, abs=1e-12)
    # reversing with left steering turns the heading clockwise
    assert step(start, -0.4, 0.25, 0.5, L)[2] < start[2]


controls = st.tuples(st.floats(-0.4, 0.4), st.floats(-0.35, 0.35), st.floats(0.01, 3.0))


@given(st.lists(controls, min_size=1, max_size=20))
def test_vectorized_equals_scalar(batch: list[tuple[float, float, float]]) -> None:
    rng = np.random.default_rng(len(batch))
    starts = rng.uniform([-3, -3, -math.pi], [3, 3, math.pi], size=(len(batch), 3))
    v, steer, dt = (np.array(c) for c in zip(*batch, strict=False))
    together = arc_step(starts, v * dt, np.tan(steer) / L)
    for i in range(len(batch)):
        alone = step(starts[i], v[i], steer[i], dt[i], L)
        assert together[i] == pytest.approx(alone, abs=1e-12)


@given(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-3.0, 3.0))
def test_arcs_compose(s1: float, s2: float, kappa: float) -> None:
    start = np.array([0.3, -0.2, 1.1])
    two = arc_step(arc_step(start, s1, kappa), s2, kappa)
    one = arc_step(start, s1 + s2, kappa)
    assert two[:2] == pytest.approx(one[:2], abs=1e-9)
    assert abs(float(wrap_angle(two[2] - one[2]))) < 1e-9


def test_rollout_matches_repeated_steps_and_broadcasts() -> None:
    rng = np.random.default_rng(0)
    k, horizon, dt = 30, 12, 0.125
    controls_ = np.stack([np.full((k, horizon), 0.4), rng.uniform(-0.38, 0.38, (k, horizon))], axis=-1)
    start = np.array([1.0, 1.0, 0.3])
    traj = rollout(start, controls_, dt, L)
    assert traj.shape == (k, horizon + 1, 3)
    for j in (0, 7, 29):
        state = start
        for t in range(horizon):
            state = step(state, controls_[j, t, 0], controls_[j, t, 1], dt, L)
            assert traj[j, t + 1] == pytest.approx(state, abs=1e-12)


def test_rollout_broadcasts_states_against_one_sequence() -> None:
    starts = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [-1.0, 0.5, -3.1], [2.0, 2.0, math.pi]])
    seq = np.stack([np.linspace(-0.4, 0.4, 12), np.linspace(0.3, -0.3, 12)], axis=-1)
    traj = rollout(starts, seq, 0.2, L)
    assert traj.shape == (4, 13, 3)
    for i, start in enumerate(starts):
        assert traj[i] == pytest.approx(rollout(start, seq, 0.2, L), abs=1e-12)
        state = start
        for t in range(12):
            state = step(state, seq[t, 0], seq[t, 1], 0.2, L)
        assert traj[i, -1, :2] == pytest.approx(state[:2], abs=1e-12)
        assert abs(float(wrap_angle(traj[i, -1, 2] - state[2]))) < 1e-12


def test_derivative_is_the_limit_of_small_steps() -> None:
    state = np.array([0.0, 0.0, 0.4])
    dt = 1e-6
    numeric = (step(state, 0.4, 0.2, dt, L) - state) / dt
    assert numeric == pytest.approx(state_derivative(state, 0.4, 0.2, L), rel=1e-5)


def test_arc_samples_include_endpoints() -> None:
    start = np.array([0.0, 0.0, 0.0])
    samples = arc_samples(start, 1.0, 0.5, 10)
    assert samples.shape == (11, 3)
    assert samples[0] == pytest.approx(start)
    assert samples[-1] == pytest.approx(arc_step(start, 1.0, 0.5))
    assert np.allclose(np.linalg.norm(np.diff(samples[:, :2], axis=0), axis=1), samples[1, 0], atol=1e-3)


def test_car_params_defaults_and_errors() -> None:
    car = CarParams()
    assert car.front == pytest.approx(0.36)
    assert car.axle_to_block() == pytest.approx(0.41)
    assert car.turning_radius(0.17) == pytest.approx(0.29 / math.tan(0.17))
    assert car.turning_radius(0.0) == math.inf
    with pytest.raises(InputError, match=r"car\.wheelbase: must be > 0"):
        CarParams(wheelbase=-0.1)
    with pytest.raises(InputError, match=r"car\.v_max: must be finite"):
        CarParams(v_max=math.nan)
    with pytest.raises(InputError, match=r"car\.steer_max: must be < pi/2"):
        CarParams(steer_max=2.0)
