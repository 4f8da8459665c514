"""The compiled cores of :mod:`pushr.control.ltv_mpc`: linearization, half-planes, QP data, warm start, costs.

Written with numpy, one LTV-MPC call made about a hundred small array operations (rollout, Jacobians, the
collision half-planes, the QP vectors and the constraint matrix's values, the shifted warm start, the cost
terms); their per-call overhead (about 0.7 ms on the bench machine, 2-core VM) was five times OSQP's own
update and solve.  These loops do the same arithmetic, operation for operation and in the same order
(numba, cached on disk after the first compilation), so their results are the numpy formulas' bit for bit:
``np.sinc``, ``np.clip`` and ``np.einsum``'s three-term order are written out as numpy computes them, sums use
numpy's pairwise order (:func:`numpy_sum`), and ``sin``/``cos``/``tan``/``pow``/``hypot`` are the C library's
in numba as in numpy on the bench machine (numpy may use SIMD versions of its own on other CPUs: then they
differ by rounding; tests/test_ltv_kernel.py).

Frames and units: world frame; states ``(x, y, yaw)`` of the rear axle (m, m, rad, yaw unwrapped), controls
``(v, steer)`` (m/s, rad) held for ``dt`` seconds; ``N`` steps, ``m`` neighbour slots.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from pushr.control.path_kernel import wrap

_EPS = float(np.finfo(np.float64).eps)  # np.sinc's stand-in for a zero argument
_DSINC_SERIES = 1e-3  # |h| below which d sinc / dh is its series (the closed form cancels)


# ---- scalar helpers (numpy's arithmetic, bit for bit) ------------------------------------------------------------


@njit(cache=True, nogil=True)
def sinc(h: float) -> float:
    """``sin(h) / h`` (1 at 0) as ``np.sinc(h / pi)`` computes it: ``y = pi (h / pi)``, eps for a zero ``y``."""
    y = math.pi * (h / math.pi)
    if y == 0.0:
        y = _EPS
    return math.sin(y) / y


@njit(cache=True, nogil=True)
def dsinc(h: float) -> float:
    """d/dh of ``sin(h) / h``: ``(h cos h - sin h) / h^2``, its series ``-h/3 + h^3/30`` below ``|h| < 1e-3``."""
    if abs(h) < _DSINC_SERIES:
        return -h / 3.0 + math.pow(h, 3.0) / 30.0
    return (h * math.cos(h) - math.sin(h)) / (h * h)


@njit(cache=True, nogil=True)
def clip(x: float, lo: float, hi: float) -> float:
    """``np.clip(x, lo, hi)`` of one value: ``min(max(x, lo), hi)`` with numpy's comparisons (NaN kept)."""
    y = x if (x > lo or x != x) else lo
    return y if (y < hi or y != y) else hi


@njit(cache=True, nogil=True)
def _pairwise_block(a: NDArray[np.float64], lo: int, n: int) -> float:
    """numpy's pairwise sum of ``a[lo : lo + n]``, ``n <= 128``: sequential below 8 terms, else eight
    interleaved accumulators combined as a tree, then the remainder added in order."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r = np.empty(8)
    for j in range(8):
        r[j] = a[lo + j]
    i = 8
    while i < n - (n % 8):
        for j in range(8):
            r[j] += a[lo + i + j]
        i += 8
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True, nogil=True)
def _split(n: int) -> int:
    """The length of the left half numpy's pairwise sum takes of ``n > 128`` terms (a multiple of 8)."""
    half = n // 2
    return half - half % 8


@njit(cache=True, nogil=True)
def numpy_sum(a: NDArray[np.float64]) -> float:
    """``np.sum`` of a contiguous 1-D array (a C-ordered array's entries, as numpy reads them) in numpy's order:
    blocks of at most 128 terms (:func:`_pairwise_block`), longer runs split in two and the halves' sums added.
    The split is walked with an explicit stack: numba cannot load a recursive function from its on-disk cache
    (it crashed)."""
    flat = a
    n = flat.size
    if n <= 128:
        return _pairwise_block(flat, 0, n)
    depth = 64  # > log2 of any array's length
    f_lo, f_n = np.empty(depth, np.int64), np.empty(depth, np.int64)
    f_left, f_right_pending = np.empty(depth), np.empty(depth, np.bool_)
    top = 0
    f_lo[0], f_n[0], f_right_pending[0] = 0, n, False
    result = 0.0
    while top >= 0:
        lo, cnt = f_lo[top], f_n[top]
        if cnt > 128:  # descend into the left half
            top += 1
            f_lo[top], f_n[top], f_right_pending[top] = lo, _split(cnt), False
            continue
        result = _pairwise_block(flat, lo, cnt)
        top -= 1
        while top >= 0:  # hand the sum up: a left half waits for its right half, a right half completes
            if not f_right_pending[top]:
                f_left[top], f_right_pending[top] = result, True
                half = _split(f_n[top])
                top += 1
                f_lo[top], f_n[top], f_right_pending[top] = f_lo[top - 1] + half, f_n[top - 1] - half, False
                break
            result = f_left[top] + result
            top -= 1
    return result


