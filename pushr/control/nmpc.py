"""A nonlinear MPC (CasADi: IPOPT, or SQP with an active-set QP) tracking the robot's time-indexed planned trajectory.

Formulation (built once per controller, only parameters and bounds change per call):

- decision variables: states ``X_k = (x, y, yaw)`` for k = 0..N (world frame, m, m, rad; yaw is *unwrapped*
  inside the problem), controls ``U_k = (v, steer)`` for k = 0..N-1 (m/s, rad), each held for ``dt`` seconds,
  and with collision avoidance one slack ``S_jk >= 0`` (m^2) per neighbour slot j and step k = 1..N;
- multiple shooting: ``X_0 = measured pose`` and ``X_{k+1} = F(X_k, U_k)`` with ``F`` the *exact* rear-axle arc
  (the same closed form as :func:`pushr.models.kinematics.step`, made smooth by a Taylor series of sinc, see
  :func:`_arc_model`) or classic RK4;
- cost: position and heading tracking of the reference poses at ``t + k dt`` (heading as ``2 (1 - cos dyaw)``,
  which is wrap-free and ~ ``dyaw^2`` near zero), speed tracking of the plan's ``ds/dt`` signed by the driving
  direction, steering deviation from the plan's feed-forward steering ``atan(L kappa_ref)`` (the input magnitude
  term; plain ``steer^2`` would bias every arc towards the outside), input rates (the first one relative to the
  previous command), and linear + quadratic slack penalties;
- bounds: ``|v| <= v_max``, ``v >= 0`` at steps whose phase forbids reverse, ``|steer| <= limit_k`` with
  ``limit_k = min(limit now, limit of the phase at t + k dt)`` where "limit now" is
  :meth:`Reference.steer_limit` at the robot's projected along-track position -- so while pushing every step
  of the horizon is held to ``steer_push``, and an upcoming push is anticipated;
- soft collision avoidance with up to ``max_neighbours`` other robots predicted at constant velocity:
  ``||c_k - q_jk||^2 >= d_safe^2 - S_jk`` between body centres (unused slots switched off by a 0/1 parameter,
  so the problem structure never changes).

The NLP is an SX graph handed to an ``nlpsol`` (no MX / Opti overhead per call) and called on numpy memory
(:class:`~pushr.control.casadi_buffer.BufferedFunction`), warm-started from the previous solution re-sampled at
the new time (primal and both multipliers).  The cost is written as a sum of squared residuals plus the slacks'
linear penalty.  ``solver`` (docs/mpc.md has the measurements):

- ``"ipopt"``: interior point with the exact Hessian, the reference (cold starts by a second IPOPT instance);
- ``"sqp"``: CasADi's ``sqpmethod`` with the Gauss-Newton Hessian of the residuals (positive semidefinite; the
  exact one is indefinite where the motion cone binds) and CasADi's active-set QP solver ``qrqp``, iterated to
  convergence (at most ``SQP_WARM_MAX_ITER`` QPs from a warm start): the active set barely changes between
  calls, which an active-set QP exploits and a barrier method cannot;
- ``"sqp-rti"``: the same, one QP per call (real-time iteration): its iterate is used (a violation up to
  ``RTI_MAX_VIOLATION``) and the next call continues from it.

A cold start (the first call, after a failure) runs the solver's own method to convergence.  The returned
command is the first control, clipped to the current limits as a last guard; if the solver fails the previous
solution's control for the current time is used (or a stop), and the failure is reported in
:attr:`NonlinearMPC.diagnostics` as a ``"fallback: <solver status>"`` (the shell's rule:
:mod:`pushr.control.horizon_mpc`; a bug in the problem set-up is not a solver failure and propagates).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from pushr.control.base import CopyWarmUp, Diagnostics, Observation, Stopwatch
from pushr.control.casadi_buffer import BufferedFunction
from pushr.control.horizon import horizon_limits, horizon_reference, predict_neighbours
from pushr.control.horizon_kernel import resample_states, resample_steps
from pushr.control.horizon_mpc import HorizonMPC, HorizonSettings, HorizonSolution
from pushr.control.params import DEFAULT_NLP_SOLVER, NLP_SOLVERS, NLPSolver, NMPCWeights
from pushr.models.pose import wrap_angle, wrap_scalar
from pushr.planning.plan import RobotPlan

if TYPE_CHECKING:
    from typing_extensions import Unpack

SOLVERS = NLP_SOLVERS  # the NLP solvers a formal NMPC offers (module docstring)
# QPs per warm-started SQP call: the Gauss-Newton iteration converges linearly in the multipliers where the
# motion cone binds (20-30 QPs at a push's end, the primal converged after 3); the iterate is used if feasible.
SQP_WARM_MAX_ITER = 10
QP_MAX_ITER = 50  # active-set iterations per QP (qrqp's default 1000 let a degenerate QP cycle for seconds)
RTI_MAX_VIOLATION = 0.05  # m (rad): the largest constraint violation a real-time iteration's iterate may keep
_SINC_HALF_TURN_MAX = 0.5  # rad: largest half-turn per (sub-)arc for the truncated sinc series (error < 3e-8)


# ---- the discrete car model --------------------------------------------------------------------------------


def _sinc_series(h: ca.SX) -> ca.SX:
    """sin(h)/h as a polynomial (exact to < 3e-8 for |h| <= 0.5): smooth at h = 0, unlike sin(h)/h."""
    h2 = h * h
    return 1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0 * (1.0 - h2 / 72.0)))


def _arc_model(x: ca.SX, u: ca.SX, dt: float, wheelbase: float, substeps: int) -> ca.SX:
    """Exact constant-control step: the rear axle moves on an arc of length ``v dt`` and curvature ``tan(steer)/L``.

    The chord of an arc of length d and heading change 2h is ``d sinc(h)`` in the direction ``yaw + h``
    (:mod:`pushr.models.kinematics`); ``substeps`` equal sub-arcs (an exact composition) keep |h| in the range
    where the sinc series is exact.
    """
    d = u[0] * dt / substeps
    half = 0.5 * d * ca.tan(u[1]) / wheelbase
    chord = d * _sinc_series(half)
    for _ in range(substeps):
        x = ca.vertcat(x[0] + chord * ca.cos(x[2] + half), x[1] + chord * ca.sin(x[2] + half), x[2] + 2.0 * half)
    return x


def _rk4_model(x: ca.SX, u: ca.SX, dt: float, wheelbase: float, substeps: int) -> ca.SX:
    """Classic RK4 of ``x' = v cos yaw, y' = v sin yaw, yaw' = v tan(steer) / L`` with ``substeps`` steps."""

    def f(z: ca.SX) -> ca.SX:
        return ca.vertcat(u[0] * ca.cos(z[2]), u[0] * ca.sin(z[2]), u[0] * ca.tan(u[1]) / wheelbase)

    h = dt / substeps
    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def _sqp_options(max_iter: int) -> dict[str, Any]:
    """``sqpmethod``'s options (its Hessian is given apart, ``hess_lag``): each QP by CasADi's active-set ``qrqp``,
    quiet, ``max_iter`` QPs."""
    # A QP capped at QP_MAX_ITER active-set changes still gives the SQP a usable step (measured: a call of 3 SQP
    # iterations took 109 ms with qrqp's default 1000 and 3.6 ms with 50, to the same solution).
    quiet: dict[str, Any] = {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False}
    quiet["max_iter"] = QP_MAX_ITER
    return {
        "qpsol": "qrqp",
        "qpsol_options": quiet,
        "max_iter": max_iter,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
    }


