"""Reeds-Shepp shortest paths with their segments, compiled (numba): for the planner's analytic expansions.

:mod:`pushr.models.curves` gets lengths and poses from OMPL, whose Python binding gives neither a path's
segments nor a way to sample one path many times without recomputing it: the planner sampled every shot 10
times per primitive's length just to find its cusps, one OMPL call per pose (a warehouse instance: 35 % of its
planning time).  Here the path is computed once, its segments say where its cusps are, and its poses are
evaluated in one loop.

The construction is Reeds and Shepp's (1990): the path words CSC, CCC, CCCC, CCSC and CCSCC for the unit
turning radius in the start's frame, each under the four symmetries (identity, time flip, reflection, both),
with the corrections to the paper's formulas 8.3/8.4 and 8.11 that are standard since (as in OMPL): the same
words, tested in the same order with the same tolerances, so the shortest path found is OMPL's
(tests/test_reeds_shepp.py compares the lengths on random poses).

Poses are rear-axle ``(x, y, yaw)`` (m, m, rad CCW) in the world frame; segment lengths are signed (negative:
reversing) and in units of the turning radius.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

NOP, LEFT, STRAIGHT, RIGHT = 0, 1, 2, 3
# The 18 path types: the segments' kinds, in order.
PATH_TYPES = np.array(
    [
        [LEFT, RIGHT, LEFT, NOP, NOP],
        [RIGHT, LEFT, RIGHT, NOP, NOP],
        [LEFT, RIGHT, LEFT, RIGHT, NOP],
        [RIGHT, LEFT, RIGHT, LEFT, NOP],
        [LEFT, RIGHT, STRAIGHT, LEFT, NOP],
        [RIGHT, LEFT, STRAIGHT, RIGHT, NOP],
        [LEFT, STRAIGHT, RIGHT, LEFT, NOP],
        [RIGHT, STRAIGHT, LEFT, RIGHT, NOP],
        [LEFT, RIGHT, STRAIGHT, RIGHT, NOP],
        [RIGHT, LEFT, STRAIGHT, LEFT, NOP],
        [RIGHT, STRAIGHT, RIGHT, LEFT, NOP],
        [LEFT, STRAIGHT, LEFT, RIGHT, NOP],
        [LEFT, STRAIGHT, RIGHT, NOP, NOP],
        [RIGHT, STRAIGHT, LEFT, NOP, NOP],
        [LEFT, STRAIGHT, LEFT, NOP, NOP],
        [RIGHT, STRAIGHT, RIGHT, NOP, NOP],
        [LEFT, RIGHT, STRAIGHT, LEFT, RIGHT],
        [RIGHT, LEFT, STRAIGHT, RIGHT, LEFT],
    ],
    dtype=np.int64,
)
ZERO = float(10 * np.finfo(np.float64).eps)  # the words' sign tests allow this much the wrong way
HALF_PI = 0.5 * math.pi
# The four symmetries of a word, in the order they are tried: (sign of x, sign of y).  A negative x is the time
# flip (every segment driven the other way: the lengths negated), a negative y the reflection (left and right
# swapped: the next path type); phi changes sign with either.
SYMMETRIES = ((1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0))


@njit(cache=True, nogil=True, inline="always")
def _mod2pi(x: float) -> float:
    """``x`` wrapped into [-pi, pi] (rad)."""
    v = np.fmod(x, 2.0 * math.pi)
    if v < -math.pi:
        v += 2.0 * math.pi
    elif v > math.pi:
        v -= 2.0 * math.pi
    return v


@njit(cache=True, nogil=True, inline="always")
def _polar(x: float, y: float) -> tuple[float, float]:
    return math.sqrt(x * x + y * y), math.atan2(y, x)


@njit(cache=True, nogil=True, inline="always")
def _tau_omega(u: float, v: float, xi: float, eta: float, phi: float) -> tuple[float, float]:
    delta = _mod2pi(u - v)
    a = math.sin(u) - math.sin(delta)
    b = math.cos(u) - math.cos(delta) - 1.0
    t1 = math.atan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (math.cos(delta) - math.cos(v) - math.cos(u)) + 3.0
    tau = _mod2pi(t1 + math.pi) if t2 < 0 else _mod2pi(t1)
    return tau, _mod2pi(tau - u + v - phi)


# ---- the base words (formula numbers of the paper) -------------------------------------------------------
@njit(cache=True, nogil=True)
def _lp_sp_lp(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:  # 8.1
    u, t = _polar(x - math.sin(phi), y - 1.0 + math.cos(phi))
    if t >= -ZERO:
        v = _mod2pi(phi - t)
        if v >= -ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True)
def _lp_sp_rp(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:  # 8.2
    u1, t1 = _polar(x + math.sin(phi), y - 1.0 - math.cos(phi))
    u1 = u1 * u1
    if u1 >= 4.0:
        u = math.sqrt(u1 - 4.0)
        theta = math.atan2(2.0, u)
        t = _mod2pi(t1 + theta)
        v = _mod2pi(t - phi)
        return t >= -ZERO and v >= -ZERO, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True)
def _lp_rm_l(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:  # 8.3/8.4, corrected
    u1, theta = _polar(x - math.sin(phi), y - 1.0 + math.cos(phi))
    if u1 <= 4.0:
        u = -2.0 * math.asin(0.25 * u1)
        t = _mod2pi(theta + 0.5 * u + math.pi)
        v = _mod2pi(phi - t + u)
        return t >= -ZERO and u <= ZERO, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True)
def _lp_rup_lum_rm(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:  # 8.7
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = 0.25 * (2.0 + math.sqrt(xi * xi + eta * eta))
    if rho <= 1.0:
        u = math.acos(rho)
        t, v = _tau_omega(u, -u, xi, eta, phi)
        return t >= -ZERO and v <= ZERO, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True)
def _lp_rum_lum_rp(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:  # 8.8
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = (20.0 - xi * xi - eta * eta) / 16.0
    if 0.0 <= rho <= 1.0:
        u = -math.acos(rho)
        if u >= -HALF_PI:
            t, v = _tau_omega(u, u, xi, eta, phi)
            return t >= -ZERO and v >= -ZERO, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True)
def _lp_rm_sm_lm(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:  # 8.9
    rho, theta = _polar(x - math.sin(phi), y - 1.0 + math.cos(phi))
    if rho >= 2.0:
        r = math.sqrt(rho * rho - 4.0)
        u = 2.0 - r
        t = _mod2pi(theta + math.atan2(r, -2.0))
        v = _mod2pi(phi - HALF_PI - t)
        return t >= -ZERO and u <= ZERO and v <= ZERO, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True)
def _lp_rm_sm_rm(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:  # 8.10
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho, theta = _polar(-eta, xi)
    if rho >= 2.0:
        t = theta
        u = 2.0 - rho
        v = _mod2pi(t + HALF_PI - phi)
        return t >= -ZERO and u <= ZERO and v <= ZERO, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True)
def _lp_rm_s_lm_rp(x: float, y: float, phi: float) -> tuple[bool, float, float, float]:  # 8.11, corrected
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho, _ = _polar(xi, eta)
    if rho >= 2.0:
        u = 4.0 - math.sqrt(rho * rho - 4.0)
        if u <= ZERO:
            t = _mod2pi(math.atan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
            v = _mod2pi(t - phi)
            return t >= -ZERO and v >= -ZERO, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True, inline="always")
def _take(best: NDArray[np.float64], kind: int, a: float, b: float, c: float, d: float, e: float) -> None:
    """Make ``best`` (kind, five signed lengths, total) this path."""
    best[0] = kind
    best[1], best[2], best[3], best[4], best[5] = a, b, c, d, e
    best[6] = abs(a) + abs(b) + abs(c) + abs(d) + abs(e)


@njit(cache=True, nogil=True)
def unit_path(x: float, y: float, phi: float, best: NDArray[np.float64]) -> None:
    """The shortest path for the unit radius from the origin (heading 0) to ``(x, y, phi)``, into ``best``
    ``(7,)``: the path type (a row of :data:`PATH_TYPES`), the five signed segment lengths, the total length."""
    best[:] = 0.0
    best[0] = -1.0
    best[6] = math.inf
    # CSC
    lmin = best[6]
    for word in (0, 1):
        for sx, sy in SYMMETRIES:
            p = phi * sx * sy
            ok, t, u, v = _lp_sp_lp(sx * x, sy * y, p) if word == 0 else _lp_sp_rp(sx * x, sy * y, p)
            if ok:
                length = abs(t) + abs(u) + abs(v)
                if lmin > length:
                    kind = (14 if word == 0 else 12) + (sy < 0)
                    _take(best, kind, sx * t, sx * u, sx * v, 0.0, 0.0)
                    lmin = length
    # CCC, forwards then backwards
    lmin = best[6]
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    for backwards in (False, True):
        bx, by = (xb, yb) if backwards else (x, y)
        for sx, sy in SYMMETRIES:
            flip, kind = sx, int(sy < 0)
            ok, t, u, v = _lp_rm_l(sx * bx, sy * by, phi * sx * sy)
            if ok:
                length = abs(t) + abs(u) + abs(v)
                if lmin > length:
                    if backwards:
                        _take(best, kind, flip * v, flip * u, flip * t, 0.0, 0.0)
                    else:
                        _take(best, kind, flip * t, flip * u, flip * v, 0.0, 0.0)
                    lmin = length
    # CCCC
    lmin = best[6]
    for word in (0, 1):
        for sx, sy in SYMMETRIES:
            flip, kind = sx, 2 + (sy < 0)
            p = phi * sx * sy
            ok, t, u, v = _lp_rup_lum_rm(sx * x, sy * y, p) if word == 0 else _lp_rum_lum_rp(sx * x, sy * y, p)
            if ok:
                length = abs(t) + 2.0 * abs(u) + abs(v)
                if lmin > length:
                    third = -u if word == 0 else u
                    _take(best, kind, flip * t, flip * u, flip * third, flip * v, 0.0)
                    lmin = length
    # CCSC, forwards then backwards
    lmin = best[6] - HALF_PI
    for backwards in (False, True):
        bx, by = (xb, yb) if backwards else (x, y)
        for word in (0, 1):
            for sx, sy in SYMMETRIES:
                flip, k = sx, int(sy < 0)
                p = phi * sx * sy
                ok, t, u, v = _lp_rm_sm_lm(sx * bx, sy * by, p) if word == 0 else _lp_rm_sm_rm(sx * bx, sy * by, p)
                if ok:
                    length = abs(t) + abs(u) + abs(v)
                    if lmin > length:
                        if backwards:
                            kind = (6 if word == 0 else 10) + k
                            _take(best, kind, flip * v, flip * u, -flip * HALF_PI, flip * t, 0.0)
                        else:
                            kind = (4 if word == 0 else 8) + k
                            _take(best, kind, flip * t, -flip * HALF_PI, flip * u, flip * v, 0.0)
                        lmin = length
    # CCSCC
    lmin = best[6] - math.pi
    for sx, sy in SYMMETRIES:
        flip, kind = sx, 16 + (sy < 0)
        ok, t, u, v = _lp_rm_s_lm_rp(sx * x, sy * y, phi * sx * sy)
        if ok:
            length = abs(t) + abs(u) + abs(v)
            if lmin > length:
                _take(best, kind, flip * t, -flip * HALF_PI, flip * u, -flip * HALF_PI, flip * v)
                lmin = length


@njit(cache=True, nogil=True)
def path_between(start: NDArray[np.float64], goal: NDArray[np.float64], radius: float) -> NDArray[np.float64]:
    """The shortest Reeds-Shepp path from ``start`` to ``goal`` (poses, m and rad) for turning ``radius`` (m):
    ``(7,)`` -- its type, its five signed segment lengths and its total length, in units of ``radius``."""
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    c, s = math.cos(start[2]), math.sin(start[2])
    best = np.empty(7)
    unit_path((c * dx + s * dy) / radius, (-s * dx + c * dy) / radius, goal[2] - start[2], best)
    return best


@njit(cache=True, nogil=True)
def path_poses(
    start: NDArray[np.float64], path: NDArray[np.float64], radius: float, fractions: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Poses ``(k, 3)`` at ``fractions`` (0 = start, 1 = the end) of ``path``'s length (:func:`path_between`)
    from ``start``; yaw wrapped into (-pi, pi]."""
    kinds = PATH_TYPES[int(path[0])]
    out = np.empty((len(fractions), 3))
    for i in range(len(fractions)):
        seg = fractions[i] * path[6]
        x, y, phi = 0.0, 0.0, start[2]
        for j in range(5):
            if seg <= 0.0:
                break
            length = path[1 + j]
            if length < 0.0:
                v = max(-seg, length)
                seg += v
            else:
                v = min(seg, length)
                seg -= v
            kind = kinds[j]
            if kind == LEFT:
                x, y = x + math.sin(phi + v) - math.sin(phi), y - math.cos(phi + v) + math.cos(phi)
                phi = phi + v
            elif kind == RIGHT:
                x, y = x - math.sin(phi - v) + math.sin(phi), y + math.cos(phi - v) - math.cos(phi)
                phi = phi - v
            elif kind == STRAIGHT:
                x, y = x + v * math.cos(phi), y + v * math.sin(phi)
        out[i, 0] = start[0] + x * radius
        out[i, 1] = start[1] + y * radius
        out[i, 2] = _wrap(phi)
    return out


