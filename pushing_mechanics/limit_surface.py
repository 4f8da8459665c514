"""The ellipsoidal limit surface in closed form, for numerical code.

:mod:`pushing_mechanics.derivation` derives the wrench-to-twist map by
differentiating H symbolically; this is the same map, (1/2) grad H, written
out for numpy (a test checks that the two agree).
"""

from __future__ import annotations

from typing import Any


def twist_of_wrench(force: Any, c: float) -> tuple[Any, Any, Any]:
    """Block twist direction (v_x, v_y, omega) for a contact wrench (f_x, f_y, m) on the limit surface.

    With H = f_x^2 + f_y^2 + (m / c)^2 the twist is along grad H, i.e. (f_x, f_y, m / c^2).
    """
    return (force[0], force[1], force[2] / c**2)
