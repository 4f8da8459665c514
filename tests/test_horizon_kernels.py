"""The compiled per-call cores of the formal MPCs against the numpy formulas they replaced (bit for bit), and
the buffered CasADi call against CasADi's own call."""

from __future__ import annotations

import copy
import math
import pickle

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pushr.control.base import Observation
from pushr.control.casadi_buffer import BufferedFunction
from pushr.control.horizon import forward_stretch_end, horizon_reference, predict_neighbours
from pushr.control.horizon_kernel import resample_states, resample_steps
from pushr.control.path_kernel import wrap
from pushr.control.reference import Reference
from pushr.models.pose import wrap_angle
from tests.control_helpers import plan_from_arcs

# A path with a cusp (reverse, then forward), a push and both turn directions.
PLAN = plan_from_arcs(
    (0.5, -0.2, 0.3), [(-0.6, 0.0, "approach"), (1.0, 0.9, "approach"), (1.5, -0.5, "push"), (0.8, 0.0, "push")]
)
REF = Reference(PLAN)


def numpy_pose_at_s(ref: Reference, s: np.ndarray) -> np.ndarray:
    """The numpy formulas of Reference.pose_at_s before the kernel (the oracle)."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, ref.length)
    i = np.clip(np.searchsorted(ref.s, s, side="right") - 1, 0, len(ref.s) - 1)
    j = np.minimum(i + 1, len(ref.s) - 1)
    span = ref.s[j] - ref.s[i]
    f = np.where(span > 1e-12, (s - ref.s[i]) / np.where(span > 1e-12, span, 1.0), 0.0)
    xy = ref.points[i] + f[..., None] * (ref.points[j] - ref.points[i])
    yaw = wrap_angle(ref.headings[i] + f * wrap_angle(ref.headings[j] - ref.headings[i]))
    return np.concatenate([xy, yaw[..., None]], axis=-1)


def numpy_controls(ref: Reference, s: np.ndarray, poses: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The numpy formulas of horizon_reference's speeds and feed-forward steering before the kernel."""
    ds = np.diff(s)
    idx = np.minimum(np.searchsorted(ref.s, 0.5 * (s[:-1] + s[1:]), side="right"), len(ref.directions) - 1)
    direction = ref.directions[idx].astype(float)
    dyaw = wrap_angle(np.diff(poses[:, 2]))
    moving = ds > 1e-6
    kappa = np.where(moving, dyaw / np.where(moving, direction * ds, 1.0), 0.0)
    return direction * ds / dt, np.arctan(PLAN.car.wheelbase * kappa)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-50.0, 50.0), min_size=1, max_size=40))
def test_wrap_is_wrap_angle_bit_for_bit(angles: list[float]) -> None:
    a = np.array(angles + [math.pi, -math.pi, 3 * math.pi, 0.0, -0.0])
    assert np.array_equal(np.array([wrap(x) for x in a]), wrap_angle(a))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1.0, 12.0), min_size=1, max_size=30))
def test_pose_at_s_is_the_numpy_formula_bit_for_bit(s: list[float]) -> None:
    q = np.array(s + [0.0, REF.length, float(REF.s[3])])
    assert np.array_equal(REF.pose_at_s(q), numpy_pose_at_s(REF, q))
    assert REF.pose_at_s(q.reshape(-1, 1)).shape == (len(q), 1, 3)


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.5, 14.0), st.floats(-0.3, 0.3))
def test_horizon_reference_is_the_numpy_formula_bit_for_bit(t: float, lag: float) -> None:
    s_now = float(REF.s_at(t)) + lag
    poses, v_ref, steer_ff = horizon_reference(REF, t, 12, 0.125, s_now)
    s = REF.s_at(t + 0.125 * np.arange(13))  # the positions as horizon_reference takes them (with its clamp)
    end = forward_stretch_end(REF, s_now)
    if end is not None and s_now < end:
        s = np.minimum(s, end)
    assert np.array_equal(poses, numpy_pose_at_s(REF, s))
    v_want, steer_want = numpy_controls(REF, s, poses, 0.125)
    assert np.array_equal(v_ref, v_want) and np.array_equal(steer_ff, steer_want)


