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

Step 8 puts the speed in (docs/pushing.md, "The speed-aware stable set"): steps 1-7 are
quasistatic, the bumper only balances floor friction.  At speed v the block also needs its
centripetal force m omega^2 rho, and the bumper must supply it too.  With the ellipsoidal limit
surface scaled to the floor friction (f_max = mu_g m g) the contact wrench the bumper must supply
is that of an *effective twist* V_eff = V + (|V|_c / (mu_g g)) omega (-V_y, V_x, 0)
(:func:`effective_twist`), and the push sticks iff V_eff is in the motion cone of step 5
(:func:`speed_aware_expressions`).  The mass cancels; V_eff -> V as v -> 0.  The bound on R is no
longer linear, so :func:`speed_aware_radii` finds it by bisection on the same expressions.

Every step is an SX expression; the ``*_function()`` builders turn them into
:class:`casadi.Function` objects once (cached), and :func:`evaluate` maps them
over numpy parameter arrays.  :func:`motion_cone_expressions` and
:func:`speed_aware_expressions` return the same expressions for symbolic use, e.g. as
constraints of an MPC.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushing_mechanics.contact import FACETS, Wrench, contact_wrench_edges

FACETS_ORDER = tuple(FACETS)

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
def car_block_twist(radius: Any, axle_to_block: Any, lateral_offset: Any, turn: Any) -> Wrench:
    """Block twist (block frame, unit |omega|) when the car turns about its rear-axle line.

    The rotation centre is at q = (-D, turn * R - e) in the block frame (R > 0 the
    rear-axle radius, turn = +1 left / -1 right (a number or a symbol), e the block's lateral offset);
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


# ---- step 8: the speed (the block's inertia) -------------------------------------------------
GRAVITY_M_S2 = 9.81
"""Standard gravity (m/s^2), the default of every ``gravity`` parameter (as in the pybullet check)."""

SPEED_SMOOTHING_M_S = 1e-6
"""Default ``smoothing`` (m/s) of :func:`effective_twist`: keeps |V|_c differentiable at V = 0 (a push step
of an MPC may stand still); it changes V_eff by a relative 1e-12 at 1 mm/s and less at any real speed."""


def block_acceleration(twist: Any) -> tuple[Any, Any]:
    """Acceleration (m/s^2, block frame) of the block centre moving rigidly with a constant ``twist``.

    ``twist`` = (V_x, V_y, omega): the centre's velocity (m/s) and the angular velocity (rad/s) in the block
    frame.  Constant in the rotating block frame (constant speed and steering), the centre's world velocity
    turns at omega, so its acceleration is omega z x (V_x, V_y) = omega (-V_y, V_x): the centripetal
    acceleration omega^2 rho towards the rotation centre, rho the centre's distance from it.
    """
    return (-twist[2] * twist[1], twist[2] * twist[0])


def effective_twist(
    twist: Any, c: Any, floor_mu: Any, gravity: Any = GRAVITY_M_S2, smoothing: Any = SPEED_SMOOTHING_M_S
) -> Wrench:
    """The quasistatic twist whose floor-friction wrench equals the contact wrench needed at ``twist`` (block frame).

    Newton for the block (mass m, centre = centre of mass, steady motion: no angular acceleration) under the
    bumper's contact wrench W and the floor's friction -F_floor: W = F_floor + m (a_x, a_y, 0), with ``a`` the
    centripetal acceleration of :func:`block_acceleration`.  The floor friction is the ellipsoidal limit
    surface with f_max = mu_g m g: F_floor = f_max (V_x, V_y, c^2 omega) / |V|_c, |V|_c = sqrt(V_x^2 + V_y^2 +
    (c omega)^2).  The limit surface's map F -> (f_x, f_y, m / c^2) is linear, so W / f_max * |V|_c is the
    wrench of the twist V + (|V|_c / (mu_g g)) (a_x, a_y, 0): W is in the wrench cone iff this twist is in the
    motion cone.  The mass cancels.  Units: ``twist`` m/s, m/s, rad/s; ``c`` m; ``floor_mu`` (block-floor
    friction, > 0) none; ``gravity`` m/s^2; ``smoothing`` (m/s) is added in quadrature to |V|_c
    (:data:`SPEED_SMOOTHING_M_S`; 0 for the exact value).  Arguments may be SX, MX or numbers.
    """
    norm = ca.sqrt(twist[0] ** 2 + twist[1] ** 2 + (c * twist[2]) ** 2 + smoothing**2)
    lag = norm / (floor_mu * gravity)  # (s): the acceleration over the floor's friction deceleration, times |V|_c
    ax, ay = block_acceleration(twist)
    return (twist[0] + lag * ax, twist[1] + lag * ay, twist[2])


def speed_aware_expressions(
    twist: Any,
    mu: Any,
    a: Any,
    c: Any,
    floor_mu: Any,
    gravity: Any = GRAVITY_M_S2,
    y_lo: Any = None,
    y_hi: Any = None,
    smoothing: Any = SPEED_SMOOTHING_M_S,
) -> dict[str, Any]:
    """Signed margins of ``twist`` (m/s, m/s, rad/s; block frame) to the speed-aware stable set's facets.

    The margins of :func:`motion_cone_expressions` for :func:`effective_twist`: the contact sticks, and also
    supplies the block's centripetal force, iff every margin is >= 0.  As the speed goes to 0 they become the
    motion cone's (scaled by the speed).  Arguments may be SX, MX or numbers.
    """
    return motion_cone_expressions(effective_twist(twist, c, floor_mu, gravity, smoothing), mu, a, c, y_lo, y_hi)


SPEED_AWARE_INPUTS = ("R", "turn", "v", "mu", "a", "D", "e", "c", "floor_mu", "g")


@lru_cache(maxsize=1)
def speed_aware_function() -> ca.Function:
    """R, turn, v, mu, a, D, e, c, floor_mu, g -> the four margins (FACETS order) of the car's push at radius R.

    The car turns about its rear-axle line at radius R (m; ``turn`` +1 left, -1 right) with rear-axle speed v
    (m/s), so omega = turn v / R and the block twist is (v / R) :func:`car_block_twist`; the margins are
    :func:`speed_aware_expressions` without smoothing (v > 0 here).
    """
    syms = {n: ca.SX.sym(n) for n in SPEED_AWARE_INPUTS}
    r, v = syms["R"], syms["v"]
    unit = car_block_twist(r, syms["D"], syms["e"], syms["turn"])
    twist = tuple(v / r * x for x in unit)
    margins = speed_aware_expressions(
        twist, syms["mu"], syms["a"], syms["c"], syms["floor_mu"], syms["g"], smoothing=0.0
    )
    return ca.Function(
        "speed_aware_margins",
        list(syms.values()),
        [ca.vertcat(*[margins[k] for k in FACETS])],
        list(SPEED_AWARE_INPUTS),
        ["margins"],
    )


# ---- numerical evaluation over arrays ------------------------------------------------------
@lru_cache(maxsize=64)
def _mapped(name: str, n: int) -> ca.Function:
    base = {
        "ellipsoid": ellipsoid_function,
        "stable": stable_function,
        "motion_cone": motion_cone_function,
        "speed_aware": speed_aware_function,
    }[name]()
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


ROOT_REL_TOL = 1e-13
"""The relative bracket width (hi / lo - 1) at which :func:`speed_aware_radii` stops."""


def speed_aware_radii(
    mu: ArrayLike,
    a: ArrayLike,
    d: ArrayLike,
    e: ArrayLike,
    c: ArrayLike,
    speed: ArrayLike,
    floor_mu: ArrayLike,
    gravity: ArrayLike = GRAVITY_M_S2,
) -> list[NDArray[np.float64]]:
    """The speed-aware :func:`ellipsoid_function`: least rear-axle radii (m) at rear-axle speed ``speed`` (m/s).

    Returns (R_left, R_right, R_left_friction, R_left_rotation, R_right_friction, R_right_rotation) on the
    broadcast shape of the inputs (as :func:`evaluate`); ``floor_mu`` (> 0) is the block-floor friction,
    ``gravity`` in m/s^2.  Per side and facet group (friction, rotation) the radius is the least R at which
    the group's margins of :func:`speed_aware_function` are >= 0.  It is bracketed from below by the
    quasistatic bound (the speed strictly tightens the binding facets: the centripetal term adds
    omega^2 (-D, R - e) to the effective twist, which raises |V_y| and lowers V_x) and from above by doubling
    (a long radius is a nearly straight, slowly turning push, which sticks), then found by regula falsi with
    the Illinois step (a bracket kept throughout) to a relative width of :data:`ROOT_REL_TOL`; the upper,
    sticking end is returned.  It takes each group's margin to change sign once in R (the conditions are sums
    of terms monotone in R; the tests check the margins on a grid above the radius).  At speed 0 the result
    is the quasistatic one, exactly.
    """
    arrays = np.broadcast_arrays(*[np.asarray(x, dtype=float) for x in (mu, a, d, e, c, speed, floor_mu, gravity)])
    shape = arrays[0].shape
    mu_, a_, d_, e_, c_, v_, mg_, g_ = (x.reshape(-1) for x in arrays)
    n = mu_.size
    quasi = np.concatenate(evaluate("ellipsoid", mu_, a_, d_, e_, c_)[2:]).astype(float)
    # The four roots per point, stacked: (left, friction), (left, rotation), (right, friction), (right, rotation).
    turn = np.repeat([1.0, 1.0, -1.0, -1.0], n)
    group = np.repeat([0, 1, 0, 1], n)  # 0: friction facets, 1: rotation facets
    params = [np.tile(x, 4) for x in (v_, mu_, a_, d_, e_, c_, mg_, g_)]
    moving = params[0] > 0.0
    friction_rows = [FACETS_ORDER.index(k) for k in FRICTION_FACETS]
    rotation_rows = [FACETS_ORDER.index(k) for k in ROTATION_FACETS]

    def margin(radius: NDArray[np.float64]) -> NDArray[np.float64]:
        """The group's least margin at ``radius`` (>= 0: sticks)."""
        values = np.asarray(_mapped("speed_aware", radius.size)(radius, turn, *params), dtype=float).reshape(4, -1)
        return np.where(group == 0, values[friction_rows].min(axis=0), values[rotation_rows].min(axis=0))

    lo = np.maximum(quasi, 1e-9 * params[3])  # a positive start for the doubling (the bounds are > 0 anyway)
    hi = lo.copy()
    m_lo = m_hi = margin(hi)
    for _ in range(200):  # doubling: a factor 2^200 covers any radius that sticks at all
        short = moving & (m_hi < 0.0)
        if not short.any():
            break
        lo, m_lo = np.where(short, hi, lo), np.where(short, m_hi, m_lo)
        hi = np.where(short, 2.0 * hi, hi)
        m_hi = np.where(short, margin(hi), m_hi)
    side = np.zeros(lo.size)  # which end moved last (+1 hi, -1 lo): the Illinois step halves the other's value
    for _ in range(200):
        open_ = moving & (m_lo < 0.0) & (hi / lo - 1.0 >= ROOT_REL_TOL)
        if not open_.any():
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            mid = hi - m_hi * (hi - lo) / (m_hi - m_lo)
        mid = np.where(np.isfinite(mid), mid, 0.5 * (lo + hi))
        # Kept a little inside the bracket, so that an end already at the root is closed in on from the other side.
        step = 0.4 * ROOT_REL_TOL * hi
        mid = np.where(open_, np.clip(mid, lo + step, hi - step), hi)
        m_mid = margin(mid)
        up = open_ & (m_mid >= 0.0)  # mid sticks: the new upper end
        down = open_ & ~up
        m_lo = np.where(up & (side > 0), 0.5 * m_lo, m_lo)
        m_hi = np.where(down & (side < 0), 0.5 * m_hi, m_hi)
        hi, m_hi = np.where(up, mid, hi), np.where(up, m_mid, m_hi)
        lo, m_lo = np.where(down, mid, lo), np.where(down, m_mid, m_lo)
        side = np.where(up, 1.0, np.where(down, -1.0, side))
    bounds = np.where(moving, hi, quasi)
    fl, rl, fr, rr = (bounds[i * n : (i + 1) * n] for i in range(4))
    left, right = np.maximum(np.maximum(fl, rl), 0.0), np.maximum(np.maximum(fr, rr), 0.0)
    return [x.reshape(shape) for x in (left, right, fl, rl, fr, rr)]
