"""Line contact of a flat bumper on a block face, as two point contacts (block frame).

Written with plain arithmetic so the same functions build numbers (floats,
numpy) and symbols (CasADi SX/MX): the symbolic derivation and the numerical
sliding model share one statement of the contact geometry.

Block frame (see :mod:`pushing_mechanics.geometry`): centre at the origin, push
along +x, the bumper on the face x = -a; the contact normal (force on the
block) is +x.  A contact segment from y = y_lo to y = y_hi on that face
(normally the whole face, y in [-a, a]) acts as its two end points.
"""

from __future__ import annotations

from typing import Any

Vec2 = tuple[Any, Any]
Wrench = tuple[Any, Any, Any]  # (f_x, f_y, m_z): force (N) and moment about the block centre (N m)


def contact_points(a: Any, y_lo: Any = None, y_hi: Any = None) -> tuple[Vec2, Vec2]:
    """End points r1 (the +y end) and r2 (the -y end) of the contact segment on the face x = -a."""
    y_hi = a if y_hi is None else y_hi
    y_lo = -a if y_lo is None else y_lo
    return (-a, y_hi), (-a, y_lo)


def friction_cone_edges(mu: Any) -> tuple[Vec2, Vec2]:
    """Edges of the Coulomb friction cone on the block for normal +x: (1, +mu) and (1, -mu)."""
    return (1, mu), (1, -mu)


def wrench(point: Vec2, force: Vec2) -> Wrench:
    """Planar wrench of ``force`` applied at ``point``: (f_x, f_y, r_x f_y - r_y f_x)."""
    return (force[0], force[1], point[0] * force[1] - point[1] * force[0])


def contact_wrench_edges(mu: Any, a: Any, y_lo: Any = None, y_hi: Any = None) -> dict[str, Wrench]:
    """The four edges of the composite wrench cone of the line contact.

    Keys: ``"1+"``, ``"1-"`` (contact r1 with friction edge (1, +mu) / (1, -mu)),
    ``"2+"``, ``"2-"`` (contact r2).  With the full face (y in [-a, a]) these are
    (1, mu, -a(1+mu)), (1, -mu, -a(1-mu)), (1, mu, a(1-mu)), (1, -mu, a(1+mu)).
    """
    r1, r2 = contact_points(a, y_lo, y_hi)
    up, down = friction_cone_edges(mu)
    return {"1+": wrench(r1, up), "1-": wrench(r1, down), "2+": wrench(r2, up), "2-": wrench(r2, down)}


# The cone's facets, each spanned by two adjacent edges: the two "friction" facets
# (both contacts at the same edge of their friction cones: the contact is about to
# slide along the face) and the two "rotation" facets (both edges at one contact:
# the other end is about to lift off and the block to pivot about this end).
FACETS: dict[str, tuple[str, str]] = {
    "friction+": ("1+", "2+"),
    "rotation2": ("2+", "2-"),
    "friction-": ("2-", "1-"),
    "rotation1": ("1-", "1+"),
}