# ---- the model ---------------------------------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def rollout_into(
    x0: NDArray[np.float64], controls: NDArray[np.float64], dt: float, wheelbase: float, out: NDArray[np.float64]
) -> None:
    """States ``out`` ``(N+1, 3)`` from ``x0`` under ``controls`` ``(N, 2)``: exact arcs, yaw unwrapped
    (:func:`pushr.models.kinematics.rollout` with ``wrap_yaw=False``: cumulative sums added to ``x0``)."""
    yaw0 = x0[2]
    out[0, 0] = x0[0]
    out[0, 1] = x0[1]
    out[0, 2] = yaw0
    sum_turn = sum_x = sum_y = 0.0
    before = yaw0  # the heading the step starts from
    for k in range(controls.shape[0]):
        distance = controls[k, 0] * dt
        turn = distance * math.tan(controls[k, 1]) / wheelbase
        chord = distance * sinc(0.5 * turn)
        direction = before + 0.5 * turn
        dx = chord * math.cos(direction)
        dy = chord * math.sin(direction)
        # np.cumsum's first element is the first term itself (0 + term could flip a signed zero)
        sum_turn = turn if k == 0 else sum_turn + turn
        sum_x = dx if k == 0 else sum_x + dx
        sum_y = dy if k == 0 else sum_y + dy
        out[k + 1, 0] = x0[0] + sum_x
        out[k + 1, 1] = x0[1] + sum_y
        out[k + 1, 2] = yaw0 + sum_turn
        before = out[k + 1, 2]


@njit(cache=True, nogil=True)
def jacobians_into(
    states: NDArray[np.float64],
    controls: NDArray[np.float64],
    dt: float,
    wheelbase: float,
    f: NDArray[np.float64],
    a02: NDArray[np.float64],
    a12: NDArray[np.float64],
    B: NDArray[np.float64],
) -> None:
    """The exact discrete car ``f(x, u)`` ``(N, 3)`` at ``states`` ``(N, 3)`` (only the first N rows are
    read), ``controls`` ``(N, 2)``, and its Jacobians: ``a02, a12`` ``(N,)`` -- ``d x_next / d yaw`` and
    ``d y_next / d yaw``, the only non-identity entries of ``df/dx`` -- and ``B = df/du`` ``(N, 3, 2)``."""
    for k in range(controls.shape[0]):
        v, steer = controls[k, 0], controls[k, 1]
        tn = math.tan(steer)
        kappa = tn / wheelbase
        d = v * dt
        h = 0.5 * d * kappa  # half the heading change, rad
        sc = sinc(h)
        dsc = dsinc(h)
        chord = d * sc
        dh_dv = 0.5 * dt * kappa
        dh_ds = 0.5 * d * (1.0 + tn * tn) / wheelbase
        dchord_dv = dt * sc + d * dsc * dh_dv
        dchord_ds = d * dsc * dh_ds
        th = states[k, 2] + h
        c, s = math.cos(th), math.sin(th)
        f[k, 0] = states[k, 0] + chord * c
        f[k, 1] = states[k, 1] + chord * s
        f[k, 2] = states[k, 2] + 2.0 * h
        B[k, 0, 0] = dchord_dv * c - chord * s * dh_dv
        B[k, 1, 0] = dchord_dv * s + chord * c * dh_dv
        B[k, 2, 0] = 2.0 * dh_dv
        B[k, 0, 1] = dchord_ds * c - chord * s * dh_ds
        B[k, 1, 1] = dchord_ds * s + chord * c * dh_ds
        B[k, 2, 1] = 2.0 * dh_ds
        a02[k] = -chord * s
        a12[k] = chord * c


