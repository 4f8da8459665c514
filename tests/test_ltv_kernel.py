"""The LTV-MPC's compiled kernels (:mod:`pushr.control.ltv_kernel`, ``horizon_kernel.step_bounds``) against the
numpy code they replaced, written out here as the oracles.

The kernels do the same operations in the same order, so they agree bit for bit.  Where sin/cos/tan/hypot enter,
that holds where numpy's are the C library's, as numba's are (the bench machine); numpy may use its own SIMD
versions on other CPUs, and there 1e-12 is asserted.  The QP's constraint values are also checked against a
dense matrix written from the formulation.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.typing import NDArray

from pushr.control import ltv_kernel as kernel
from pushr.control.base import Observation
from pushr.control.horizon import horizon_limits, horizon_reference, plan_step_limits, predict_neighbours
from pushr.control.ltv_mpc import LTVMPC, QPData, arc_jacobians, arc_rollout
from pushr.control.reference import Reference
from pushr.models.kinematics import rollout
from pushr.models.pose import wrap_angle
from pushr.planning.plan import PhaseLimits
from tests.control_helpers import CAR, plan_from_arcs, straight_plan

F = NDArray[np.float64]


def _numpy_calls_libm() -> bool:
    """Whether numpy's sin, cos, tan and hypot are the C library's here (numba's are; Python's hypot is not)."""
    name = ctypes.util.find_library("m")
    if name is None:
        return False
    libm = ctypes.CDLL(name)
    libm.hypot.restype, libm.hypot.argtypes = ctypes.c_double, (ctypes.c_double, ctypes.c_double)
    x = np.linspace(-10.0, 10.0, 2001)
    same = [
        np.array_equal(f(x), [g(v) for v in x]) for f, g in ((np.sin, math.sin), (np.cos, math.cos), (np.tan, math.tan))
    ]
    return all(same) and np.array_equal(np.hypot(x, 0.3), [libm.hypot(v, 0.3) for v in x])


TOL = 0.0 if _numpy_calls_libm() else 1e-12  # where transcendental functions enter (module docstring)


# ---- the numpy oracles (the LTV-MPC's code before it was compiled) --------------------------------------------


def numpy_jacobians(states: F, controls: F, dt: float, L: float) -> tuple[F, F, F, F]:
    v, steer = controls[:, 0], controls[:, 1]
    tn = np.tan(steer)
    kappa = tn / L
    d = v * dt
    h = 0.5 * d * kappa
    sinc = np.sinc(h / math.pi)
    small = np.abs(h) < 1e-3
    hs = np.where(small, 1.0, h)
    dsinc = np.where(small, -h / 3.0 + h**3 / 30.0, (hs * np.cos(hs) - np.sin(hs)) / (hs * hs))
    chord = d * sinc
    dh_dv = 0.5 * dt * kappa
    dh_ds = 0.5 * d * (1.0 + tn * tn) / L
    dchord_dv = dt * sinc + d * dsinc * dh_dv
    dchord_ds = d * dsinc * dh_ds
    th = states[:, 2] + h
    c, s = np.cos(th), np.sin(th)
    f = np.stack([states[:, 0] + chord * c, states[:, 1] + chord * s, states[:, 2] + 2.0 * h], -1)
    B = np.empty((len(v), 3, 2))
    B[:, 0, 0] = dchord_dv * c - chord * s * dh_dv
    B[:, 1, 0] = dchord_dv * s + chord * c * dh_dv
    B[:, 2, 0] = 2.0 * dh_dv
    B[:, 0, 1] = dchord_ds * c - chord * s * dh_ds
    B[:, 1, 1] = dchord_ds * s + chord * c * dh_ds
    B[:, 2, 1] = 2.0 * dh_ds
    return f, -chord * s, chord * c, B


def numpy_problem(mpc: LTVMPC, obs: Observation, pose: F, s_now: float) -> dict[str, F]:
    """The old ``_LTVBase._problem`` (its numpy body), returning the fields the kernels now compute."""
    n, m, car, t = mpc.horizon, mpc.max_neighbours, mpc.car, float(obs.t)
    ref_poses, v_ref, steer_ff = horizon_reference(mpc.reference, t, n, mpc.dt, s_now)
    steer_lim, v_min = horizon_limits(mpc.reference, mpc._step_steer, mpc._step_reverse, t, s_now, n, mpc.dt)
    steer_ff = np.clip(steer_ff, -steer_lim, steer_lim)
    ref_yaw = pose[2] + np.cumsum(wrap_angle(np.diff(np.concatenate([[pose[2]], ref_poses[1:, 2]]))))
    ref = np.column_stack([ref_poses[1:, :2], ref_yaw])
    k_old = mpc._shift_index(t)
    prev = mpc._prev_u
    shifted = prev[k_old] if mpc.linearize == "previous" and k_old is not None and prev is not None else None
    u_nom = shifted if shifted is not None else np.column_stack([v_ref, steer_ff])
    u_nom = np.column_stack([np.clip(u_nom[:, 0], v_min, car.v_max), np.clip(u_nom[:, 1], -steer_lim, steer_lim)])
    if mpc.linearize == "reference":
        x_nom = np.vstack([pose, ref])
    else:
        x_nom = rollout(pose, u_nom, mpc.dt, car.wheelbase, wrap_yaw=False)
    f, a02, a12, B = numpy_jacobians(x_nom[:-1], u_nom, mpc.dt, car.wheelbase)
    xb = x_nom[:-1]
    c = f - xb - np.einsum("kij,kj->ki", B, u_nom)
    c[:, 0] -= a02 * xb[:, 2]
    c[:, 1] -= a12 * xb[:, 2]
    col, col_rhs, active = np.zeros((n, m, 3)), np.zeros((n, m)), np.zeros((n, m), dtype=bool)
    pred, mask = predict_neighbours(obs, n, mpc.dt, m, mpc.centre_offset)
    if m and mask.sum():
        a = mpc.centre_offset
        xs = x_nom[1:]
        sy, cy = np.sin(xs[:, 2]), np.cos(xs[:, 2])
        cbar = xs[:, :2] + a * np.column_stack([cy, sy])
        diff = cbar[:, None, :] - pred
        dist = np.hypot(diff[..., 0], diff[..., 1])
        normal = diff / np.maximum(dist, 1e-9)[..., None]
        if mpc._hold_normals:
            own_c = pose[:2] + a * np.array([math.cos(pose[2]), math.sin(pose[2])])
            away = own_c - pred[0]
            away_n = np.hypot(away[:, 0], away[:, 1])
            now = np.where(away_n[:, None] > 1e-9, away / np.maximum(away_n, 1e-9)[:, None], [1.0, 0.0])
            inside = dist < mpc.d_safe
            after = np.cumsum(inside, axis=0) > 0
            first = np.argmax(inside, axis=0)
            held = np.where((first > 0)[:, None], normal[np.maximum(first - 1, 0), np.arange(m)], now)
            normal = np.where(after[..., None], held[None], normal)
        else:
            normal = np.where(dist[..., None] > 1e-9, normal, [1.0, 0.0])
        col[..., 0], col[..., 1] = normal[..., 0], normal[..., 1]
        col[..., 2] = a * (-normal[..., 0] * sy[:, None] + normal[..., 1] * cy[:, None])
        lin = np.einsum("kjd,kd->kj", col, xs)
        col_rhs = mpc.d_safe - np.einsum("kjd,kjd->kj", normal, diff) + lin
        active = np.broadcast_to(mask[None, :] > 0.5, (n, m)).copy()
        col[~active] = 0.0
        col_rhs[~active] = 0.0
    return dict(ref=ref, steer_ff=steer_ff, u_nom=u_nom, x_nom=x_nom, a02=a02, a12=a12, B=B, c=c, col=col,
                col_rhs=col_rhs, active=active)  # fmt: skip


def numpy_vectors(mpc: LTVMPC, d: QPData) -> tuple[F, F, F]:
    """The old ``LTVMPC._solve_qp``'s writes of q, l, u (onto copies of the controller's constant parts)."""
    m, w = mpc.max_neighbours, mpc.weights
    nx, nu = mpc._nx, mpc._nu
    r_dyn, r_u, r_s, r_c, _ = mpc._rows
    q, lo, up = mpc._q.copy(), mpc._l.copy(), mpc._u.copy()
    scale = mpc._scale
    q[3:nx:3] = -2.0 * w.position * scale * d.ref[:, 0]
    q[4:nx:3] = -2.0 * w.position * scale * d.ref[:, 1]
    q[5:nx:3] = -2.0 * w.heading * scale * d.ref[:, 2]
    q[nx : nx + nu : 2] = -2.0 * w.speed * d.v_ref
    q[nx + 1 : nx + nu : 2] = -2.0 * w.steer * d.steer_ff
    q[nx] -= 2.0 * w.rate_v * d.u_prev[0]
    q[nx + 1] -= 2.0 * w.rate_steer * d.u_prev[1]
    lo[:3] = up[:3] = d.x0
    lo[r_dyn:r_u] = up[r_dyn:r_u] = d.c.ravel()
    lo[r_u:r_s:2] = d.v_min
    lo[r_u + 1 : r_s : 2] = -d.steer_lim
    up[r_u + 1 : r_s : 2] = d.steer_lim
    if m:
        lo[r_c:] = np.where(d.active, d.col_rhs, -np.inf).ravel()
    return q, lo, up


def dense_constraints(mpc: LTVMPC, d: QPData) -> F:
    """``A`` from the formulation: X_0 = x0; X_{k+1} - A_k X_k - B_k U_k = c_k; U_k; S_jk; col . X_{k+1} + S."""
    n, m = mpc.horizon, mpc.max_neighbours
    nx, nu = mpc._nx, mpc._nu
    r_dyn, r_u, r_s, r_c, n_rows = mpc._rows
    A = np.zeros((n_rows, nx + nu + m * n))
    A[:3, :3] = np.eye(3)
    for k in range(n):
        for i in range(3):
            A[r_dyn + 3 * k + i, 3 * (k + 1) + i] = 1.0
            A[r_dyn + 3 * k + i, 3 * k + i] = -1.0
            A[r_dyn + 3 * k + i, nx + 2 * k : nx + 2 * k + 2] = -d.B[k, i]
        A[r_dyn + 3 * k, 3 * k + 2] = -d.a02[k]
        A[r_dyn + 3 * k + 1, 3 * k + 2] = -d.a12[k]
        A[r_u + 2 * k, nx + 2 * k] = A[r_u + 2 * k + 1, nx + 2 * k + 1] = 1.0
        for j in range(m):
            A[r_s + m * k + j, nx + nu + m * k + j] = A[r_c + m * k + j, nx + nu + m * k + j] = 1.0
            A[r_c + m * k + j, 3 * (k + 1) : 3 * (k + 2)] = d.col[k, j]
    return A


# ---- the model ---------------------------------------------------------------------------------------------------


def test_rollout_and_jacobians_match_numpy() -> None:
    rng = np.random.default_rng(3)
    n, dt, L = 200, 0.125, CAR.wheelbase
    x = np.column_stack([rng.normal(size=(n, 2)), rng.uniform(-8.0, 8.0, n)])
    u = np.column_stack([rng.uniform(-CAR.v_max, CAR.v_max, n), rng.uniform(-CAR.steer_max, CAR.steer_max, n)])
    u[:6] = [[0.0, 0.2], [0.3, 0.0], [0.3, 1e-7], [-0.2, -1e-9], [0.4, 0.0077], [0.4, 0.0078]]  # |h| ~ 1e-3 edge
    for got, want in zip(arc_jacobians(x, u, dt, L), numpy_jacobians(x, u, dt, L), strict=True):
        np.testing.assert_allclose(got, want, rtol=0.0, atol=TOL)
    for k in range(0, n, 40):  # rollouts of 12 steps from varied starts
        got = arc_rollout(x[k], u[k : k + 12], dt, L)
        np.testing.assert_allclose(got, rollout(x[k], u[k : k + 12], dt, L, wrap_yaw=False), rtol=0.0, atol=TOL)
    assert kernel.sinc(0.0) == 1.0 and kernel.dsinc(0.0) == 0.0


def test_numpy_sum_is_numpys_order() -> None:
    """Bit for bit np.sum: sequential below 8 terms, 8 accumulators up to 128, halves beyond (walked without
    recursion); each length's rounding differs between those orders, so a wrong one would show."""
    rng = np.random.default_rng(5)
    for n in [*range(0, 140), 255, 256, 257, 1000, 4099]:
        a = rng.normal(size=n) * 10.0 ** rng.uniform(-6, 6, n)
        assert kernel.numpy_sum(a) == np.sum(a), n