# ---- the controller ------------------------------------------------------------------------------------------


class NonlinearMPC(CopyWarmUp, HorizonMPC):
    """Nonlinear MPC over ``horizon`` steps of ``dt`` seconds (default 12 x 0.125 s = 1.5 s, the paper's horizon).

    ``plan``: this robot's plan; ``weights``: cost weights (:class:`NMPCWeights`); ``collision``: add the soft
    collision constraints with the other robots (``d_safe`` m between body centres, up to ``max_neighbours``
    nearest ones); ``integrator``: ``"arc"`` (exact) or ``"rk4"``; ``solver``: ``"ipopt"``, ``"sqp"`` or
    ``"sqp-rti"`` (module docstring); ``max_iter``: iteration cap per call (IPOPT's, or the SQP's; an unconverged
    but feasible iterate is still used); ``ipopt_options``: overrides of the IPOPT options set in ``_build`` (e.g.
    ``{"tol": 1e-8}``).
    """

    name = "nmpc"
    weights_type = NMPCWeights
    weights: NMPCWeights

    def __init__(
        self,
        plan: RobotPlan,
        *,
        max_iter: int = 40,
        integrator: Literal["arc", "rk4"] = "arc",
        solver: NLPSolver = DEFAULT_NLP_SOLVER,
        ipopt_options: Mapping[str, Any] | None = None,
        **shell: Unpack[HorizonSettings],
    ) -> None:
        super().__init__(plan, **shell)
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
        self.integrator = integrator
        self.solver = solver
        self.max_iter = int(max_iter)
        self._build(dict(ipopt_options or {}))
        self.reset()

    # ---- problem construction -----------------------------------------------------------------------------
    def _build(self, ipopt_options: dict[str, Any]) -> None:
        n, m, w, car = self.horizon, self.max_neighbours, self.weights, self.car
        x, u = ca.SX.sym("x", 3), ca.SX.sym("u", 2)
        half_turn_max = 0.5 * self.car.v_max * self.dt * math.tan(self.car.steer_max) / self.car.wheelbase
        substeps = max(1, math.ceil(half_turn_max / _SINC_HALF_TURN_MAX))
        if self.integrator == "arc":
            x_next = _arc_model(x, u, self.dt, car.wheelbase, substeps)
        elif self.integrator == "rk4":
            x_next = _rk4_model(x, u, self.dt, car.wheelbase, 1)
        else:
            raise ValueError(f"integrator must be 'arc' or 'rk4', got {self.integrator!r}")
        #: The discrete model ``(x (3), u (2)) -> x after dt`` used in the NLP (exposed for tests and analysis).
        self.model = ca.Function("model", [x, u], [x_next], ["x", "u"], ["x_next"])

        X = ca.SX.sym("X", 3, n + 1)
        U = ca.SX.sym("U", 2, n)
        S = ca.SX.sym("S", m, n)
        # Parameters: measured state, previous command, per step the reference (x, y, yaw) at t + (k+1) dt and
        # (v_ref, steer_ff) over interval k, the neighbours' predicted centres at t + (k+1) dt and the slot mask.
        p_x0, p_u = ca.SX.sym("x0", 3), ca.SX.sym("u_prev", 2)
        p_ref = ca.SX.sym("ref", 5, n)
        p_obs = ca.SX.sym("obs", 2 * m, n)
        p_mask = ca.SX.sym("mask", m)
        p_extra = self._extra_parameters()
        P = ca.vertcat(p_x0, p_u, ca.vec(p_ref), ca.vec(p_obs), p_mask, p_extra)
        self._n_par = int(P.shape[0])

        g = [X[:, 0] - p_x0]  # equality rows first (x0, then the dynamics per step), then the collision rows
        g_col = []
        # The cost is a sum of squared residuals per term (tracking, input, rate, slack) plus the slacks' linear
        # penalty: written so, the SQP modes get a Gauss-Newton Hessian (always positive semidefinite).
        residuals: dict[str, list[ca.SX]] = {"tracking": [], "input": [], "rate": [], "slack": []}
        slack_linear = ca.SX(0)
        u_last = p_u
        for k in range(n):
            g.append(X[:, k + 1] - self.model(X[:, k], U[:, k]))
            xk = X[:, k + 1]
            root = math.sqrt(w.terminal if k == n - 1 else 1.0)
            # heading: 2 (1 - cos d) = (2 sin(d / 2))^2
            residuals["tracking"] += [
                root * math.sqrt(w.position) * (xk[0] - p_ref[0, k]),
                root * math.sqrt(w.position) * (xk[1] - p_ref[1, k]),
                root * math.sqrt(w.heading) * 2.0 * ca.sin(0.5 * (xk[2] - p_ref[2, k])),
                math.sqrt(w.speed) * (U[0, k] - p_ref[3, k]),
            ]
            residuals["input"].append(math.sqrt(w.steer) * (U[1, k] - p_ref[4, k]))
            residuals["rate"] += [
                math.sqrt(w.rate_v) * (U[0, k] - u_last[0]),
                math.sqrt(w.rate_steer) * (U[1, k] - u_last[1]),
            ]
            u_last = U[:, k]
            if m:
                cx = xk[0] + self.centre_offset * ca.cos(xk[2])
                cy = xk[1] + self.centre_offset * ca.sin(xk[2])
                for j in range(m):
                    d2 = (cx - p_obs[2 * j, k]) ** 2 + (cy - p_obs[2 * j + 1, k]) ** 2
                    # An unused slot's row is 1 + S >= 0, never active: a row 0 + S >= 0 would duplicate the
                    # bound S >= 0, and an active-set QP stalls on such linearly dependent active rows.
                    g_col.append(p_mask[j] * (d2 - self.d_safe**2) + (1.0 - p_mask[j]) + S[j, k])
                    slack_linear += w.slack_linear * S[j, k]
                    residuals["slack"].append(math.sqrt(w.slack_quadratic) * S[j, k])
            rows, extra_residuals = self._extra_terms(k, xk, U[:, k], p_ref[:, k], p_extra)
            g_col.extend(rows)  # after step k's collision rows: the rows stay step-major (see _initial_guess)
            residuals["tracking"] += extra_residuals
        wvec = ca.vertcat(ca.vec(X), ca.vec(U), ca.vec(S))
        gvec = ca.vertcat(*g, *g_col)
        self._nw = int(wvec.shape[0])
        self._nx, self._nu, self._ns = 3 * (n + 1), 2 * n, m * n
        self._n_eq = 3 * (n + 1)
        # Bounds: states free, speeds up to v_max (the lower speed and the steering bounds are set per call),
        # slacks >= 0.
        self._lbx = np.concatenate([np.full(self._nx, -np.inf), np.zeros(self._nu), np.zeros(self._ns)])
        self._ubx = np.concatenate([np.full(self._nx, np.inf), np.zeros(self._nu), np.full(self._ns, np.inf)])
        self._ubx[self._nx : self._nx + self._nu : 2] = car.v_max
        self._lbg = np.concatenate([np.zeros(self._n_eq), np.zeros(len(g_col))])
        self._ubg = np.concatenate([np.zeros(self._n_eq), np.full(len(g_col), np.inf)])
        r = ca.vertcat(*(r for group in residuals.values() for r in group))
        terms = [ca.sumsqr(ca.vertcat(*group)) if group else ca.SX(0) for group in residuals.values()]
        terms[3] += slack_linear
        self._terms = BufferedFunction(ca.Function("terms", [wvec, P], [ca.vertcat(*terms)]))
        common: dict[str, Any] = {"print_time": False, "error_on_fail": False}
        ipopt_common: dict[str, Any] = {
            "print_level": 0,
            "sb": "yes",
            "max_iter": self.max_iter,
            "tol": 1e-6,
            "acceptable_tol": 1e-4,
            "acceptable_iter": 5,
            "mu_strategy": "adaptive",
            "linear_solver": "mumps",
        }
        # Warm starts (primal and multipliers of the previous solution) only help IPOPT when the barrier
        # starts small and the initial point is not pushed back into the interior.
        ipopt_warm = ipopt_common | {
            "warm_start_init_point": "yes",
            "warm_start_bound_push": 1e-6,
            "warm_start_bound_frac": 1e-6,
            "warm_start_slack_bound_push": 1e-6,
            "warm_start_slack_bound_frac": 1e-6,
            "warm_start_mult_bound_push": 1e-6,
            "mu_init": 1e-3,
        }
        nlp = {"x": wvec, "p": P, "f": ca.sumsqr(r) + slack_linear, "g": gvec}
        if self.solver == "ipopt":
            warm = ca.nlpsol("nmpc", "ipopt", nlp, common | {"ipopt": ipopt_warm | ipopt_options})
            # Without multipliers (first call, after a failure) a warm-start configuration would start from zero
            # duals and a tiny barrier, which IPOPT handles badly: a second instance with the default start.
            cold = ca.nlpsol("nmpc_cold", "ipopt", nlp, common | {"ipopt": ipopt_common | ipopt_options})
        else:
            # Warm-started SQP: from the previous solution (primal and multipliers, re-sampled) the active set
            # barely changes between calls, which an active-set QP exploits and a barrier method cannot.  Its
            # cold start is an SQP too: an interior point's multipliers (tiny but non-zero on inactive bounds,
            # and from a differently regularized problem) made the next warm-started QPs cycle for seconds.
            # The Hessian is Gauss-Newton's, 2 J_r' J_r of the residuals (the constraints' curvature left out): the
            # exact one is indefinite where the motion cone binds (pushing_nmpc), and the QP then stalls.
            lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", gvec.shape[0])
            j_r = ca.jacobian(r, wvec)
            hess = ca.Function("nlp_hess_l", [wvec, P, lam_f, lam_g], [2.0 * lam_f * (j_r.T @ j_r)])
            warm_iter = 1 if self.solver == "sqp-rti" else min(self.max_iter, SQP_WARM_MAX_ITER)
            warm = ca.nlpsol("nmpc_sqp", "sqpmethod", nlp, common | _sqp_options(warm_iter) | {"hess_lag": hess})
            cold = ca.nlpsol(
                "nmpc_sqp_cold", "sqpmethod", nlp, common | _sqp_options(self.max_iter) | {"hess_lag": hess}
            )
        self._solver, self._solver_cold = BufferedFunction(warm), BufferedFunction(cold)

    # ---- extension points (pushr.control.pushing_nmpc) ------------------------------------------------------------
    def _extra_parameters(self) -> ca.SX:
        """Extra NLP parameters (a column; none here)."""
        return ca.SX(0, 1)

    def _extra_terms(
        self, k: int, x_next: ca.SX, u: ca.SX, ref: ca.SX, params: ca.SX
    ) -> tuple[list[ca.SX], list[ca.SX]]:
        """Extra rows ``>= 0`` and cost residuals (the cost is their sum of squares, added to the tracking term)
        of step ``k`` (state after the step, its control, its reference column (x, y, yaw, v_ref, steer_ff));
        every step must return the same number of rows.  None here."""
        return [], []

    def _extra_parameter_values(self, obs: Observation, t: float, s_now: float | None = None) -> NDArray[np.float64]:
        """Values of :meth:`_extra_parameters` for the call at time ``t`` (s), the robot ``s_now`` (m) along its
        path (None: unknown)."""
        return np.zeros(0)

    # ---- state between calls ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the previous solution (the next call is cold-started)."""
        super().reset()
        self._prev_w: NDArray[np.float64] | None = None
        self._prev_lam_x: NDArray[np.float64] | None = None
        self._prev_lam_g: NDArray[np.float64] | None = None

    def _split(self, wv: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        n, m = self.horizon, self.max_neighbours
        xs = wv[: self._nx].reshape(n + 1, 3)
        us = wv[self._nx : self._nx + self._nu].reshape(n, 2)
        ss = wv[self._nx + self._nu :].reshape(n, m)
        return xs, us, ss

    # ---- per-call problem data -----------------------------------------------------------------------------
    def _reference(
        self, t: float, s_now: float | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Reference poses (N+1, 3) at t + k dt, signed speeds (N,) and feed-forward steering (N,) per interval."""
        return horizon_reference(self.reference, t, self.horizon, self.dt, s_now)

    def _limits(self, t: float, s_now: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per interval k: steering limit (rad) and minimum speed (m/s)."""
        return horizon_limits(self.reference, self._step_steer, self._step_reverse, t, s_now, self.horizon, self.dt)

    def _neighbours(self, obs: Observation) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Predicted centres of the nearest neighbours, (N, 2 m) at t + (k+1) dt, and the slot mask (m,)."""
        pred, mask = predict_neighbours(obs, self.horizon, self.dt, self.max_neighbours, self.centre_offset)
        return pred.reshape(self.horizon, 2 * self.max_neighbours), mask

    def _initial_guess(
        self,
        t: float,
        pose: NDArray[np.float64],
        ref_poses: NDArray[np.float64],
        v_ref: NDArray[np.float64],
        steer_ff: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, NDArray[np.float64] | None]:
        """Primal (and dual) start: the previous solution re-sampled at t + k dt, or the reference when cold.

        The controller runs faster than the horizon's step (50 Hz vs 8 Hz), so "shift by one step" would be
        wrong; states are interpolated linearly at the new times, controls, slacks and multipliers are taken
        from the interval that contains each new time.
        """
        n, m, nx, nu = self.horizon, self.max_neighbours, self._nx, self._nu
        if self._prev_w is not None and self._prev_t is not None and 0.0 <= t - self._prev_t < n * self.dt:
            shift = (t - self._prev_t) / self.dt  # the new grid starts this many old steps later
            prev, w0 = self._prev_w, np.empty(self._nw)
            resample_states(shift, prev[:nx].reshape(n + 1, 3), w0[:nx].reshape(n + 1, 3))
            resample_steps(shift, prev[nx : nx + nu].reshape(n, 2), w0[nx : nx + nu].reshape(n, 2))
            resample_steps(shift, prev[nx + nu :].reshape(n, m), w0[nx + nu :].reshape(n, m))
            lam_x, lam_g = self._prev_lam_x, self._prev_lam_g
            if lam_x is None or lam_g is None:
                return w0, None, None
            # The states' bound multipliers stay (they are zero: the states are unbounded); per step the rest.
            lx = lam_x.copy()
            resample_steps(shift, lam_x[nx : nx + nu].reshape(n, 2), lx[nx : nx + nu].reshape(n, 2))
            resample_steps(shift, lam_x[nx + nu :].reshape(n, m), lx[nx + nu :].reshape(n, m))
            # Rows: x0 (3), then per step 3 dynamics rows; the per-step inequality rows follow.
            lg = lam_g.copy()
            eq = self._n_eq
            resample_steps(shift, lam_g[3:eq].reshape(n, 3), lg[3:eq].reshape(n, 3))
            resample_steps(shift, lam_g[eq:].reshape(n, -1), lg[eq:].reshape(n, -1))
            return w0, lx, lg
        xs = ref_poses.copy()
        xs[0] = pose
        xs[:, 2] = pose[2] + np.concatenate([[0.0], np.cumsum(wrap_angle(np.diff(xs[:, 2])))])
        us = np.stack([v_ref, steer_ff], -1)
        return np.concatenate([xs.ravel(), us.ravel(), np.zeros(self._ns)]), None, None

    # ---- the control call -------------------------------------------------------------------------------------
    def _shared_in_warm_up(self) -> tuple[object, ...]:
        # The IPOPT solvers: the warm-up's calls run (and so load and set up) these very functions; every call is
        # given its initial guess and multipliers explicitly, so nothing of the warm-up carries over.
        return (self._solver, self._solver_cold, self._terms)

    def _on_failure(self) -> None:
        self._prev_lam_x = self._prev_lam_g = None  # a failed warm start is not repeated: multipliers cold

    def _solve(
        self, obs: Observation, t: float, pose: NDArray[np.float64], s_now: float, diag: Diagnostics
    ) -> tuple[HorizonSolution | None, str]:
        ref_poses, v_ref, steer_ff = self._reference(t, s_now)
        steer_lim, v_min = self._limits(t, s_now)
        self.steer_limits, self.v_min = steer_lim, v_min
        steer_ff = np.clip(steer_ff, -steer_lim, steer_lim)
        obs_pred, mask = self._neighbours(obs)

        w0, lam_x0, lam_g0 = self._initial_guess(t, pose, ref_poses, v_ref, steer_ff)
        # The problem's yaw is unwrapped: put the measured yaw on the branch of the warm start's first heading.
        pose[2] = w0[2] + wrap_scalar(float(pose[2] - w0[2]))
        w0[:3] = pose
        turns = math.floor((pose[2] + math.pi) / (2 * math.pi))
        if turns:  # keep numbers bounded: shift every heading by whole turns (the cost is 2 pi periodic)
            w0[2 : self._nx : 3] -= 2 * math.pi * turns
            pose[2] -= 2 * math.pi * turns
            w0[2] = pose[2]
        ref_yaw = pose[2] + np.cumsum(wrap_angle(np.diff(np.concatenate([[pose[2]], ref_poses[1:, 2]]))))
        ref_par = np.stack([ref_poses[1:, 0], ref_poses[1:, 1], ref_yaw, v_ref, steer_ff], 0)  # (5, N)
        u_prev = (
            np.array([self._prev_cmd.v, self._prev_cmd.steer])
            if self._prev_cmd is not None
            else np.array([float(obs.speed), 0.0])
        )
        p = np.concatenate(
            [pose, u_prev, ref_par.T.ravel(), obs_pred.ravel(), mask, self._extra_parameter_values(obs, t, s_now)]
        )

        nx, nu = self._nx, self._nu
        lbx, ubx = self._lbx, self._ubx  # the constant bounds set in _build; the controls' are this call's
        lbx[nx : nx + nu : 2] = v_min
        lbx[nx + 1 : nx + nu : 2] = -steer_lim
        ubx[nx + 1 : nx + nu : 2] = steer_lim
        w0 = np.clip(w0, lbx, ubx)
        args: dict[str, Any] = {"x0": w0, "p": p, "lbx": lbx, "ubx": ubx, "lbg": self._lbg, "ubg": self._ubg}
        warm = lam_x0 is not None and lam_g0 is not None
        if warm:
            args["lam_x0"], args["lam_g0"] = lam_x0, lam_g0
        solver = self._solver if warm else self._solver_cold
        if p.size != self._n_par or w0.size != self._nw:  # a bug in the set-up above, not a solver failure
            raise ValueError(f"NLP arguments of the wrong size: p {p.size} (expected {self._n_par}), x0 {w0.size}")
        solve_start = Stopwatch()
        try:
            res = solver(**args)
        except RuntimeError as exc:  # the solver's own failure inside the solve (failed solves are statuses otherwise)
            diag.extra.update(solver_ms=solve_start.ms(), s=s_now, warm_start=warm)
            return None, f"{type(exc).__name__}: {exc}"
        solver_ms = solve_start.ms()
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        wv, gv = res["x"].copy(), res["g"]
        violation = float(max(np.max(self._lbg - gv, initial=0.0), np.max(gv - self._ubg, initial=0.0)))
        converged = bool(stats.get("success", False)) or violation < 1e-4
        # A real-time iteration is one QP step by design: its iterate is used, the next call continues from it
        # (a violation up to RTI_MAX_VIOLATION, the linearization's second-order error; beyond it, diverged).
        rti_step = self.solver == "sqp-rti" and warm and status == "Maximum_Iterations_Exceeded"
        accepted = bool(np.all(np.isfinite(wv))) and (converged or (rti_step and violation < RTI_MAX_VIOLATION))
        diag.extra.update(
            iterations=int(stats.get("iter_count", -1)),
            solver_ms=solver_ms,
            violation=violation,
            s=s_now,
            steer_limit=float(steer_lim[0]),
            neighbours=int(mask.sum()),
            warm_start=warm,
            nlp_solver=self.solver,
        )
        if not accepted:
            return None, status
        terms = [float(v) for v in self._terms(i0=wv, i1=p)["o0"]]
        xs, us, ss = self._split(wv)
        self._prev_w = wv
        self._prev_lam_x = res["lam_x"].copy()
        self._prev_lam_g = res["lam_g"].copy()
        costs = dict(zip(("tracking", "input", "rate", "slack"), terms, strict=True))
        return HorizonSolution(xs, us, ss, status, costs), status