# ---- one call's problem data ------------------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def shift_index(elapsed_steps: float, shift: NDArray[np.int64]) -> None:
    """Per new interval k: the previous solution's interval containing ``t + k dt``, ``elapsed_steps =
    (t - t_prev) / dt`` (>= 0) after it; its last interval beyond its horizon."""
    n = shift.size
    for k in range(n):
        shift[k] = min(int(math.floor(elapsed_steps + k + 1e-9)), n - 1)


@njit(cache=True, nogil=True)
def linearize(
    pose: NDArray[np.float64],
    ref_poses: NDArray[np.float64],
    v_ref: NDArray[np.float64],
    steer_ff: NDArray[np.float64],
    steer_lim: NDArray[np.float64],
    v_min: NDArray[np.float64],
    v_max: float,
    previous: NDArray[np.float64],
    shift: NDArray[np.int64],
    use_previous: bool,
    about_reference: bool,
    dt: float,
    wheelbase: float,
    ref: NDArray[np.float64],
    u_nom: NDArray[np.float64],
    x_nom: NDArray[np.float64],
    a02: NDArray[np.float64],
    a12: NDArray[np.float64],
    B: NDArray[np.float64],
    c: NDArray[np.float64],
) -> None:
    """The LTV QP's reference and dynamics rows (:meth:`pushr.control.ltv_mpc._LTVBase._problem`).

    In: the measured ``pose`` (3,); the plan's ``ref_poses`` (N+1, 3) (yaw wrapped), ``v_ref`` (N,) and
    ``steer_ff`` (N,; clipped to ``+-steer_lim`` in place); the bounds ``steer_lim``, ``v_min`` (N,) and
    ``v_max``; the ``previous`` solution's controls (N, 2) re-sampled at ``shift`` (N,) when ``use_previous``.
    Out: ``ref`` (N, 3) the reference poses at steps 1..N with yaw unwrapped from the pose's; the nominal
    controls ``u_nom`` (N, 2) (previous or reference controls, clipped to the bounds) and states ``x_nom``
    (N+1, 3) (``u_nom`` rolled out from ``pose``, or with ``about_reference`` the pose then ``ref``); the
    dynamics ``X_{k+1} = A_k X_k + B_k U_k + c_k``: ``a02``, ``a12`` (N,), ``B`` (N, 3, 2), ``c`` (N, 3).
    """
    n = v_ref.size
    yaw_sum = 0.0
    last_yaw = pose[2]
    for k in range(n):
        steer_ff[k] = clip(steer_ff[k], -steer_lim[k], steer_lim[k])
        turn = wrap(ref_poses[k + 1, 2] - last_yaw)
        last_yaw = ref_poses[k + 1, 2]
        yaw_sum = turn if k == 0 else yaw_sum + turn
        ref[k, 0] = ref_poses[k + 1, 0]
        ref[k, 1] = ref_poses[k + 1, 1]
        ref[k, 2] = pose[2] + yaw_sum
        v, steer = (previous[shift[k], 0], previous[shift[k], 1]) if use_previous else (v_ref[k], steer_ff[k])
        u_nom[k, 0] = clip(v, v_min[k], v_max)
        u_nom[k, 1] = clip(steer, -steer_lim[k], steer_lim[k])
    if about_reference:
        for i in range(3):
            x_nom[0, i] = pose[i]
            for k in range(n):
                x_nom[k + 1, i] = ref[k, i]
    else:  # dynamically consistent: the nominal controls rolled out exactly from the measured pose
        rollout_into(pose, u_nom, dt, wheelbase, x_nom)
    jacobians_into(x_nom, u_nom, dt, wheelbase, c, a02, a12, B)  # c holds f for now
    for k in range(n):
        for i in range(3):
            bu = B[k, i, 0] * u_nom[k, 0] + B[k, i, 1] * u_nom[k, 1]
            c[k, i] = c[k, i] - x_nom[k, i] - bu
        c[k, 0] -= a02[k] * x_nom[k, 2]
        c[k, 1] -= a12[k] * x_nom[k, 2]


