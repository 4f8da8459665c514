"""Pictures of the derivation: the paper's five-panel pushing figure and R_min / phi_push against mu.

Returns matplotlib figures (Agg backend); callers save them.  Panels of
:func:`pushing_figure`, in the block frame of :mod:`pushing_mechanics.geometry`:

a. the line contact as two point contacts with their friction cones;
b. the ellipsoidal limit surface with the composite wrench cone's edges on it;
c. the cone's boundary wrenches mapped to twists (the surface normals there);
d. the stable set (motion cone) on the unit twist sphere, with the twists the
   car gives the block for every turning radius (stable ones solid);
e. the car's full controls against the stable pushing controls.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle
from numpy.typing import NDArray

from pushing_mechanics.contact import FACETS, contact_points, contact_wrench_edges, friction_cone_edges
from pushing_mechanics.derivation import GRAVITY_M_S2, car_block_twist, motion_cone_margins
from pushing_mechanics.geometry import PusherGeometry
from pushing_mechanics.limit_surface import twist_of_wrench
from pushing_mechanics.limits import (
    FLOOR_MU,
    speed_aware_limits,
    speed_corrected_estimate,
    steering_limit,
    steering_limits,
)

CONE = "#5c2686"
TWIST = "#36cdc4"
STABLE = "#ff1672"
GREY = "0.6"
FAST = "#e07a00"

# Paper and upstream reference points (docs/pushing.md), for the MuSHR car and a centred 0.1 m cube.
PAPER_POINT = {"mu": 0.6, "r_min_m": 1.6, "steer_rad": 0.17}
UPSTREAM_POINT = {"mu": 0.214, "r_min_m": 1.916, "steer_rad": 0.150}


def _on_surface(force: NDArray[np.float64], c: float) -> NDArray[np.float64]:
    """Scale a wrench onto the limit surface H = 1."""
    h = force[0] ** 2 + force[1] ** 2 + (force[2] / c) ** 2
    return force / math.sqrt(h)


def _arc(p: NDArray[np.float64], q: NDArray[np.float64], norm: Any, n: int = 40) -> NDArray[np.float64]:
    """Points from p to q along the surface given by ``norm`` (projection of the chord)."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    chord = (1 - t) * p + t * q
    return np.array([x / norm(x) for x in chord])


def _ellipsoid_mesh(c: float, scale_m: float) -> tuple[NDArray[np.float64], ...]:
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 40), np.linspace(0, np.pi, 20))
    return np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), c * np.cos(v) / scale_m