def test_clip_is_numpys() -> None:
    """``np.clip`` with array bounds, as the old code called it (scalar bounds take another path in numpy, which
    keeps ``x`` on signed-zero ties), signed zeros and NaN included."""
    values = np.array([-1.0, -0.5, -0.0, 0.0, 0.25, 0.5, 2.0, np.nan])
    for lo, hi in ((-0.5, 0.5), (0.0, 0.4), (-0.0, 0.0), (0.0, -0.0), (-0.0, 0.4)):
        got = np.array([kernel.clip(v, lo, hi) for v in values])
        want = np.clip(values, np.full(values.size, lo), np.full(values.size, hi))
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(np.signbit(got), np.signbit(want))


# ---- one call's problem data --------------------------------------------------------------------------------------


def _situations() -> list[tuple[LTVMPC, Observation]]:
    """Controllers with and without a previous solution and observations whose half-planes take every branch:
    a neighbour whose disc the nominal enters later (held normal), one it starts inside (the current direction),
    one parked far away, a cold start, the reference linearization with a neighbour on a nominal centre."""
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(1.0, 0.4, "approach"), (1.5, 1 / 2.5, "push")])
    out = []
    oncoming = (np.array([[1.4, 0.3, math.pi], [0.55, 0.05, 0.3], [9.0, 9.0, 0.0]]), np.array([[-0.4, 0.0]] * 3))
    for linearize in ("previous", "reference"):
        mpc = LTVMPC(plan, linearize=linearize, max_neighbours=4)
        out.append((mpc, Observation(0.0, np.array([0.0, 0.03, 0.0]), 0.0, *oncoming)))  # cold
        for k in range(6):
            pose = np.array([0.03 * k, 0.03, 0.01 * k])
            out.append((mpc, Observation(0.02 * k, pose, 0.3, *oncoming)))
    # reference nominal centre at step 4 exactly on a standing neighbour's centre: the +x normal
    mpc = LTVMPC(straight_plan(2.0), linearize="reference")
    ref = horizon_reference(mpc.reference, 0.0, mpc.horizon, mpc.dt)[0]
    centre = ref[4, :2] + mpc.centre_offset * np.array([math.cos(ref[4, 2]), math.sin(ref[4, 2])])
    on_it = np.array([[centre[0] - mpc.centre_offset, centre[1], 0.0]])
    out.append((mpc, Observation(0.0, ref[0].copy(), 0.0, on_it, np.zeros((1, 2)))))
    return out