@njit(cache=True, nogil=True)
def half_planes(
    x_nom: NDArray[np.float64],
    pose: NDArray[np.float64],
    pred: NDArray[np.float64],
    mask: NDArray[np.float64],
    centre_offset: float,
    d_safe: float,
    hold: bool,
    col: NDArray[np.float64],
    col_rhs: NDArray[np.float64],
    active: NDArray[np.bool_],
) -> int:
    """The collision rows ``col[k, j] . X_{k+1} + S_jk >= col_rhs[k, j]`` about the nominal body centres.

    ``x_nom`` (N+1, 3) the nominal states; ``pred`` (N, m, 2) the neighbours' predicted centres at steps 1..N
    and ``mask`` (m,) the used slots (:func:`pushr.control.horizon.predict_neighbours`); ``centre_offset``
    (m) rear axle to body centre; ``d_safe`` (m).  The half-plane through the nominal centre ``cbar`` has
    the normal ``(cbar - q) / |cbar - q|``; with ``hold``, from a slot's first step inside the disc on, the
    last normal from outside it (the current relative direction from the measured ``pose`` if the first step
    is inside already); without, +x where ``cbar`` is on ``q``.  Unused slots get zero rows, ``active``
    False.  Returns the number of used slots."""
    n, m = pred.shape[0], pred.shape[1]
    count = 0
    for j in range(m):
        if mask[j] > 0.5:
            count += 1
    col[:] = 0.0
    col_rhs[:] = 0.0
    active[:] = False
    if count == 0:
        return 0
    a = centre_offset
    own_x = pose[0] + a * math.cos(pose[2])
    own_y = pose[1] + a * math.sin(pose[2])
    for j in range(m):
        if not mask[j] > 0.5:
            continue
        held_x = held_y = 0.0
        holding = False
        for k in range(n):
            sy, cy = math.sin(x_nom[k + 1, 2]), math.cos(x_nom[k + 1, 2])
            dx = (x_nom[k + 1, 0] + a * cy) - pred[k, j, 0]
            dy = (x_nom[k + 1, 1] + a * sy) - pred[k, j, 1]
            dist = math.hypot(dx, dy)
            nx = dx / max(dist, 1e-9)
            ny = dy / max(dist, 1e-9)
            if hold:
                if not holding and dist < d_safe:
                    holding = True
                    if k == 0:  # the nominal starts inside: the current relative direction
                        ax, ay = own_x - pred[0, j, 0], own_y - pred[0, j, 1]
                        an = math.hypot(ax, ay)
                        held_x, held_y = (ax / max(an, 1e-9), ay / max(an, 1e-9)) if an > 1e-9 else (1.0, 0.0)
                    # else: (held_x, held_y) is still the previous step's normal
                if holding:
                    nx, ny = held_x, held_y
                else:
                    held_x, held_y = nx, ny
            elif not dist > 1e-9:
                nx, ny = 1.0, 0.0
            c2 = a * (-nx * sy + ny * cy)
            col[k, j, 0] = nx
            col[k, j, 1] = ny
            col[k, j, 2] = c2
            # np.einsum's order of a three-term dot product (two lanes): (p0 + p2) + p1
            lin = (nx * x_nom[k + 1, 0] + c2 * x_nom[k + 1, 2]) + ny * x_nom[k + 1, 1]
            col_rhs[k, j] = d_safe - (nx * dx + ny * dy) + lin
            active[k, j] = True
    return count


