"""A linear time-varying MPC (one convex QP per call, solved by OSQP) tracking the robot's time-indexed plan.

Formulation (the QP's structure is built once per controller; each call only changes numbers):

- decision variables ``z = (X, U, S)``: absolute states ``X_k = (x, y, yaw)`` for k = 0..N (world frame, m, m,
  rad; yaw *unwrapped* on the branch of the measured heading), controls ``U_k = (v, steer)`` for k = 0..N-1
  (m/s, rad), each held for ``dt`` seconds, and with collision avoidance one slack ``S_jk >= 0`` (m) per
  neighbour slot j and step k = 1..N;
- dynamics: the *exact* discrete car (the rear axle moves on an arc, :func:`pushr.models.kinematics.step`),
  linearized per step about a nominal trajectory ``(xbar_k, ubar_k)``:
  ``X_{k+1} = A_k X_k + B_k U_k + c_k`` with ``A_k, B_k`` the analytic Jacobians (:func:`arc_jacobians`) and
  ``c_k = f(xbar_k, ubar_k) - A_k xbar_k - B_k ubar_k``; ``X_0`` is the measured pose;
- the nominal (``linearize="previous"``, the default): the previous solution's controls re-sampled at the new
  times ``t + k dt`` (the interval containing each new time; the last control repeated past its end), clipped
  to the current limits and rolled out *exactly* from the measured pose, so the nominal is dynamically
  consistent and the linearization error is second order in the change of the solution between calls.  With
  ``linearize="reference"`` the nominal is the plan itself (reference poses, signed speeds, feed-forward
  steering): simpler, but worse once the robot is off the plan (e.g. while avoiding another robot, or
  recovering from a 30 cm offset).  The first call (and any call after a reset or a too-old solution) starts
  from the reference controls rolled out from the measured pose, solves, re-linearizes about that solution and
  solves again (two SQP iterations, only then: afterwards the shifted previous solution is a good nominal);
- cost (same terms and weights as :class:`pushr.control.nmpc.NonlinearMPC`, see :class:`LTVWeights`): position
  and heading tracking of the reference poses at ``t + k dt`` (heading as the squared unwrapped difference,
  the quadratic model of the NMPC's ``2 (1 - cos)``), speed tracking of the plan's signed speed ``ds/dt``,
  steering deviation from the plan's feed-forward steering ``atan(L kappa_ref)``, input rates (the first one
  relative to the previously returned command), and linear + quadratic slack penalties;
- bounds: ``|v| <= v_max``, ``v >= 0`` at steps whose phase forbids reverse, ``|steer| <= limit_k`` with
  ``limit_k = min(limit now, limit of the phase at t + k dt)`` (:func:`horizon_limits`, the NMPC's rule), so
  while pushing no step of the horizon may steer more than ``steer_push``;
- soft collision avoidance with up to ``max_neighbours`` nearest other robots, their body centres predicted at
  constant velocity (:func:`predict_neighbours`): the non-convex ``||c_k - q_jk|| >= d_safe`` is replaced by the
  half-plane through the nominal centre ``cbar_k``: ``n_jk^T (c_k - q_jk) >= d_safe - S_jk`` with
  ``n_jk = (cbar_k - q_jk) / ||cbar_k - q_jk||`` and the body centre ``c_k = (x + a cos yaw, y + a sin yaw)``
  linearized in the state about ``xbar_k`` (``a`` the rear axle to body centre distance).  The half-plane is
  a convex inner approximation of the free space around ``q_jk`` (tangent to the disc of radius ``d_safe``
  when ``cbar_k`` is on its boundary), so the linearized constraint is conservative.  A nominal that enters the
  disc may pass *through* it, and normals taken beyond that point face the far side (the constraint would pull
  the robot through the neighbour; in a symmetric 4-robot crossing two robots came within 0.26 m), so with
  ``linearize="previous"`` from the first step whose nominal centre is inside the disc on, the last normal from
  outside it is kept (the current relative direction if the nominal starts inside).  Unused slots keep their
  rows with zero coefficients and an infinite lower bound.

:class:`LTVMPC` writes the QP directly in OSQP's form ``min 1/2 z^T P z + q^T z  s.t.  l <= A z <= u``: ``P`` is
constant (the weights), ``A`` has a fixed sparsity pattern (structural entries are kept even when their value
is zero), and each call only updates ``q, l, u`` and the changing values of ``A`` (written in place at their
CSC positions, found once) and solves, warm-started from the previous primal and dual solution re-sampled at
the new times.  The per-call work around the solve -- linearization, half-planes, the QP data, the warm start,
the projection and the cost terms -- is compiled (:mod:`pushr.control.ltv_kernel`, the numpy formulas' results
bit for bit): as a hundred small numpy operations it cost five times OSQP's update and solve.
:class:`CvxpyLTVMPC` is the same QP written readably in cvxpy (DPP, compiled once), several times slower per
call.

The returned command is the first control (the QP's controls are projected onto their bounds, which OSQP meets
only to its tolerance), clipped to the current limits as a last guard; if OSQP fails (and its iterate is not
usable: "solved", "solved inaccurate" and "maximum iterations reached" with a primal residual < 1e-3 are
accepted) the previous solution's control for the current time is used (or a stop), and the failure is
reported (``"fallback: <status>"``, the shell's rule: :mod:`pushr.control.horizon_mpc`); anything else a call
raises is a bug and propagates.

Diagnostics per call: ``solve_ms`` (the whole call, including the projection, the linearization and the matrix
update), ``status`` (OSQP's or cvxpy's status string; ``"fallback: ..."``), ``cost_terms``
(``tracking`` -- pose and speed --, ``input``, ``rate``, ``slack``) and ``extra``: ``iterations``, ``qp_ms``
(the solve), ``update_ms`` (writing the new data into the solver), ``build_ms`` (reference, limits, nominal,
Jacobians, half-planes), ``setup_ms`` (the one-off setup), ``qp_solves`` (2 on cold starts), ``s`` (m, the
projected along-track position), ``steer_limit`` (rad, now), ``neighbours``, ``max_slack`` (m), ``fallback``
and, for OSQP, ``prim_res`` / ``dual_res``.
"""