def _advance(mpc: LTVMPC, obs: Observation) -> tuple[Observation, F, float]:
    """The pose and along-track position a call on ``obs`` uses (the call itself comes after the check)."""
    pose = np.asarray(obs.pose, dtype=float).copy()
    hint = mpc._s_hint if mpc._s_hint is not None else float(mpc.reference.s_at(obs.t))
    return obs, pose, float(mpc.reference.project(pose[:2], hint)[0])


def test_problem_and_qp_data_match_numpy() -> None:
    """Along a few calls (cold and warm, both linearizations, every half-plane branch): the kernels' QP data
    equal the old numpy ``_problem``'s, the assembled q, l, u its ``_solve_qp``'s, and ``A``'s values the dense
    matrix of the formulation; the nominal satisfies the linearized dynamics (it is the exact rollout)."""
    branches = {"held": 0, "inside": 0, "far": 0, "on the centre": 0}
    for mpc, raw in _situations():
        obs, pose, s_now = _advance(mpc, raw)
        d = mpc._problem(obs, pose, s_now)
        want = numpy_problem(mpc, obs, pose, s_now)
        for name in ("ref", "steer_ff", "u_nom", "active"):
            np.testing.assert_array_equal(getattr(d, name), want[name], err_msg=name)
        for name in ("x_nom", "a02", "a12", "B", "c", "col", "col_rhs"):
            np.testing.assert_allclose(getattr(d, name), want[name], rtol=0.0, atol=TOL, err_msg=name)
        assert d.neighbours == int(want["active"][0].sum())
        pred = predict_neighbours(obs, mpc.horizon, mpc.dt, mpc.max_neighbours, mpc.centre_offset)[0]
        a = mpc.centre_offset
        cbar = d.x_nom[1:, :2] + a * np.column_stack([np.cos(d.x_nom[1:, 2]), np.sin(d.x_nom[1:, 2])])
        dist = np.hypot(cbar[:, None, 0] - pred[..., 0], cbar[:, None, 1] - pred[..., 1])  # (N, m)
        inside = dist < mpc.d_safe
        if mpc._hold_normals:
            branches["inside"] += int(inside[0].any())
            branches["held"] += int((inside[1:] & ~inside[0]).any())
            branches["far"] += int((~inside).all(axis=0).any())
        branches["on the centre"] += int((dist < 1e-9).any() and not mpc._hold_normals)

        q, lo, up, ax = mpc._q.copy(), mpc._l.copy(), mpc._u.copy(), mpc._ax.copy()
        mpc._assemble(d, q, lo, up, ax)
        for got, expected in zip((q, lo, up), numpy_vectors(mpc, d), strict=True):
            np.testing.assert_array_equal(got, expected)
        A = sp.csc_matrix((ax, mpc._A.indices, mpc._A.indptr), shape=mpc._A.shape).toarray()
        np.testing.assert_array_equal(A, dense_constraints(mpc, d))
        if mpc.linearize == "previous":
            n, m = mpc.horizon, mpc.max_neighbours
            z = np.concatenate([d.x_nom.ravel(), d.u_nom.ravel(), np.zeros(n * m)])
            r_dyn, r_u = mpc._rows[:2]
            np.testing.assert_allclose((A @ z)[r_dyn:r_u], lo[r_dyn:r_u], rtol=0.0, atol=1e-12)

        mpc(obs)  # on to the next situation with this call's solution as the previous one
        assert not mpc.diagnostics.extra["fallback"]
    assert all(branches.values()), branches