# ---- the OSQP data ------------------------------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def assemble(
    x0: NDArray[np.float64],
    ref: NDArray[np.float64],
    v_ref: NDArray[np.float64],
    steer_ff: NDArray[np.float64],
    u_prev: NDArray[np.float64],
    v_min: NDArray[np.float64],
    steer_lim: NDArray[np.float64],
    a02: NDArray[np.float64],
    a12: NDArray[np.float64],
    B: NDArray[np.float64],
    c: NDArray[np.float64],
    col: NDArray[np.float64],
    col_rhs: NDArray[np.float64],
    active: NDArray[np.bool_],
    weights: NDArray[np.float64],
    scale: NDArray[np.float64],
    rows: NDArray[np.int64],
    pos_a02: NDArray[np.int64],
    pos_a12: NDArray[np.int64],
    pos_B: NDArray[np.int64],
    pos_col: NDArray[np.int64],
    q: NDArray[np.float64],
    lo: NDArray[np.float64],
    up: NDArray[np.float64],
    ax: NDArray[np.float64],
) -> None:
    """Write one call's numbers into OSQP's ``q``, ``l``, ``u`` and the values ``ax`` of ``A`` (CSC order).

    The QP data are :class:`pushr.control.ltv_mpc.QPData`'s fields; ``weights`` = (position, heading, speed,
    steer, rate_v, rate_steer); ``scale`` (N,) the pose tracking multipliers; ``rows`` = (r_dyn, r_u, r_s,
    r_c) the first rows of the dynamics, input, slack and collision blocks; ``pos_*`` the CSC positions of the
    changing entries (``-a02``, ``-a12``, ``-B`` of the dynamics rows, ``col`` of the collision rows).  Only
    the entries that change per call are written (the rest are the constants set up once)."""
    n, m = v_ref.size, col_rhs.shape[1]
    w_pos, w_head, w_speed, w_steer, w_rate_v, w_rate_steer = (
        weights[0],
        weights[1],
        weights[2],
        weights[3],
        weights[4],
        weights[5],
    )
    nx = 3 * (n + 1)
    r_dyn, r_u, r_c = rows[0], rows[1], rows[3]
    for k in range(n):
        ax[pos_a02[k]] = -a02[k]
        ax[pos_a12[k]] = -a12[k]
        for i in range(3):
            for j in range(2):
                ax[pos_B[k, i, j]] = -B[k, i, j]
        for j in range(m):
            for i in range(3):
                ax[pos_col[k, j, i]] = col[k, j, i]
        q[3 * (k + 1)] = -2.0 * w_pos * scale[k] * ref[k, 0]
        q[3 * (k + 1) + 1] = -2.0 * w_pos * scale[k] * ref[k, 1]
        q[3 * (k + 1) + 2] = -2.0 * w_head * scale[k] * ref[k, 2]
        q[nx + 2 * k] = -2.0 * w_speed * v_ref[k]
        q[nx + 2 * k + 1] = -2.0 * w_steer * steer_ff[k]
        for i in range(3):
            lo[r_dyn + 3 * k + i] = c[k, i]
            up[r_dyn + 3 * k + i] = c[k, i]
        lo[r_u + 2 * k] = v_min[k]
        lo[r_u + 2 * k + 1] = -steer_lim[k]
        up[r_u + 2 * k + 1] = steer_lim[k]
        for j in range(m):
            lo[r_c + m * k + j] = col_rhs[k, j] if active[k, j] else -np.inf
    q[nx] -= 2.0 * w_rate_v * u_prev[0]
    q[nx + 1] -= 2.0 * w_rate_steer * u_prev[1]
    for i in range(3):
        lo[i] = x0[i]
        up[i] = x0[i]


@njit(cache=True, nogil=True)
def shifted_warm_start(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    shift: NDArray[np.int64],
    m: int,
    x0: NDArray[np.float64],
    x_nom: NDArray[np.float64],
    roll_out: bool,
    dt: float,
    wheelbase: float,
    z: NDArray[np.float64],
    y_new: NDArray[np.float64],
) -> None:
    """OSQP's primal ``z`` and dual ``y_new`` start from the previous solution ``(x, y)`` re-sampled at the new
    times: per step the previous interval ``shift[k]`` of the controls, slacks and every time-indexed row's
    multiplier (the initial-state rows' as they are); the states are ``x_nom`` (N+1, 3), or with
    ``roll_out`` the shifted controls rolled out from ``x0``."""
    n = shift.size
    nx, nu = 3 * (n + 1), 2 * n
    r_dyn, r_u = 3, 3 + 3 * n
    r_s = r_u + 2 * n
    r_c = r_s + m * n
    for k in range(n):
        o = shift[k]
        for j in range(2):
            z[nx + 2 * k + j] = x[nx + 2 * o + j]
            y_new[r_u + 2 * k + j] = y[r_u + 2 * o + j]
        for j in range(m):
            z[nx + nu + m * k + j] = x[nx + nu + m * o + j]
            y_new[r_s + m * k + j] = y[r_s + m * o + j]
            y_new[r_c + m * k + j] = y[r_c + m * o + j]
        for i in range(3):
            y_new[r_dyn + 3 * k + i] = y[r_dyn + 3 * o + i]
    for i in range(3):
        y_new[i] = y[i]
    if roll_out:
        controls = np.empty((n, 2))
        for k in range(n):
            controls[k, 0], controls[k, 1] = z[nx + 2 * k], z[nx + 2 * k + 1]
        rolled = np.empty((n + 1, 3))
        rollout_into(x0, controls, dt, wheelbase, rolled)
        _copy_rows(rolled, z)
    else:
        _copy_rows(x_nom, z)