@njit(cache=True, nogil=True, inline="always")
def _wrap(angle: float) -> float:
    """``angle`` (rad) in (-pi, pi], unchanged where it is (:func:`pushr.models.pose.wrap_scalar`)."""
    if -math.pi < angle <= math.pi:
        return angle
    wrapped = math.pi - np.fmod(math.pi - angle, 2.0 * math.pi)
    if wrapped > math.pi:
        wrapped -= 2.0 * math.pi
    elif wrapped <= -math.pi:
        wrapped += 2.0 * math.pi
    return wrapped


@njit(cache=True, nogil=True)
def cusp_fractions(path: NDArray[np.float64], min_length: float = 0.0) -> NDArray[np.float64]:
    """Where ``path`` changes direction: the fractions of its length (in (0, 1)) at which a segment's sign
    differs from the last moving segment's before it.  Segments shorter than ``min_length`` (units of the radius)
    set no direction: the words' tolerances leave segments of 1e-15 of either sign, and a stretch of a few
    millimetres is not a manoeuvre."""
    out = np.empty(4)
    count = 0
    done = 0.0
    sign = 0.0
    for j in range(5):
        length = path[1 + j]
        if abs(length) <= min_length or length == 0.0:
            done += abs(length)
            continue
        s = 1.0 if length > 0.0 else -1.0
        if sign != 0.0 and s != sign:
            out[count] = done / path[6]
            count += 1
        sign = s
        done += abs(length)
    return out[:count]