def numpy_neighbours(obs: Observation, n: int, dt: float, m: int, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """The numpy prediction before the kernel (nearest first by a stable sort)."""
    pred, mask = np.full((n, m, 2), 1.0e3), np.zeros(m)
    others = np.asarray(obs.others, dtype=float).reshape(-1, 3)
    if m == 0 or len(others) == 0:
        return pred, mask
    vel = np.where(np.isfinite(obs.others_velocity), obs.others_velocity, 0.0)
    centres = others[:, :2] + offset * np.stack([np.cos(others[:, 2]), np.sin(others[:, 2])], -1)
    dist = np.hypot(*(centres - np.asarray(obs.pose)[:2]).T)
    valid = np.flatnonzero(np.isfinite(dist))
    chosen = valid[np.argsort(dist[valid], kind="stable")][:m]
    steps = dt * np.arange(1, n + 1)
    pred[:, : len(chosen)] = centres[chosen][None] + steps[:, None, None] * vel[chosen][None]
    mask[: len(chosen)] = 1.0
    return pred, mask


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 6), st.integers(0, 4), st.integers(0, 2**32 - 1), st.booleans())
def test_predict_neighbours_is_the_numpy_prediction_bit_for_bit(count: int, m: int, seed: int, lost: bool) -> None:
    rng = np.random.default_rng(seed)
    others, velocity = rng.uniform(-3, 3, (count, 3)), rng.normal(0, 0.3, (count, 2))
    if count and lost:
        others[0, 0] = np.nan  # a lost measurement is skipped
    if count > 1:
        others[1] = others[0] if not lost else others[1]  # an exact tie: the first listed comes first
    obs = Observation(0.0, rng.uniform(-3, 3, 3), 0.1, others, velocity)
    got, want = predict_neighbours(obs, 12, 0.125, m, 0.1), numpy_neighbours(obs, 12, 0.125, m, 0.1)
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 11.999), st.integers(0, 2**32 - 1))
def test_resampling_is_np_interp_and_the_containing_interval(shift: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    states, steps = rng.normal(size=(13, 3)), rng.normal(size=(12, 4))
    out_states, out_steps = np.empty_like(states), np.empty_like(steps)
    resample_states(shift, states, out_states)
    resample_steps(shift, steps, out_steps)
    tau = shift + np.arange(13)
    want = np.stack([np.interp(tau, np.arange(13), states[:, i]) for i in range(3)], -1)
    assert np.array_equal(out_states, want)
    assert np.array_equal(out_steps, steps[np.minimum(np.floor(tau[:12] + 1e-9).astype(int), 11)])


# ---- BufferedFunction -----------------------------------------------------------------------------------------
X, P = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
FUNCTION = ca.Function(
    "f", [X, P], [ca.vertcat(X[0] * P[0], ca.sin(X[1]) + P[1]), ca.sumsqr(X)], ["x", "p"], ["a", "b"]
)


def test_a_buffered_call_is_casadis_call() -> None:
    f = BufferedFunction(FUNCTION)
    x, p = np.array([0.5, -1.25, 2.0]), np.array([3.0, 0.25])
    out = f(x=x, p=p)
    want = FUNCTION(x=x, p=p)
    assert np.array_equal(out["a"], np.asarray(want["a"]).ravel()) and out["b"][0] == float(want["b"])
    f(x=x)  # an input not given takes the function's default (0)
    assert np.array_equal(f.outputs["a"], np.asarray(FUNCTION(x=x, p=0)["a"]).ravel())


def test_a_buffered_function_survives_copies_and_pickling() -> None:
    f = BufferedFunction(FUNCTION)
    for twin in (copy.deepcopy(f), pickle.loads(pickle.dumps(f))):
        out = twin(x=[1.0, 0.0, 2.0], p=[2.0, 1.0])
        assert out["a"].tolist() == [2.0, 1.0] and out["b"][0] == 5.0
        assert twin.outputs is not f.outputs  # its own memory


def test_a_buffered_function_refuses_bad_arguments() -> None:
    f = BufferedFunction(FUNCTION)
    with pytest.raises(TypeError, match="no input named q"):
        f(q=[1.0])
    with pytest.raises(ValueError):
        f(x=[1.0, 2.0])  # 2 values for 3 entries
    with pytest.raises(ValueError, match="is sparse"):
        BufferedFunction(ca.Function("s", [ca.SX.sym("d", ca.Sparsity.diag(2))], [ca.SX(1)]))