@njit(cache=True, nogil=True)
def _copy_rows(states: NDArray[np.float64], z: NDArray[np.float64]) -> None:
    """``states`` (N+1, 3) into the first ``3 (N+1)`` entries of ``z``, row by row."""
    for k in range(states.shape[0]):
        for i in range(3):
            z[3 * k + i] = states[k, i]


# ---- after the solve ---------------------------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def project_controls(
    us: NDArray[np.float64],
    ss: NDArray[np.float64],
    v_min: NDArray[np.float64],
    steer_lim: NDArray[np.float64],
    v_max: float,
    us_out: NDArray[np.float64],
    ss_out: NDArray[np.float64],
) -> None:
    """Controls ``us`` (N, 2) clipped to ``[v_min_k, v_max]`` x ``[-steer_lim_k, steer_lim_k]`` and slacks
    ``ss`` (N, m) to ``>= 0``, into ``us_out``, ``ss_out``."""
    for k in range(us.shape[0]):
        us_out[k, 0] = clip(us[k, 0], v_min[k], v_max)
        us_out[k, 1] = clip(us[k, 1], -steer_lim[k], steer_lim[k])
        for j in range(ss.shape[1]):
            s = ss[k, j]
            ss_out[k, j] = s if (s > 0.0 or s != s) else 0.0  # np.maximum(s, 0.0): +0.0 for -0.0, NaN kept


@njit(cache=True, nogil=True)
def cost_terms(
    xs: NDArray[np.float64],
    us: NDArray[np.float64],
    ss: NDArray[np.float64],
    ref: NDArray[np.float64],
    v_ref: NDArray[np.float64],
    steer_ff: NDArray[np.float64],
    u_prev: NDArray[np.float64],
    weights: NDArray[np.float64],
    scale: NDArray[np.float64],
) -> tuple[float, float, float, float]:
    """The cost terms (tracking, input, rate, slack) of a solution ``xs`` (N+1, 3), ``us`` (N, 2), ``ss``
    (N, m; contiguous) for the reference ``ref`` (N, 3), ``v_ref``, ``steer_ff`` (N,) and previous command
    ``u_prev`` (2,); ``weights`` = (position, heading, speed, steer, rate_v, rate_steer, slack_linear,
    slack_quadratic), ``scale`` (N,) the pose tracking multipliers."""
    n = us.shape[0]
    w_pos, w_head, w_speed, w_steer, w_rate_v, w_rate_steer, w_lin, w_quad = (
        weights[0],
        weights[1],
        weights[2],
        weights[3],
        weights[4],
        weights[5],
        weights[6],
        weights[7],
    )
    m = ss.shape[1]
    pose_t, speed_t, steer_t, dv, ds = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    flat, squares = np.empty(n * m), np.empty(n * m)  # the slacks in C order, as np.sum reads them
    for k in range(n):
        for j in range(m):
            flat[m * k + j] = ss[k, j]
            squares[m * k + j] = ss[k, j] * ss[k, j]
        e0, e1, e2 = xs[k + 1, 0] - ref[k, 0], xs[k + 1, 1] - ref[k, 1], xs[k + 1, 2] - ref[k, 2]
        pose_t[k] = scale[k] * (w_pos * (e0 * e0 + e1 * e1) + w_head * (e2 * e2))
        e = us[k, 0] - v_ref[k]
        speed_t[k] = e * e
        e = us[k, 1] - steer_ff[k]
        steer_t[k] = e * e
        e = us[k, 0] - (us[k - 1, 0] if k else u_prev[0])
        dv[k] = e * e
        e = us[k, 1] - (us[k - 1, 1] if k else u_prev[1])
        ds[k] = e * e
    track = numpy_sum(pose_t) + w_speed * numpy_sum(speed_t)
    input_ = w_steer * numpy_sum(steer_t)
    rate = w_rate_v * numpy_sum(dv) + w_rate_steer * numpy_sum(ds)
    slack = w_lin * numpy_sum(flat) + w_quad * numpy_sum(squares)
    return track, input_, rate, slack
