"""The quasistatic sliding model: how a block moves under a flat pusher.

Frames and units (block frame of :mod:`pushing_mechanics.geometry`): origin at
the block's centre, +x along the bumper's normal (into the block), +y along the
bumper to the left; the bumper touches the face x = -a over the segment
y in [y_lo, y_hi] (normally the whole face).  A *twist* (v_x, v_y, omega) is
the velocity (m/s) of the material point at the block-frame origin and the
angular velocity (rad/s, CCW).  ``pusher_twist`` is the bumper's rigid motion
expressed that way.

Quasistatic model (Lynch & Mason; ellipsoidal limit surface, Coulomb friction
at the two ends of the contact): the contact wrench F lies in the contact's
friction cones, the block's twist is V = (f_x, f_y, m / c^2) scaled (the normal
of the limit surface at F), and the relative motion at the contact must be
consistent with the forces.  Exactly one of these modes holds:

- ``stick``: V_block = V_pusher (the pusher's twist is inside the motion cone);
- ``slide+`` / ``slide-``: the line contact is kept, the bumper slides along the
  face towards +y / -y relative to the block; V_block lies on the motion cone's
  friction facet, with the pusher's normal velocity and rotation;
- ``pivot1-stick``, ``pivot2-stick``: the contact shrinks to end point r1 (+y end)
  or r2 (-y end), which sticks, while the other end lifts off and the block
  turns relative to the bumper;
- ``pivot1-slide+`` ... ``pivot2-slide-``: the same with the end point sliding;
- ``separate``: the bumper moves away; the block stays at rest.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushing_mechanics.contact import Wrench, contact_points, contact_wrench_edges
from pushing_mechanics.derivation import inward_facet_normals
from pushing_mechanics.limit_surface import twist_of_wrench

TOL = 1e-12


@dataclass(frozen=True)
class ContactResult:
    """The block's motion under a pusher twist (block frame; m/s, rad/s).

    ``slip_velocity`` is the block's velocity relative to the bumper along the
    face (+y) at the contact (at the pivot in pivot modes), 0 when sticking;
    ``relative_rotation_rate`` is omega_block - omega_pusher, non-zero only when
    pivoting; ``wrench`` is the contact wrench's direction (f_x normalised to 1,
    zero when separating).
    """

    mode: str
    block_twist: NDArray[np.float64]
    slip_velocity: float
    relative_rotation_rate: float
    wrench: NDArray[np.float64]

    @property
    def sticking(self) -> bool:
        return self.mode == "stick"


def car_pusher_twist(
    v: float, steer: float, wheelbase: float, axle_to_block: float, lateral_offset: float = 0.0
) -> NDArray[np.float64]:
    """The bumper's twist in the block frame for a car driving at rear-axle speed ``v`` (m/s), steering ``steer`` (rad).

    For a block flush on the bumper with its centre at (D, e) in the car frame:
    omega = v tan(steer) / L and the car's velocity at (D, e) is (v - omega e, omega D).
    """
    omega = v * math.tan(steer) / wheelbase
    return np.array([v - omega * lateral_offset, omega * axle_to_block, omega])


def _relative_at(delta: NDArray[np.float64], point: tuple[float, float]) -> tuple[float, float]:
    """Velocity at ``point`` of the relative twist ``delta`` (block minus pusher)."""
    return delta[0] - delta[2] * point[1], delta[1] + delta[2] * point[0]


def _twist(
    edges: dict[str, Wrench], weights: dict[str, float], c: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    force = np.zeros(3)
    for key, w in weights.items():
        force += w * np.asarray(edges[key], dtype=float)
    return np.asarray(twist_of_wrench(force, c), dtype=float), force


@lru_cache(maxsize=256)
def _contact_geometry(
    mu: float, a: float, c: float, y_lo: float, y_hi: float
) -> tuple[Any, Any, dict[str, Wrench], dict[str, NDArray[np.float64]], tuple[tuple[NDArray[np.float64], float], ...]]:
    """The contact's end points, wrench-cone edges, their twists and the motion cone's facet normals.

    Pure functions of the five numbers, cached: a simulator calls :func:`quasistatic_contact` every period
    with the same contact segment while a block sticks, and building the cone was most of a call's cost.
    The returned objects are shared between calls and must not be modified.
    """
    r1, r2 = contact_points(a, y_lo, y_hi)
    edges = contact_wrench_edges(mu, a, y_lo, y_hi)
    twist_edges = {k: twist_of_wrench(w, c) for k, w in edges.items()}
    twists = {k: np.asarray(t, dtype=float) for k, t in twist_edges.items()}
    facets = inward_facet_normals(twist_edges, sign=np.sign)
    normals = tuple((np.asarray(n, dtype=float), float(np.linalg.norm(n))) for n in facets.values())
    return r1, r2, edges, twists, normals


def _candidates(
    vp: NDArray[np.float64], mu: float, a: float, c: float, y_lo: float, y_hi: float, tol: float
) -> Iterator[ContactResult]:
    """Every mode whose conditions hold for pusher twist ``vp`` (normally exactly one)."""
    r1, r2, edges, twist_edges, normals = _contact_geometry(mu, a, c, y_lo, y_hi)
    scale = max(1.0, float(np.abs(vp[:2]).max()), float(abs(vp[2]) * a))
    eps = tol * scale
    line = (y_hi - y_lo) > 1e-9  # a segment, not a single point

    def result(mode: str, vb: NDArray[np.float64], force: NDArray[np.float64], slip: float) -> ContactResult:
        wrench_dir = force / force[0] if force[0] > 0 else np.zeros(3)
        return ContactResult(mode, vb, slip, float(vb[2] - vp[2]), wrench_dir)

    normal_1 = vp[0] - vp[2] * r1[1]  # the pusher's normal velocity at the two ends
    normal_2 = vp[0] - vp[2] * r2[1]

    # Sticking: the pusher's twist is inside the motion cone.  (An end may recede, the
    # block following it, as long as the contact forces stay compressive.)
    if line and vp[0] > eps and all(float(np.dot(n, vp)) >= -eps * norm for n, norm in normals):
        force = np.array([vp[0], vp[1], c**2 * vp[2]])
        yield result("stick", vp.copy(), force, 0.0)

    # Sliding along the face with the line contact kept: same normal velocity and rotation as the pusher.
    if line:
        for sigma, name in ((1, "+"), (-1, "-")):
            m1, m2 = edges[f"1{name}"][2], edges[f"2{name}"][2]
            lam1 = (c**2 * vp[2] - m2 * vp[0]) / (m1 - m2)
            lam2 = vp[0] - lam1
            if lam1 < -eps or lam2 < -eps or vp[0] <= eps:
                continue
            vb, force = _twist(edges, {f"1{name}": lam1, f"2{name}": lam2}, c)
            pusher_slip = vp[1] - vb[1]  # the bumper's tangential velocity relative to the block
            if sigma * pusher_slip >= -eps:
                yield result(f"slide{name}", vb, force, -pusher_slip)

    # Pivoting about one end point while the other lifts off.
    for index, (point, other) in enumerate(((r1, r2), (r2, r1)), start=1):
        if not line and index == 2:
            break
        pressed = vp[0] - vp[2] * point[1]
        if pressed <= eps:
            continue
        plus, minus = f"{index}+", f"{index}-"
        # (a) the end point sticks: the relative velocity there is zero.
        cols = []
        for key in (plus, minus):
            t = twist_edges[key]
            cols.append([t[0] - point[1] * t[2], t[1] + point[0] * t[2]])
        matrix = np.array(cols).T
        rhs = np.array([vp[0] - point[1] * vp[2], vp[1] + point[0] * vp[2]])
        if abs(np.linalg.det(matrix)) > 1e-15:
            lam = np.linalg.solve(matrix, rhs)
            if (lam >= -eps).all():
                vb, force = _twist(edges, {plus: lam[0], minus: lam[1]}, c)
                if not line or _relative_at(vb - vp, other)[0] >= -eps:
                    yield result(f"pivot{index}-stick", vb, force, 0.0)
        # (b) the end point slides along the face.
        for sigma, name in ((1, "+"), (-1, "-")):
            key = f"{index}{name}"
            t = twist_edges[key]
            denominator = t[0] - point[1] * t[2]
            if abs(denominator) < 1e-15:
                continue
            lam_s = pressed / denominator
            if lam_s < -eps:
                continue
            vb, force = _twist(edges, {key: lam_s}, c)
            block_slip = _relative_at(vb - vp, point)[1]  # block relative to bumper, tangential
            if sigma * (-block_slip) < -eps:
                continue
            if line and _relative_at(vb - vp, other)[0] < -eps:
                continue
            yield result(f"pivot{index}-slide{name}", vb, force, block_slip)

    if normal_1 <= eps and (not line or normal_2 <= eps):
        yield ContactResult("separate", np.zeros(3), 0.0, float(-vp[2]), np.zeros(3))


def quasistatic_contact(
    pusher_twist: ArrayLike,
    mu: float,
    a: float,
    c: float,
    y_lo: float | None = None,
    y_hi: float | None = None,
    tol: float = 1e-9,
) -> ContactResult:
    """The block's twist, contact mode and slip for a bumper moving with ``pusher_twist``.

    ``mu``: bumper-block friction; ``a``: half the block side (m); ``c``: the
    limit surface's moment arm (m, :func:`pushing_mechanics.geometry.pressure_c`);
    ``y_lo``, ``y_hi``: the contact segment on the face (default the whole face
    [-a, a]).  ``tol`` is a relative tolerance for mode boundaries.
    """
    vp = np.asarray(pusher_twist, dtype=float).reshape(3)
    lo = -a if y_lo is None else float(y_lo)
    hi = a if y_hi is None else float(y_hi)
    if not (-a - 1e-12 <= lo <= hi <= a + 1e-12):
        raise ValueError(f"contact segment [{lo:g}, {hi:g}] must lie on the face [-{a:g}, {a:g}]")
    for candidate in _candidates(vp, mu, a, c, lo, hi, tol):
        return candidate
    raise ArithmeticError(f"no consistent contact mode for pusher twist {vp.tolist()} (mu {mu:g}, a {a:g}, c {c:g})")


def all_consistent_modes(
    pusher_twist: ArrayLike,
    mu: float,
    a: float,
    c: float,
    y_lo: float | None = None,
    y_hi: float | None = None,
    tol: float = 1e-9,
) -> list[ContactResult]:
    """Every mode whose conditions hold (for tests of uniqueness; normally one)."""
    vp = np.asarray(pusher_twist, dtype=float).reshape(3)
    return list(_candidates(vp, mu, a, c, -a if y_lo is None else y_lo, a if y_hi is None else y_hi, tol))