from __future__ import annotations

import math
import warnings
from abc import abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import NDArray

from pushr.control import ltv_kernel as kernel
from pushr.control.base import Diagnostics, Observation, Stopwatch
from pushr.control.horizon import horizon_limits, horizon_reference, predict_neighbours
from pushr.control.horizon_mpc import HorizonMPC, HorizonSettings, HorizonSolution
from pushr.control.params import LTVWeights
from pushr.planning.plan import RobotPlan

if TYPE_CHECKING:
    from typing_extensions import Unpack

FloatArray = NDArray[np.float64]


#: OSQP settings of :class:`LTVMPC` (tuned for speed: ~1e-4 accuracy is far below what the car can execute).
OSQP_SETTINGS: dict[str, Any] = {
    "verbose": False,
    "polishing": False,
    "warm_starting": True,
    "eps_abs": 1e-4,
    "eps_rel": 1e-4,
    "max_iter": 400,
    "check_termination": 5,
    "adaptive_rho": True,
}


def arc_rollout(x0: FloatArray, controls: FloatArray, dt: float, wheelbase: float) -> FloatArray:
    """States ``(N+1, 3)`` from ``x0`` under ``controls`` ``(N, 2)`` (exact arcs, yaw *unwrapped*;
    :func:`pushr.models.kinematics.rollout`'s arithmetic, compiled: :func:`pushr.control.ltv_kernel.rollout_into`)."""
    u = np.ascontiguousarray(controls, dtype=np.float64)
    out = np.empty((u.shape[0] + 1, 3))
    kernel.rollout_into(np.ascontiguousarray(x0, dtype=np.float64), u, float(dt), float(wheelbase), out)
    return out