def test_warm_start_projection_and_cost_terms_match_numpy() -> None:
    rng = np.random.default_rng(11)
    for linearize in ("previous", "reference"):
        mpc = LTVMPC(plan_from_arcs((0.0, 0.0, 0.0), [(2.0, 0.3, "approach")]), linearize=linearize)
        n, m = mpc.horizon, mpc.max_neighbours
        nx, nu = mpc._nx, mpc._nu
        r_dyn, r_u, r_s, r_c, n_rows = mpc._rows
        for trial in range(5):
            x, y = rng.normal(size=nx + nu + n * m), rng.normal(size=n_rows)
            shift = np.empty(n, dtype=np.int64)
            elapsed = [0.0, 0.16, 1.0, 3.999999999, 11.5][trial]
            kernel.shift_index(elapsed, shift)
            np.testing.assert_array_equal(shift, np.minimum(np.floor(elapsed + np.arange(n) + 1e-9).astype(int), n - 1))
            mpc._last_xy = (x, y)
            d = QPData(rng.normal(size=3), *[np.empty(0)] * 13, x_nom=rng.normal(size=(n + 1, 3)),
                       u_nom=np.empty(0), neighbours=0, shift=shift)  # fmt: skip
            z, y_new = mpc._shifted_warm_start(d)
            us = x[nx : nx + nu].reshape(n, 2)[shift]
            xs = rollout(d.x0, us, mpc.dt, CAR.wheelbase, wrap_yaw=False) if linearize == "reference" else d.x_nom
            np.testing.assert_allclose(z[:nx], xs.ravel(), rtol=0.0, atol=TOL)
            np.testing.assert_array_equal(
                z[nx:], np.concatenate([us.ravel(), x[nx + nu :].reshape(n, m)[shift].ravel()])
            )
            parts = [y[:r_dyn]] + [y[a:b].reshape(n, -1)[shift].ravel() for a, b in
                                   ((r_dyn, r_u), (r_u, r_s), (r_s, r_c), (r_c, n_rows))]  # fmt: skip
            np.testing.assert_array_equal(y_new, np.concatenate(parts))

    w = mpc.weights
    for _ in range(5):
        xs, us, ss = rng.normal(size=(n + 1, 3)), rng.normal(size=(n, 2)), rng.normal(size=(n, m))
        ss[0, 0] = -0.0
        steer_lim, v_min = rng.uniform(0.1, 0.3, n), np.where(rng.random(n) < 0.5, 0.0, -CAR.v_max)
        d = QPData(xs[0], rng.normal(size=(n, 3)), rng.normal(size=n), rng.normal(size=n), rng.normal(size=2),
                   v_min, steer_lim, *[np.empty(0)] * 9, neighbours=0)  # fmt: skip
        _, got_u, got_s = mpc._project(d, xs, us, ss)
        want_u = np.column_stack([np.clip(us[:, 0], v_min, CAR.v_max), np.clip(us[:, 1], -steer_lim, steer_lim)])
        np.testing.assert_array_equal(got_u, want_u)
        np.testing.assert_array_equal(got_s, np.maximum(ss, 0.0))
        np.testing.assert_array_equal(np.signbit(got_s), np.signbit(np.maximum(ss, 0.0)))
        e = xs[1:] - d.ref
        track = float(np.sum(mpc._scale * (w.position * (e[:, 0] ** 2 + e[:, 1] ** 2) + w.heading * e[:, 2] ** 2)))
        track += w.speed * float(np.sum((got_u[:, 0] - d.v_ref) ** 2))
        du = np.diff(np.vstack([d.u_prev, got_u]), axis=0)
        want = {
            "tracking": track,
            "input": w.steer * float(np.sum((got_u[:, 1] - d.steer_ff) ** 2)),
            "rate": float(w.rate_v * np.sum(du[:, 0] ** 2) + w.rate_steer * np.sum(du[:, 1] ** 2)),
            "slack": float(w.slack_linear * np.sum(got_s) + w.slack_quadratic * np.sum(got_s**2)),
        }
        assert mpc._cost_terms(d, xs, got_u, got_s) == want


