"""The stable-pushing derivation, step by step, as CasADi expressions.

Following Lynch & Mason (1996) with an ellipsoidal limit surface (docs/pushing.md,
"The derivation, step by step"; the paper's pushing figure), in the block frame of
:mod:`pushing_mechanics.geometry`:

1. the line contact is two point contacts r1 = (-a, +a), r2 = (-a, -a);
2. each has a Coulomb friction cone with edges (1, +mu), (1, -mu);
3. their wrenches span the composite wrench cone W, four edges and four facets
   (:mod:`pushing_mechanics.contact`);
4. the ellipsoidal limit surface H(F) = f_x^2 + f_y^2 + (m / c)^2 (f_max = 1) maps a
   wrench on it to the block's twist along its normal, V ∝ grad H;
5. so the motion cone (the block twists that keep the contact sticking, the
   *stable set*) is spanned by the images of W's edges; its facets follow by cross
   products of adjacent edges;
6. a car turning about a rotation centre on its rear-axle line at signed distance R
   gives the block the twist V(R) = (R - e, D, 1) (left) or (R + e, -D, -1) (right);
   each facet is a linear inequality in R, hence a lower bound on the radius;
7. R_min = the largest bound, and the steering limit phi_push = atan(L / R_min).

Lynch & Mason's conservative STABLE bound (any pressure distribution inside the
footprint) is the second model: the rotation centre must lie beyond the lines
perpendicular to the binding friction-cone edge through every corner of the
block's footprint (the no-slip condition of STABLE; its tip-line and bisector
conditions, which only exclude rotation centres close to the block, are not
modelled).

Every step is an SX expression; the ``*_function()`` builders turn them into
:class:`casadi.Function` objects once (cached), and :func:`evaluate` maps them
over numpy parameter arrays.  :func:`motion_cone_expressions` returns the same
expressions for symbolic use, e.g. as constraints of an MPC.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushing_mechanics.contact import FACETS, Wrench, contact_wrench_edges

FRICTION_FACETS = ("friction+", "friction-")
ROTATION_FACETS = ("rotation1", "rotation2")


# ---- small vector algebra that works on SX, MX and floats -------------------------------
def _cross(u: Wrench, v: Wrench) -> Wrench:
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


def _dot(u: Any, v: Any) -> Any:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _vec(expr: Any) -> Wrench:
    return (expr[0], expr[1], expr[2])


def inward_facet_normals(edges: dict[str, Wrench], sign: Any = ca.sign) -> dict[str, Wrench]:
    """Facet normals of a cone spanned by ``edges``, each pointing into the cone.

    A facet spanned by adjacent edges (i, j) has normal i x j; its sign is chosen
    so that the cone's interior direction (the sum of all edges) is on the positive
    side.  ``sign`` is ``casadi.sign`` for symbols, ``numpy.sign`` for numbers.
    """
    keys = list(edges)
    interior = tuple(sum(edges[k][n] for k in keys) for n in range(3))
    normals = {}
    for name, (i, j) in FACETS.items():
        n = _cross(edges[i], edges[j])
        s = sign(_dot(n, interior))
        normals[name] = (s * n[0], s * n[1], s * n[2])
    return normals


# ---- steps 1-5: wrench cone, limit surface, motion cone ---------------------------------
def limit_surface(force: Any, c: Any) -> Any:
    """The ellipsoidal limit surface H(F) = f_x^2 + f_y^2 + (m / c)^2 with f_max = 1 (H = 1 on the surface)."""
    return force[0] ** 2 + force[1] ** 2 + (force[2] / c) ** 2


@lru_cache(maxsize=1)
def twist_of_wrench_function() -> ca.Function:
    """F, c -> the block twist direction (1/2) grad H(F) = (f_x, f_y, m / c^2), derived by differentiation."""
    force = ca.SX.sym("F", 3)
    c = ca.SX.sym("c")
    grad = ca.gradient(limit_surface(force, c), force)
    return ca.Function("twist_of_wrench", [force, c], [0.5 * grad], ["F", "c"], ["V"])


def motion_cone_edges(mu: Any, a: Any, c: Any, y_lo: Any = None, y_hi: Any = None) -> dict[str, Wrench]:
    """The motion cone's edges: the twists of the wrench cone's edges (steps 3-5)."""
    twist = twist_of_wrench_function()
    return {k: _vec(twist(ca.vertcat(*w), c)) for k, w in contact_wrench_edges(mu, a, y_lo, y_hi).items()}


def motion_cone_expressions(twist: Any, mu: Any, a: Any, c: Any, y_lo: Any = None, y_hi: Any = None) -> dict[str, Any]:
    """Signed margins of ``twist`` (block frame, about the block centre) to the motion cone's facets.

    Returns facet name -> n_k . V / |n_k|, with unit inward normals; V is in the
    motion cone (the contact sticks) iff every margin is >= 0.  Arguments may be
    SX, MX or numbers; the result has the same kind.
    """
    normals = inward_facet_normals(motion_cone_edges(mu, a, c, y_lo, y_hi))
    return {k: _dot(n, twist) / ca.sqrt(_dot(n, n)) for k, n in normals.items()}


@lru_cache(maxsize=1)
def motion_cone_function() -> ca.Function:
    """V (3), mu, a, c, y_lo, y_hi -> margins (4) in :data:`contact.FACETS` order."""
    v = ca.SX.sym("V", 3)
    mu, a, c, y_lo, y_hi = (ca.SX.sym(n) for n in ("mu", "a", "c", "y_lo", "y_hi"))
    margins = motion_cone_expressions(v, mu, a, c, y_lo, y_hi)
    return ca.Function(
        "motion_cone_margins",
        [v, mu, a, c, y_lo, y_hi],
        [ca.vertcat(*[margins[k] for k in FACETS])],
        ["V", "mu", "a", "c", "y_lo", "y_hi"],
        ["margins"],
    )


# ---- steps 6-7: the car's rotation centres and the radius limit -------------------------
def car_block_twist(radius: Any, axle_to_block: Any, lateral_offset: Any, turn: int) -> Wrench:
    """Block twist (block frame, unit |omega|) when the car turns about its rear-axle line.

    The rotation centre is at q = (-D, turn * R - e) in the block frame (R > 0 the
    rear-axle radius, turn = +1 left / -1 right, e the block's lateral offset);
    the block centre's velocity is omega z x (0 - q) with omega = turn.
    """
    qx, qy = -axle_to_block, turn * radius - lateral_offset
    return (turn * qy, -turn * qx, turn)


def _lower_bound(constraint: Any, radius: Any) -> Any:
    """For a constraint alpha R + beta >= 0 (linear in R), the least admissible radius.

    -inf: every radius satisfies it; +inf: no radius does.  A constraint that
    tightens as R grows (alpha < 0) cannot occur for the motion cone, because
    V(R) tends to a pure push (1, 0, 0), which sticks; it is reported as +inf,
    the conservative answer.
    """
    alpha = ca.jacobian(constraint, radius)
    beta = ca.substitute(constraint, radius, 0)
    constant = ca.if_else(beta >= 0, -ca.inf, ca.inf)
    return ca.if_else(alpha > 0, -beta / alpha, ca.if_else(alpha == 0, constant, ca.inf))


@lru_cache(maxsize=1)
def ellipsoid_function() -> ca.Function:
    """mu, a, D, e, c -> (R_left, R_right, R_left_friction, R_left_rotation, R_right_friction, R_right_rotation).

    Minimum rear-axle turning radii (m) keeping the block's twist inside the
    motion cone, per side, and the bounds of the friction and rotation facets.
    """
    mu, a, d, e, c, radius = (ca.SX.sym(n) for n in ("mu", "a", "D", "e", "c", "R"))
    normals = inward_facet_normals(motion_cone_edges(mu, a, c))
    outputs = []
    for turn in (1, -1):
        twist = car_block_twist(radius, d, e, turn)
        bounds = {k: _lower_bound(_dot(n, twist), radius) for k, n in normals.items()}
        friction = ca.fmax(*[bounds[k] for k in FRICTION_FACETS])
        rotation = ca.fmax(*[bounds[k] for k in ROTATION_FACETS])
        outputs.append((ca.fmax(ca.fmax(friction, rotation), 0), friction, rotation))
    (r_left, f_left, rot_left), (r_right, f_right, rot_right) = outputs
    return ca.Function(
        "ellipsoid_radius_limits",
        [mu, a, d, e, c],
        [r_left, r_right, f_left, rot_left, f_right, rot_right],
        ["mu", "a", "D", "e", "c"],
        ["R_left", "R_right", "R_left_friction", "R_left_rotation", "R_right_friction", "R_right_rotation"],
    )


@lru_cache(maxsize=1)
def stable_function() -> ca.Function:
    """mu, a, D, e -> (R_left, R_right): Lynch-Mason STABLE no-slip bound on the rear-axle radius (m).

    Turning left the bumper must push the block towards +y, so the binding
    friction edge is (1, +mu); the rotation centre q must satisfy
    (q - p) . (1, +mu) >= 0 for every footprint corner p (mirror for the right).
    """
    mu, a, d, e, radius = (ca.SX.sym(n) for n in ("mu", "a", "D", "e", "R"))
    corners = [(sx * a, sy * a) for sx in (1, -1) for sy in (1, -1)]
    radii = []
    for turn in (1, -1):
        qx, qy = -d, turn * radius - e
        edge = (1, turn * mu)
        bounds = [_lower_bound((qx - px) * edge[0] + (qy - py) * edge[1], radius) for px, py in corners]
        radii.append(ca.fmax(ca.fmax(ca.fmax(bounds[0], bounds[1]), ca.fmax(bounds[2], bounds[3])), 0))
    return ca.Function("stable_radius_limits", [mu, a, d, e], radii, ["mu", "a", "D", "e"], ["R_left", "R_right"])


# ---- numerical evaluation over arrays ------------------------------------------------------
@lru_cache(maxsize=64)
def _mapped(name: str, n: int) -> ca.Function:
    base = {"ellipsoid": ellipsoid_function, "stable": stable_function, "motion_cone": motion_cone_function}[name]()
    return base if n == 1 else base.map(n)


def evaluate(name: str, *args: ArrayLike) -> list[NDArray[np.float64]]:
    """Evaluate a derived function (``ellipsoid``, ``stable``) on broadcast numpy arrays of parameters.

    Returns one array per output, with the broadcast shape of the inputs.
    """
    arrays = np.broadcast_arrays(*[np.asarray(x, dtype=float) for x in args])
    shape = arrays[0].shape
    n = max(1, int(np.prod(shape)))
    outputs = _mapped(name, n)(*[x.reshape(1, n) for x in arrays])
    if not isinstance(outputs, (list, tuple)):
        outputs = [outputs]
    return [np.asarray(o, dtype=float).reshape(shape) for o in outputs]


def motion_cone_margins(
    twists: ArrayLike, mu: float, a: float, c: float, y_lo: float | None = None, y_hi: float | None = None
) -> NDArray[np.float64]:
    """Margins ``(..., 4)`` of block twists ``(..., 3)`` to the motion cone's facets (FACETS order)."""
    v = np.asarray(twists, dtype=float)
    flat = v.reshape(-1, 3)
    n = flat.shape[0]
    lo = -a if y_lo is None else y_lo
    hi = a if y_hi is None else y_hi
    out = _mapped("motion_cone", n)(flat.T, mu, a, c, lo, hi)
    return np.asarray(out, dtype=float).T.reshape(v.shape[:-1] + (4,))