def arc_jacobians(
    states: FloatArray, controls: FloatArray, dt: float, wheelbase: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The exact discrete car ``f(x, u)`` (:func:`pushr.models.kinematics.step`, yaw unwrapped) and its Jacobians.

    ``states`` ``(N, 3)``, ``controls`` ``(N, 2)``; returns ``f`` ``(N, 3)``, ``a02, a12`` ``(N,)`` -- the only
    non-identity entries of ``A = df/dx``, ``d x_next / d yaw`` and ``d y_next / d yaw`` -- and ``B = df/du``
    ``(N, 3, 2)`` (columns ``v`` in m/s and ``steer`` in rad); compiled:
    :func:`pushr.control.ltv_kernel.jacobians_into`.
    """
    u = np.ascontiguousarray(controls, dtype=np.float64)
    n = u.shape[0]
    f, a02, a12, B = np.empty((n, 3)), np.empty(n), np.empty(n), np.empty((n, 3, 2))
    kernel.jacobians_into(
        np.ascontiguousarray(states, dtype=np.float64), u, float(dt), float(wheelbase), f, a02, a12, B
    )
    return f, a02, a12, B


@dataclass
class QPData:
    """One call's numbers of the LTV QP (everything that changes between calls); N steps, m neighbour slots.

    ``x0`` (3,) measured pose; ``ref`` (N, 3) reference poses at ``t + (k+1) dt`` (yaw unwrapped on the branch
    of ``x0``); ``v_ref``, ``steer_ff`` (N,) per interval; ``u_prev`` (2,) previous command; ``v_min``,
    ``steer_lim`` (N,) bounds; dynamics ``X_{k+1} = A_k X_k + B_k U_k + c_k`` with ``A_k = I + a02 e_x e_yaw^T +
    a12 e_y e_yaw^T`` (``a02``, ``a12`` (N,)), ``B`` (N, 3, 2), ``c`` (N, 3); collision rows
    ``col[k, j] . X_{k+1} + S_jk >= col_rhs[k, j]`` (``col`` (N, m, 3), zero for unused slots, ``active``
    (N, m)); the nominal ``x_nom`` (N+1, 3), ``u_nom`` (N, 2); ``neighbours``: how many slots are used;
    ``shift`` (N,): per interval, the previous solution's interval containing its start time (None: no usable
    previous solution).
    """

    x0: FloatArray
    ref: FloatArray
    v_ref: FloatArray
    steer_ff: FloatArray
    u_prev: FloatArray
    v_min: FloatArray
    steer_lim: FloatArray
    a02: FloatArray
    a12: FloatArray
    B: FloatArray
    c: FloatArray
    col: FloatArray
    col_rhs: FloatArray
    active: NDArray[np.bool_]
    x_nom: FloatArray
    u_nom: FloatArray
    neighbours: int
    shift: NDArray[np.int64] | None = None


# ---- the common controller logic -----------------------------------------------------------------------------


class _LTVBase(HorizonMPC):
    """Everything but the QP solve: reference, limits, neighbours, nominal, linearization (the shell's fallback
    and diagnostics: :class:`~pushr.control.horizon_mpc.HorizonMPC`)."""

    name = "ltv-base"
    weights_type = LTVWeights
    weights: LTVWeights

    def __init__(
        self,
        plan: RobotPlan,
        *,
        linearize: Literal["previous", "reference"] = "previous",
        osqp_settings: Mapping[str, Any] | None = None,
        **shell: Unpack[HorizonSettings],
    ) -> None:
        super().__init__(plan, **shell)
        if linearize not in ("previous", "reference"):
            raise ValueError(f"linearize must be 'previous' or 'reference', got {linearize!r}")
        self.linearize = linearize
        # See _problem: hold the half-planes' normals once the nominal enters a neighbour's disc.  Only about the
        # previous solution: the plan (linearize="reference") ignores the neighbours and would hold normals that
        # block the way; there the plain tangent linearization works better.
        self._hold_normals = linearize == "previous"
        self._user_settings = dict(osqp_settings or {})
        self.osqp_settings = OSQP_SETTINGS | self._user_settings
        scale = np.ones(self.horizon)
        scale[-1] = self.weights.terminal
        self._scale = scale  # per step k = 1..N: multiplier of the pose tracking terms
        w = self.weights
        #: The weights as the kernels take them (:func:`pushr.control.ltv_kernel.cost_terms`, ``assemble``).
        self._cost_weights = np.array(
            [w.position, w.heading, w.speed, w.steer, w.rate_v, w.rate_steer, w.slack_linear, w.slack_quadratic],
            dtype=np.float64,
        )
        # Stand-ins for "no previous solution" (the kernels take arrays only).
        self._no_controls = np.zeros((self.horizon, 2))
        self._no_shift = np.zeros(self.horizon, dtype=np.int64)
        self.reset()
        watch = Stopwatch()
        self._build()
        #: Wall-clock time of building the solver (OSQP setup, or cvxpy's compilation), ms.
        self.setup_ms = watch.ms()

    @abstractmethod
    def _build(self) -> None:
        """Set up the solver once (subclasses: OSQP directly, or cvxpy)."""

    # ---- per-call problem data ----------------------------------------------------------------------------------
    def _shift_index(self, t: float) -> NDArray[np.int64] | None:
        """Per new interval k (at ``t + k dt``): the previous solution's interval containing it, or None.

        The controller runs faster than the horizon's step (50 Hz vs 8 Hz), so "shift by one step" would be
        wrong; past the previous horizon's end its last interval is repeated.
        """
        n = self.horizon
        if self._prev_u is None or self._prev_t is None or not 0.0 <= t - self._prev_t < n * self.dt:
            return None
        shift = np.empty(n, dtype=np.int64)
        kernel.shift_index((t - self._prev_t) / self.dt, shift)
        return shift

    def _problem(self, obs: Observation, pose: FloatArray, s_now: float) -> QPData:
        """One call's QP data (:class:`QPData`): the reference, the bounds, the nominal, the linearized dynamics
        and the collision half-planes (compiled: :func:`pushr.control.ltv_kernel.linearize`, ``half_planes``)."""
        n, m, car, t = self.horizon, self.max_neighbours, self.car, float(obs.t)
        ref_poses, v_ref, steer_ff = horizon_reference(self.reference, t, n, self.dt, s_now)
        steer_lim, v_min = horizon_limits(self.reference, self._step_steer, self._step_reverse, t, s_now, n, self.dt)
        if self._prev_cmd is not None:
            u_prev = np.array([self._prev_cmd.v, self._prev_cmd.steer])
        else:
            u_prev = np.array([float(obs.speed) if math.isfinite(obs.speed) else 0.0, 0.0])
        k_old = self._shift_index(t)
        use_previous = self.linearize == "previous" and k_old is not None and self._prev_u is not None
        previous = self._prev_u if use_previous and self._prev_u is not None else self._no_controls
        ref, u_nom, x_nom = np.empty((n, 3)), np.empty((n, 2)), np.empty((n + 1, 3))
        a02, a12, B, c = np.empty(n), np.empty(n), np.empty((n, 3, 2)), np.empty((n, 3))
        kernel.linearize(
            pose,
            ref_poses,
            v_ref,
            steer_ff,
            steer_lim,
            v_min,
            car.v_max,
            previous,
            k_old if k_old is not None else self._no_shift,
            use_previous,
            self.linearize == "reference",
            self.dt,
            car.wheelbase,
            ref,
            u_nom,
            x_nom,
            a02,
            a12,
            B,
            c,
        )
        # Collision half-planes about the nominal centres at steps 1..N (unused slots: zero rows, inactive).
        col, col_rhs, active = np.empty((n, m, 3)), np.empty((n, m)), np.empty((n, m), dtype=np.bool_)
        count = 0
        if m:
            pred, mask = predict_neighbours(obs, n, self.dt, m, self.centre_offset)
            count = kernel.half_planes(
                x_nom, pose, pred, mask, self.centre_offset, self.d_safe, self._hold_normals, col, col_rhs, active
            )
        return QPData(
            pose,
            ref,
            v_ref,
            steer_ff,
            u_prev,
            v_min,
            steer_lim,
            a02,
            a12,
            B,
            c,
            col,
            col_rhs,
            active,
            x_nom,
            u_nom,
            count,
            k_old,
        )

    def _cost_terms(self, d: QPData, xs: FloatArray, us: FloatArray, ss: FloatArray) -> dict[str, float]:
        track, input_, rate, slack = kernel.cost_terms(
            xs, us, ss, d.ref, d.v_ref, d.steer_ff, d.u_prev, self._cost_weights, self._scale
        )
        return {"tracking": track, "input": input_, "rate": rate, "slack": slack}

    # ---- the solve (per subclass) --------------------------------------------------------------------------------
    @abstractmethod
    def _solve_qp(self, d: QPData, diag: Diagnostics) -> tuple[tuple[FloatArray, FloatArray, FloatArray] | None, str]:
        """One QP solve: (states, controls, slacks) or None, and the solver's status."""

    # ---- the control call -------------------------------------------------------------------------------------
    def warm_up(self, obs: Observation) -> None:
        """The first call's compile/load of the numba kernels: the path projection's and the LTV MPC's
        (:mod:`pushr.control.ltv_kernel`, run on ``obs`` as a cold call would, into scratch arrays).  OSQP is set
        up in the constructor; nothing of the controller's state changes (the kernels' results are dropped)."""
        pose = np.asarray(obs.pose, dtype=np.float64).copy()
        s_now = float(self.reference.project(pose[:2], float(self.reference.s_at(float(obs.t))))[0])
        d = self._problem(obs, pose, s_now)
        kernel.shift_index(0.0, np.empty(self.horizon, dtype=np.int64))
        xs, us, ss = self._project(d, d.x_nom, d.u_nom, np.zeros((self.horizon, self.max_neighbours)))
        self._cost_terms(d, xs, us, ss)
        self._warm_up_qp(d)

    def _warm_up_qp(self, d: QPData) -> None:  # noqa: B027 -- an optional hook: the OSQP class compiles its own
        """Hook: compile/load the subclass's own kernels on ``d`` without changing its state."""

    def _project(
        self, d: QPData, xs: FloatArray, us: FloatArray, ss: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """OSQP meets the bounds only to its tolerance (~1e-4): project the controls onto their box and the
        slacks onto ``S >= 0`` (no-ops up to that tolerance), so every predicted control is within the limits."""
        us_out, ss_out = np.empty(us.shape), np.empty(ss.shape)
        kernel.project_controls(us, ss, d.v_min, d.steer_lim, self.car.v_max, us_out, ss_out)
        return xs, us_out, ss_out

    def _solve(
        self, obs: Observation, t: float, pose: FloatArray, s_now: float, diag: Diagnostics
    ) -> tuple[HorizonSolution | None, str]:
        build = Stopwatch()
        d = self._problem(obs, pose, s_now)
        self.steer_limits, self.v_min = d.steer_lim, d.v_min
        diag.extra.update(
            build_ms=build.ms(),
            s=s_now,
            steer_limit=float(d.steer_lim[0]),
            neighbours=d.neighbours,
            linearize=self.linearize,
            qp_solves=1,
        )
        sol, status = self._solve_qp(d, diag)
        if sol is None:
            return None, status
        xs, us, ss = self._project(d, *sol)
        if d.shift is None and self.linearize == "previous":
            # Cold start: the nominal (the plan's controls) may be far from the solution; re-linearize about the
            # solution once and solve again (a second SQP iteration; only on cold starts).
            self._prev_t, self._prev_u = t, us.copy()
            d2 = self._problem(obs, pose, s_now)
            first_extra = dict(diag.extra)
            sol2, status2 = self._solve_qp(d2, diag)
            if sol2 is not None:
                d, (xs, us, ss), status = d2, self._project(d2, *sol2), status2
                diag.extra["qp_solves"] = 2
                for key in ("iterations", "qp_ms", "update_ms"):  # totals over both solves
                    diag.extra[key] += first_extra[key]
            else:  # keep the first solution (and its diagnostics)
                diag.extra = first_extra
        return HorizonSolution(xs, us, ss, status, self._cost_terms(d, xs, us, ss)), status


# ---- OSQP, directly ---------------------------------------------------------------------------------------------


class LTVMPC(_LTVBase):
    """Linear time-varying MPC over ``horizon`` steps of ``dt`` seconds (default 12 x 0.125 s = 1.5 s), one OSQP QP
    per call (see the module docstring for the formulation).

    ``plan``: this robot's plan; ``weights``: cost weights (:class:`LTVWeights`); ``collision``: add the soft
    linearized collision constraints with the other robots (``d_safe`` m between body centres, up to
    ``max_neighbours`` nearest ones); ``linearize``: ``"previous"`` (the previous solution shifted in time and
    rolled out from the measured pose; default, tracks best) or ``"reference"`` (the plan); ``osqp_settings``:
    overrides of :data:`OSQP_SETTINGS` (e.g. ``{"eps_abs": 1e-7}``).

    The QP (``z = (X (3(N+1)), U (2N), S (mN))``; constraint rows: ``X_0`` (3), dynamics (3N), input bounds (2N),
    slack bounds (mN), collision half-planes (mN)) is set up once in the constructor; each call updates
    ``q, l, u`` and the values of ``A`` (``P`` is constant) and solves warm-started.
    """

    name = "ltv"
    _last_xy: tuple[FloatArray, FloatArray] | None  # the latest accepted primal and dual solution

    def _build(self) -> None:
        n, m, w = self.horizon, self.max_neighbours, self.weights
        nx, nu, ns = 3 * (n + 1), 2 * n, m * n
        self._nx, self._nu, self._ns = nx, nu, ns
        nz = nx + nu + ns
        k = np.arange(n)
        i3 = np.arange(3)
        i2 = np.arange(2)
        jm = np.arange(m)
        r_dyn, r_u = 3, 3 + 3 * n
        r_s = r_u + 2 * n
        r_c = r_s + ns
        n_rows = r_c + ns
        self._rows = (r_dyn, r_u, r_s, r_c, n_rows)

        # ---- A: blocks of COO entries, in a fixed order; the ``var`` blocks change per call.
        def grid(*arrays: NDArray[np.int64]) -> list[NDArray[np.int64]]:
            return [a.ravel() for a in np.meshgrid(*arrays, indexing="ij")]

        kk, ii = grid(k, i3)
        dyn_row = r_dyn + 3 * kk + ii
        kb, ib, jb = grid(k, i3, i2)
        ku, ju = grid(k, i2)
        ks, js = grid(k, jm)
        kc, jc, ic = grid(k, jm, i3)
        blocks: list[tuple[str, NDArray[np.int64], NDArray[np.int64], float]] = [
            ("x0", i3, i3, 1.0),
            ("next", dyn_row, 3 * (kk + 1) + ii, 1.0),
            ("diag", dyn_row, 3 * kk + ii, -1.0),
            ("a02", r_dyn + 3 * k, 3 * k + 2, np.nan),
            ("a12", r_dyn + 3 * k + 1, 3 * k + 2, np.nan),
            ("B", r_dyn + 3 * kb + ib, nx + 2 * kb + jb, np.nan),
            ("u", r_u + 2 * ku + ju, nx + 2 * ku + ju, 1.0),
            ("s", r_s + m * ks + js, nx + nu + m * ks + js, 1.0),
            ("cs", r_c + m * ks + js, nx + nu + m * ks + js, 1.0),
            ("col", r_c + m * kc + jc, 3 * (kc + 1) + ic, np.nan),
        ]
        rows = np.concatenate([b[1] for b in blocks]).astype(np.int64)
        cols = np.concatenate([b[2] for b in blocks]).astype(np.int64)
        coo_vals = np.concatenate([np.full(len(b[1]), b[3]) for b in blocks])
        spans: dict[str, slice] = {}
        start = 0
        for name, r, _, _ in blocks:
            spans[name] = slice(start, start + len(r))
            start += len(r)
        nnz = len(rows)
        # CSC of the pattern; its data holds "1 + COO index" so the map from COO entries to CSC data is exact.
        A = sp.csc_matrix((np.arange(1, nnz + 1, dtype=float), (rows, cols)), shape=(n_rows, nz))
        A.sort_indices()
        if A.nnz != nnz:
            raise AssertionError("duplicate entries in the constraint pattern")
        perm = A.data.astype(np.int64) - 1  # CSC position -> COO index
        csc_of = np.empty(nnz, dtype=np.int64)
        csc_of[perm] = np.arange(nnz)  # COO index -> CSC position
        # Where the kernel writes the changing values (:func:`pushr.control.ltv_kernel.assemble`).
        self._pos_a02 = csc_of[spans["a02"]]
        self._pos_a12 = csc_of[spans["a12"]]
        self._pos_B = csc_of[spans["B"]].reshape(n, 3, 2)
        self._pos_col = csc_of[spans["col"]].reshape(n, m, 3)
        self._row_starts = np.array([r_dyn, r_u, r_s, r_c], dtype=np.int64)
        # entries not yet computed get 1.0 for OSQP's setup: any nonzero keeps them in the sparsity pattern
        coo_vals[np.isnan(coo_vals)] = 1.0
        self._ax = coo_vals[perm]  # A's values in CSC order, updated in place per call
        A.data = self._ax.copy()
        self._A = A  # the pattern OSQP was set up with (its values: the setup's)
        self._z0 = np.empty(nz)  # the warm start, written per call
        self._y0 = np.empty(n_rows)

        # ---- P (constant, upper triangle): pose tracking, speed, steering, rates, slack.
        diag = np.zeros(nz)
        scale = self._scale
        diag[3:nx:3] = 2.0 * w.position * scale
        diag[4:nx:3] = 2.0 * w.position * scale
        diag[5:nx:3] = 2.0 * w.heading * scale
        rate_count = np.full(n, 2.0)
        rate_count[-1] = 1.0
        diag[nx : nx + nu : 2] = 2.0 * (w.speed + w.rate_v * rate_count)
        diag[nx + 1 : nx + nu : 2] = 2.0 * (w.steer + w.rate_steer * rate_count)
        diag[nx + nu :] = 2.0 * w.slack_quadratic
        p_rows = [np.arange(nz)]
        p_cols = [np.arange(nz)]
        p_vals = [diag]
        if n > 1:
            for j, wr in ((0, w.rate_v), (1, w.rate_steer)):
                idx = nx + 2 * np.arange(n - 1) + j
                p_rows.append(idx)
                p_cols.append(idx + 2)
                p_vals.append(np.full(n - 1, -2.0 * wr))
        P = sp.csc_matrix((np.concatenate(p_vals), (np.concatenate(p_rows), np.concatenate(p_cols))), shape=(nz, nz))
        P.sort_indices()
        self._P = P

        # ---- constant parts of q, l, u.
        self._q = np.zeros(nz)
        self._q[nx + nu :] = w.slack_linear
        self._l = np.zeros(n_rows)
        self._u = np.zeros(n_rows)
        self._l[r_s:r_c] = 0.0
        self._u[r_s:r_c] = np.inf
        self._l[r_c:] = -np.inf
        self._u[r_c:] = np.inf
        self._u[r_u:r_s:2] = self.car.v_max
        self._l[r_u:r_s:2] = -self.car.v_max
        self._l[r_u + 1 : r_s : 2] = -self.car.steer_max
        self._u[r_u + 1 : r_s : 2] = self.car.steer_max
        self._solver = osqp.OSQP()
        self._solver.setup(P, self._q, A, self._l, self._u, **self.osqp_settings)

    def _solve_qp(self, d: QPData, diag: Diagnostics) -> tuple[tuple[FloatArray, FloatArray, FloatArray] | None, str]:
        watch = Stopwatch()
        n, m = self.horizon, self.max_neighbours
        nx, nu = self._nx, self._nu
        q, lo, up, ax = self._q, self._l, self._u, self._ax
        self._assemble(d, q, lo, up, ax)
        solver = self._solver
        solver.update(q=q, l=lo, u=up, Ax=ax)
        if self._last_xy is not None and d.shift is not None:
            solver.warm_start(*self._shifted_warm_start(d))
        update_ms = watch.ms()
        qp = Stopwatch()
        res = solver.solve(raise_error=False)
        qp_ms = qp.ms()
        info = res.info
        status = str(info.status)
        x = res.x
        diag.extra.update(
            iterations=int(info.iter),
            qp_ms=qp_ms,
            update_ms=update_ms,
            setup_ms=self.setup_ms,
            prim_res=float(info.prim_res),
            dual_res=float(info.dual_res),
        )
        ok = info.status_val in (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE) or (
            info.status_val == osqp.SolverStatus.OSQP_MAX_ITER_REACHED and float(info.prim_res) < 1e-3
        )
        if x is None or not ok or not np.all(np.isfinite(x)):
            self._last_xy = None
            return None, status
        self._last_xy = (x.copy(), res.y.copy())
        xs = x[:nx].reshape(n + 1, 3)
        us = x[nx : nx + nu].reshape(n, 2)
        ss = x[nx + nu :].reshape(n, m)
        return (xs.copy(), us.copy(), ss.copy()), status

    def reset(self) -> None:
        """Forget the previous solution: the next call linearizes about the reference and OSQP starts from zero."""
        super().reset()
        self._last_xy = None
        if hasattr(self, "_solver"):
            self._cold_start()

    def _cold_start(self) -> None:
        self._solver.warm_start(x=np.zeros(self._P.shape[0]), y=np.zeros(len(self._l)))

    def _assemble(self, d: QPData, q: FloatArray, lo: FloatArray, up: FloatArray, ax: FloatArray) -> None:
        """Write ``d`` into OSQP's ``q``, ``l``, ``u`` and ``A``'s CSC values ``ax`` (the changing entries only)."""
        kernel.assemble(
            d.x0,
            d.ref,
            d.v_ref,
            d.steer_ff,
            d.u_prev,
            d.v_min,
            d.steer_lim,
            d.a02,
            d.a12,
            d.B,
            d.c,
            d.col,
            d.col_rhs,
            d.active,
            self._cost_weights,
            self._scale,
            self._row_starts,
            self._pos_a02,
            self._pos_a12,
            self._pos_B,
            self._pos_col,
            q,
            lo,
            up,
            ax,
        )

    def _warm_up_qp(self, d: QPData) -> None:
        """Compile/load :func:`~pushr.control.ltv_kernel.assemble` and ``shifted_warm_start`` on scratch copies."""
        self._assemble(d, self._q.copy(), self._l.copy(), self._u.copy(), self._ax.copy())
        shift = np.zeros(self.horizon, dtype=np.int64)
        x, y = np.zeros_like(self._z0), np.zeros_like(self._y0)
        kernel.shifted_warm_start(
            x, y, shift, self.max_neighbours, d.x0, d.x_nom, False, self.dt, self.car.wheelbase, x.copy(), y.copy()
        )

    def _shifted_warm_start(self, d: QPData) -> tuple[FloatArray, FloatArray]:
        """Primal and dual start: the previous solution re-sampled at the new times ``t + k dt``.

        Primal: the nominal states (the shifted controls rolled out from the measured pose, i.e. on the
        measured heading's yaw branch), the shifted controls and slacks; dual: every time-indexed row's
        multiplier taken from the previous interval containing the new time (compiled:
        :func:`pushr.control.ltv_kernel.shifted_warm_start`; the arrays returned are this object's, rewritten
        by the next call).
        """
        assert self._last_xy is not None and d.shift is not None
        x, y = self._last_xy
        kernel.shifted_warm_start(
            x,
            y,
            d.shift,
            self.max_neighbours,
            d.x0,
            d.x_nom,
            self.linearize == "reference",
            self.dt,
            self.car.wheelbase,
            self._z0,
            self._y0,
        )
        return self._z0, self._y0

    def _on_failure(self) -> None:
        # A failed iterate is not a good warm start: restart OSQP from zero.
        self._last_xy = None
        self._cold_start()


# ---- the same QP in cvxpy ---------------------------------------------------------------------------------------


class CvxpyLTVMPC(_LTVBase):
    """The readable version of :class:`LTVMPC`: the same QP written in cvxpy with ``cp.Parameter``s.

    Same constructor, reference, limits, nominal trajectory, linearization and fallback as :class:`LTVMPC`; the
    QP is DPP-compliant (every parameter enters affinely and multiplies only parameter-free expressions), so
    cvxpy compiles it once and each call only maps the parameter values into OSQP's data (solved by OSQP through
    cvxpy, warm-started).  Unused neighbour slots have zero coefficients and a zero right-hand side (``S_jk >= 0``,
    redundant).  Several times slower per call than :class:`LTVMPC` (cvxpy's parameter mapping and checks),
    which it exists to validate.
    """

    name = "ltv-cvxpy"

    def _build(self) -> None:
        import cvxpy as cp

        n, m, w, car = self.horizon, self.max_neighbours, self.weights, self.car
        X = cp.Variable((3, n + 1), name="X")
        U = cp.Variable((2, n), name="U")
        par = {
            "x0": cp.Parameter(3, name="x0"),
            "ref": cp.Parameter((3, n), name="ref"),
            "v_ref": cp.Parameter(n, name="v_ref"),
            "steer_ff": cp.Parameter(n, name="steer_ff"),
            "u_prev": cp.Parameter(2, name="u_prev"),
            "v_min": cp.Parameter(n, name="v_min"),
            "steer_lim": cp.Parameter(n, nonneg=True, name="steer_lim"),
            "a02": cp.Parameter(n, name="a02"),
            "a12": cp.Parameter(n, name="a12"),
            "B": cp.Parameter((6, n), name="B"),  # rows (state i, input j) -> 2 i + j
            "c": cp.Parameter((3, n), name="c"),
        }
        root = np.sqrt(self._scale)
        track = (
            w.position * cp.sum_squares(cp.multiply(root, X[0, 1:] - par["ref"][0]))
            + w.position * cp.sum_squares(cp.multiply(root, X[1, 1:] - par["ref"][1]))
            + w.heading * cp.sum_squares(cp.multiply(root, X[2, 1:] - par["ref"][2]))
            + w.speed * cp.sum_squares(U[0] - par["v_ref"])
        )
        input_ = w.steer * cp.sum_squares(U[1] - par["steer_ff"])
        rate = w.rate_v * cp.square(U[0, 0] - par["u_prev"][0]) + w.rate_steer * cp.square(U[1, 0] - par["u_prev"][1])
        if n > 1:
            rate += w.rate_v * cp.sum_squares(cp.diff(U[0])) + w.rate_steer * cp.sum_squares(cp.diff(U[1]))
        B = par["B"]
        xk, yk, wk = X[0, :-1], X[1, :-1], X[2, :-1]
        cons = [
            X[:, 0] == par["x0"],
            X[0, 1:]
            == xk + cp.multiply(par["a02"], wk) + cp.multiply(B[0], U[0]) + cp.multiply(B[1], U[1]) + par["c"][0],
            X[1, 1:]
            == yk + cp.multiply(par["a12"], wk) + cp.multiply(B[2], U[0]) + cp.multiply(B[3], U[1]) + par["c"][1],
            X[2, 1:] == wk + cp.multiply(B[4], U[0]) + cp.multiply(B[5], U[1]) + par["c"][2],
            U[0] >= par["v_min"],
            U[0] <= car.v_max,
            U[1] >= -par["steer_lim"],
            U[1] <= par["steer_lim"],
        ]
        slack: Any = 0.0
        self._S = None
        if m:
            S = cp.Variable((m, n), name="S")
            self._S = S
            par["col"] = cp.Parameter((3 * m, n), name="col")  # rows (slot j, state i) -> 3 j + i
            par["col_rhs"] = cp.Parameter((m, n), name="col_rhs")
            cons.append(S >= 0)
            col = par["col"]
            for j in range(m):
                lhs = (
                    cp.multiply(col[3 * j], X[0, 1:])
                    + cp.multiply(col[3 * j + 1], X[1, 1:])
                    + cp.multiply(col[3 * j + 2], X[2, 1:])
                    + S[j]
                )
                cons.append(lhs >= par["col_rhs"][j])
            slack = w.slack_linear * cp.sum(S) + w.slack_quadratic * cp.sum_squares(S)
        self._X, self._U, self._par = X, U, par
        self._problem_cp = cp.Problem(cp.Minimize(track + input_ + rate + slack), cons)
        if not self._problem_cp.is_dpp():  # pragma: no cover - a construction bug
            raise AssertionError("the LTV QP is not DPP")
        # cvxpy's reformulated QP (extra variables for the squares) converges more slowly in OSQP: allow more
        # iterations unless the caller chose a cap.
        opts = dict(self.osqp_settings)
        opts["max_iter"] = self._user_settings.get("max_iter", 4000)
        opts.pop("warm_starting", None)
        self._solve_opts = opts

    def _solve_qp(self, d: QPData, diag: Diagnostics) -> tuple[tuple[FloatArray, FloatArray, FloatArray] | None, str]:
        import cvxpy as cp

        watch = Stopwatch()
        n, m, par = self.horizon, self.max_neighbours, self._par
        par["x0"].value = d.x0
        par["ref"].value = d.ref.T
        par["v_ref"].value = d.v_ref
        par["steer_ff"].value = d.steer_ff
        par["u_prev"].value = d.u_prev
        par["v_min"].value = d.v_min
        par["steer_lim"].value = d.steer_lim
        par["a02"].value = d.a02
        par["a12"].value = d.a12
        par["B"].value = d.B.reshape(n, 6).T
        par["c"].value = d.c.T
        if m:
            par["col"].value = d.col.reshape(n, 3 * m).T
            par["col_rhs"].value = np.where(d.active, d.col_rhs, 0.0).T
        update_ms = watch.ms()
        qp = Stopwatch()
        prob = self._problem_cp
        try:
            with warnings.catch_warnings():  # "solution may be inaccurate": reported as the status instead
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver=cp.OSQP, warm_start=True, **self._solve_opts)
        except cp.error.SolverError as exc:
            diag.extra.update(qp_ms=qp.ms(), update_ms=update_ms, setup_ms=self.setup_ms, iterations=-1)
            return None, f"solver error: {exc}"
        qp_ms = qp.ms()
        stats = prob.solver_stats
        status = str(prob.status)
        diag.extra.update(
            iterations=int(stats.num_iters) if stats is not None and stats.num_iters is not None else -1,
            qp_ms=qp_ms,
            update_ms=update_ms,
            setup_ms=self.setup_ms,
        )
        X, U = self._X.value, self._U.value
        if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or X is None or U is None:
            return None, status
        xs = np.asarray(X, dtype=float).T.copy()
        us = np.asarray(U, dtype=float).T.copy()
        ss = np.asarray(self._S.value, dtype=float).T.copy() if self._S is not None else np.zeros((n, 0))
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(us)) and np.all(np.isfinite(ss))):
            return None, status
        return (xs, us, ss), status