def pushing_figure(
    mu: float, geometry: PusherGeometry | None = None, steer_full: float | None = None, v_max: float = 0.4
) -> Figure:
    """The five-panel stable-pushing figure for friction ``mu`` and ``geometry``.

    ``steer_full`` (rad): the car's steering range in panel e (default ``geometry.steer_max``).
    """
    g = geometry or PusherGeometry()
    if steer_full is None:
        steer_full = g.steer_max
    a, c, d = g.half_side, g.c, g.axle_to_block
    ellipsoid = steering_limit(mu, g)
    stable = steering_limit(mu, g, "stable")
    edges = {k: np.array(w, dtype=float) for k, w in contact_wrench_edges(mu, a).items()}
    fig = Figure(figsize=(19, 4.3), layout="constrained")
    fig.suptitle(
        f"Stable pushing, mu = {mu:g}, block {g.block_size:g} m, D = {d:.3g} m: "
        f"R_min {ellipsoid.r_min_m:.3f} m / phi_push {ellipsoid.steer_max_rad:.3f} rad (ellipsoid), "
        f"{stable.r_min_m:.3f} m / {stable.steer_max_rad:.3f} rad (STABLE)",
        fontsize=10,
    )

    # (a) contact and friction cones
    ax = fig.add_subplot(1, 5, 1)
    ax.add_patch(Rectangle((-a, -a), 2 * a, 2 * a, fc="#f4d676", ec="k"))
    ax.add_patch(Rectangle((-a - 0.02, -2.2 * a), 0.02, 4.4 * a, fc="0.3", ec="k"))
    length = 1.6 * a
    for point in contact_points(a):
        for fx, fy in friction_cone_edges(mu):
            s = length / math.hypot(fx, fy)
            ax.annotate(
                "",
                xy=(point[0] + s * fx, point[1] + s * fy),
                xytext=point,
                arrowprops={"arrowstyle": "-|>", "color": CONE, "lw": 1.5},
            )
        wedge = [point, (point[0] + length, point[1] + length * mu), (point[0] + length, point[1] - length * mu)]
        ax.add_patch(Polygon(wedge, closed=True, fc=CONE, alpha=0.15, ec="none"))
        ax.plot(*point, "o", color="k", ms=4)
    ax.set_xlim(-2.2 * a, 2.2 * a)
    ax.set_ylim(-2.2 * a, 2.2 * a)
    ax.set_aspect("equal")
    ax.set_title("a. contact: two point contacts,\nfriction cones (1, ±mu)", fontsize=9)
    ax.set_xlabel("x (m), push direction", fontsize=8)
    ax.tick_params(labelsize=7)

    # (b) limit surface with the wrench cone, (c) boundary wrenches mapped to twists
    on_ls = {k: _on_surface(w, c) for k, w in edges.items()}
    scale_m = c  # plot m / c so the ellipsoid shows as a sphere
    for index, title in (
        (2, "b. limit surface H = 1\nand composite wrench cone"),
        (3, "c. boundary wrenches\nmapped to twists (normals)"),
    ):
        ax3 = fig.add_subplot(1, 5, index, projection="3d")
        x, y, z = _ellipsoid_mesh(c, scale_m)
        ax3.plot_wireframe(x, y, z, color=GREY, lw=0.3, alpha=0.5)
        for p in on_ls.values():
            ax3.plot([0, p[0]], [0, p[1]], [0, p[2] / scale_m], color=CONE, lw=1.5)
        for i, j in FACETS.values():
            path = _arc(on_ls[i], on_ls[j], lambda f: math.sqrt(f[0] ** 2 + f[1] ** 2 + (f[2] / c) ** 2))
            ax3.plot(path[:, 0], path[:, 1], path[:, 2] / scale_m, color=CONE, lw=2)
        if index == 3:
            for p in on_ls.values():
                n = np.array(twist_of_wrench(p, c)) * np.array([1, 1, c**2 / scale_m])  # grad H in plot units
                n = 0.6 * n / np.linalg.norm(n)
                ax3.quiver(p[0], p[1], p[2] / scale_m, n[0], n[1], n[2], color=TWIST, lw=1.8)
        ax3.set_xlabel("f_x", fontsize=8)
        ax3.set_ylabel("f_y", fontsize=8)
        ax3.set_zlabel("m / c", fontsize=8, labelpad=-2)
        ax3.set_title(title, fontsize=9)
        ax3.tick_params(labelsize=6)

    # (d) stable set on the unit twist sphere (omega scaled by a so all axes are m/s)
    ax3 = fig.add_subplot(1, 5, 4, projection="3d")
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 40), np.linspace(0, np.pi, 20))
    ax3.plot_wireframe(np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v), color=GREY, lw=0.3, alpha=0.5)
    unit = {k: np.array(twist_of_wrench(w, c)) * np.array([1, 1, a]) for k, w in edges.items()}
    unit = {k: t / np.linalg.norm(t) for k, t in unit.items()}
    for t in unit.values():
        ax3.plot([0, t[0]], [0, t[1]], [0, t[2]], color=TWIST, lw=1.2)
    for i, j in FACETS.values():
        path = _arc(unit[i], unit[j], np.linalg.norm)
        ax3.plot(path[:, 0], path[:, 1], path[:, 2], color=TWIST, lw=2)
    radii = np.geomspace(0.2 * ellipsoid.r_min_m, 60 * ellipsoid.r_min_m, 200)
    for turn in (1, -1):
        twists = np.array([car_block_twist(r, d, g.lateral_offset, turn) for r in radii], dtype=float)
        inside = motion_cone_margins(twists, mu, a, c).min(axis=1) >= 0
        shown = twists * np.array([1, 1, a])
        shown /= np.linalg.norm(shown, axis=1, keepdims=True)
        ax3.plot(*shown[~inside].T, color="k", lw=1, ls=":")
        ax3.plot(*shown[inside].T, color=STABLE, lw=2.5)
    ax3.set_xlabel("v_x", fontsize=8)
    ax3.set_ylabel("v_y", fontsize=8)
    ax3.set_zlabel("a omega", fontsize=8, labelpad=-2)
    ax3.set_title("d. stable set on the unit sphere;\ncar twists (stable solid)", fontsize=9)
    ax3.tick_params(labelsize=6)

    # (e) full vs stable controls
    ax = fig.add_subplot(1, 5, 5)
    ax.add_patch(
        Rectangle((-steer_full, -v_max), 2 * steer_full, 2 * v_max, fc=GREY, alpha=0.35, label="car's controls")
    )
    for lim, color, name in ((stable, "#2a6f97", "STABLE"), (ellipsoid, STABLE, "ellipsoid")):
        left, right = min(lim.steer_left_rad, steer_full), min(lim.steer_right_rad, steer_full)
        label = f"stable pushing, {name}: ±{lim.steer_max_rad:.3f} rad"
        ax.add_patch(Rectangle((-right, 0), left + right, v_max, fc=color, alpha=0.45, label=label))
    ax.axvline(0.17, color="k", ls="--", lw=0.8)
    ax.axvline(-0.17, color="k", ls="--", lw=0.8, label="paper's clip ±0.17 rad")
    ax.set_xlim(-1.15 * steer_full, 1.15 * steer_full)
    ax.set_ylim(-1.15 * v_max, 1.15 * v_max)
    ax.set_xlabel("steering phi (rad), + left", fontsize=8)
    ax.set_ylabel("speed v (m/s)", fontsize=8)
    ax.set_title("e. full vs stable controls", fontsize=9)
    ax.legend(fontsize=6, loc="lower left")
    ax.tick_params(labelsize=7)
    return fig