# ---- the per-step bounds (horizon_kernel.step_bounds) ------------------------------------------------------------


def numpy_limits(ref: Reference, step_steer: F, step_reverse: NDArray[np.bool_], t: float, s_now: float,
                 horizon: int, dt: float) -> tuple[F, F]:  # fmt: skip
    """The old numpy ``horizon_limits``."""
    plan, car = ref.plan, ref.plan.car
    times = t + dt * np.arange(horizon)
    steps = np.clip(np.floor(times / plan.dt + 1e-9).astype(int), 0, len(plan.phases) - 1)
    now = min(ref.steer_limit(t, s_now), ref.steer_limit(t), car.steer_max)
    steer = np.minimum(step_steer[steps], now)
    phase_s = plan.limits.get(ref.phase_at_s(s_now))
    reverse_now = bool(step_reverse[steps[0]]) and (phase_s is None or phase_s.reverse)
    reverse = step_reverse[steps] & reverse_now
    return steer, np.where(reverse, -car.v_max, 0.0)


@pytest.mark.parametrize("wide", [False, True])
def test_horizon_limits_match_numpy(wide: bool) -> None:
    """Plans with approach (may reverse), reversing, push (may not) and phases without limits; clock and
    along-track position agreeing or not, before the start and past the end."""
    limits = {"approach": PhaseLimits(0.34, True), "push": PhaseLimits(0.17, False)}
    if wide:  # a phase limit above the car's: the car's binds
        limits["backoff"] = PhaseLimits(CAR.steer_max + 0.2, True)
    arcs = [(0.8, 0.5, "approach"), (-0.4, 0.0, "approach"), (1.0, 0.3, "push"), (-0.4, -0.2, "backoff")]
    plan = plan_from_arcs((0.0, 0.0, 0.0), arcs, limits=limits)
    ref = Reference(plan)
    step_steer, step_reverse = plan_step_limits(plan)
    rng = np.random.default_rng(2)
    for _ in range(300):
        t = float(rng.uniform(-0.5, plan.times[-1] + 1.0))
        s_now = float(rng.uniform(-0.2, ref.length + 0.3)) if rng.random() < 0.7 else float(ref.s_at(t))
        horizon, dt = int(rng.integers(1, 15)), float(rng.choice([0.1, 0.125, 0.25]))
        got = horizon_limits(ref, step_steer, step_reverse, t, s_now, horizon, dt)
        want = numpy_limits(ref, step_steer, step_reverse, t, s_now, horizon, dt)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