def is_reference_geometry(geometry: PusherGeometry) -> bool:
    """True for the geometry the paper's and the upstream script's numbers belong to.

    The MuSHR car (L 0.29 m, bumper 0.07 m ahead of the front axle) and a centred 0.1 m cube.
    Both reference points are friction-bound (R = D / mu), so the pressure distribution, the
    bumper's width and the car's steering limit do not change them and are not compared.
    """
    reference = PusherGeometry()
    return all(
        math.isclose(getattr(geometry, name), getattr(reference, name), rel_tol=0.0, abs_tol=1e-9)
        for name in ("wheelbase", "bumper_offset", "block_size", "lateral_offset")
    )


def sweep_figure(
    mu: NDArray[np.float64],
    geometry: PusherGeometry | None = None,
    steer_push: float | None = 0.17,
    speed: float | None = None,
    floor_mu: float = FLOOR_MU,
    gravity: float = GRAVITY_M_S2,
) -> Figure:
    """R_min and phi_push against mu for both models, with the car's steering limit phi_max.

    Dashed lines: phi_max (``geometry.steer_max``) and its radius L / tan(phi_max), below which
    the car cannot turn whatever the friction, and the planner's default push steering
    ``steer_push`` (rad; None: not drawn).  Every dashed line has a legend entry.  The paper's
    and the upstream script's points are marked only for their geometry
    (:func:`is_reference_geometry`) and only inside the plotted range of mu.  With a ``speed``
    (m/s), also the speed-aware ellipsoid limit there (block-floor ``floor_mu``, ``gravity`` m/s^2).
    """
    g = geometry or PusherGeometry()
    ell = steering_limits(mu, g, "ellipsoid")
    stb = steering_limits(mu, g, "stable")
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax_r, ax_p = fig.subplots(1, 2)
    curves = [(ell, "ellipsoid limit surface", STABLE, "-"), (stb, "Lynch-Mason STABLE", "#2a6f97", "-")]
    if speed is not None:
        fast = speed_aware_limits(mu, speed, g, floor_mu, gravity)
        curves.append((fast, f"ellipsoid at {speed:g} m/s (speed-aware)", FAST, "-."))
    for data, label, color, style in curves:
        ax_r.plot(mu, data["r_min_m"], color=color, ls=style, label=label)
        ax_p.plot(mu, data["steer_max_rad"], color=color, ls=style, label=label)
    r_car = g.wheelbase / math.tan(g.steer_max)
    ax_p.axhline(
        g.steer_max, color="#b23a48", ls="--", lw=1.0, label=f"car's steering limit phi_max {g.steer_max:.3g} rad"
    )
    ax_r.axhline(r_car, color="#b23a48", ls="--", lw=1.0, label=f"car's least radius L / tan(phi_max) {r_car:.3f} m")
    if steer_push is not None:
        r_push = g.wheelbase / math.tan(steer_push)
        ax_p.axhline(steer_push, color="k", ls="--", lw=0.8, label=f"planner's default phi_push {steer_push:g} rad")
        ax_r.axhline(r_push, color="k", ls="--", lw=0.8, label=f"planner's default phi_push: R {r_push:.3f} m")
    lo, hi = float(np.min(mu)), float(np.max(mu))
    for ax, key in ((ax_r, "r_min_m"), (ax_p, "steer_rad")):
        if is_reference_geometry(g):
            if lo <= PAPER_POINT["mu"] <= hi:
                ax.plot(PAPER_POINT["mu"], PAPER_POINT[key], "k*", ms=11, label="paper: mu 0.6 -> 1.6 m -> 0.17 rad")
            if lo <= UPSTREAM_POINT["mu"] <= hi:
                ax.plot(UPSTREAM_POINT["mu"], UPSTREAM_POINT[key], "kx", ms=8, mew=2, label="upstream script: mu 0.214")
        ax.set_xlabel("bumper-block friction mu", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    ax_r.set_ylabel("R_min (m), rear axle", fontsize=9)
    ax_p.set_ylabel("phi_push = atan(L / R_min) (rad)", fontsize=9)
    fig.suptitle(
        f"Steering limit while pushing (L {g.wheelbase:g} m, D {g.axle_to_block:g} m, block {g.block_size:g} m, "
        f"pressure {g.pressure})",
        fontsize=10,
    )
    return fig


def speed_sweep_figure(
    mu: NDArray[np.float64],
    speed: NDArray[np.float64],
    geometry: PusherGeometry | None = None,
    floor_mu: float = FLOOR_MU,
    gravity: float = GRAVITY_M_S2,
) -> Figure:
    """The speed-aware ellipsoid R_min and phi_push against the push speed (m/s), one curve per mu.

    Beside each curve, dotted, the first-order estimate (D + v^2 / (mu_g g)) / mu; the value at speed 0
    is the quasistatic limit.  Dashed: the car's phi_max and its radius L / tan(phi_max).
    """
    g = geometry or PusherGeometry()
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax_r, ax_p = fig.subplots(1, 2)
    colors = [f"C{i % 10}" for i in range(len(mu))]
    for m, color in zip(np.asarray(mu, dtype=float), colors, strict=True):
        fast = speed_aware_limits(m, speed, g, floor_mu, gravity)
        estimate = speed_corrected_estimate(m, speed, g, floor_mu, gravity)
        ax_r.plot(speed, fast["r_min_m"], color=color, label=f"mu {m:g}")
        ax_r.plot(speed, estimate, color=color, ls=":", lw=1.0)
        ax_p.plot(speed, fast["steer_max_rad"], color=color, label=f"mu {m:g}")
        ax_p.plot(speed, np.arctan(g.wheelbase / estimate), color=color, ls=":", lw=1.0)
    ax_r.plot([], [], color="k", ls=":", lw=1.0, label="estimate (D + v^2/(mu_g g))/mu")
    r_car = g.wheelbase / math.tan(g.steer_max)
    ax_p.axhline(g.steer_max, color="#b23a48", ls="--", lw=1.0, label=f"car's phi_max {g.steer_max:.3g} rad")
    ax_r.axhline(r_car, color="#b23a48", ls="--", lw=1.0, label=f"car's least radius {r_car:.3f} m")
    for ax in (ax_r, ax_p):
        ax.set_xlabel("push speed v (m/s), rear axle", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    ax_r.set_ylabel("speed-aware R_min (m), rear axle", fontsize=9)
    ax_p.set_ylabel("phi_push = atan(L / R_min) (rad)", fontsize=9)
    fig.suptitle(
        f"Steering limit while pushing at speed (ellipsoid, floor mu {floor_mu:g}, g {gravity:g} m/s^2; "
        f"L {g.wheelbase:g} m, D {g.axle_to_block:g} m, block {g.block_size:g} m)",
        fontsize=10,
    )
    return fig
