"""pushing_mechanics: the symbolic derivation against closed forms, an NNLS oracle, the sliding model."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from scipy.optimize import nnls

from pushing_mechanics.contact import FACETS, contact_wrench_edges
from pushing_mechanics.derivation import (
    motion_cone_margins,
    speed_aware_expressions,
    speed_aware_function,
    twist_of_wrench_function,
)
from pushing_mechanics.errors import MechanicsInputError
from pushing_mechanics.geometry import PusherGeometry, pressure_c
from pushing_mechanics.limit_surface import twist_of_wrench
from pushing_mechanics.limits import (
    speed_aware_limit,
    speed_aware_limits,
    speed_corrected_estimate,
    steering_limit,
    steering_limits,
)
from pushing_mechanics.sliding import all_consistent_modes, car_pusher_twist, quasistatic_contact

MUSHR = PusherGeometry()
L, D = 0.29, 0.41


# ---- independent oracles (docs/pushing.md, "The derivation, step by step") --------------------
def oracle_ellipsoid(mu: float, g: PusherGeometry) -> tuple[float, float]:
    a, d = g.block_size / 2, g.wheelbase + g.bumper_offset + g.block_size / 2
    base = max(d / mu, d + g.c**2 / a)
    return g.lateral_offset + base, -g.lateral_offset + base


def oracle_stable(mu: float, g: PusherGeometry) -> tuple[float, float]:
    a = g.block_size / 2
    base = a + (g.wheelbase + g.bumper_offset + 2 * a) / mu
    return g.lateral_offset + base, -g.lateral_offset + base


@pytest.mark.parametrize(
    ("mu", "r_ell", "phi_ell", "r_stable", "phi_stable"),
    [
        (0.142, 2.887, 0.100, 3.289, 0.088),
        (0.214, 1.916, 0.150, 2.200, 0.131),
        (0.25, 1.640, 0.175, 1.890, 0.152),
        (0.30, 1.367, 0.209, 1.583, 0.181),
        (0.60, 0.683, 0.401, 0.817, 0.341),
    ],
)
def test_reference_table(mu: float, r_ell: float, phi_ell: float, r_stable: float, phi_stable: float) -> None:
    ell = steering_limit(mu)
    stable = steering_limit(mu, model="stable")
    assert ell.r_min_m == pytest.approx(r_ell, abs=1e-3)
    assert ell.steer_max_rad == pytest.approx(phi_ell, abs=1e-3)
    assert stable.r_min_m == pytest.approx(r_stable, abs=1e-3)
    assert stable.steer_max_rad == pytest.approx(phi_stable, abs=1e-3)
    assert ell.binding == "friction" and stable.binding == "friction"
    assert ell.r_min_left_m == ell.r_min_right_m == ell.r_min_m


def test_the_papers_pair_does_not_follow_from_the_derivation() -> None:
    # The paper: mu ~ 0.6 -> R 1.6 m -> 0.17 rad.  With MuSHR geometry 1.6 m needs mu ~ 0.256 (ellipsoid).
    assert steering_limit(0.6).r_min_m == pytest.approx(0.683, abs=1e-3)
    assert steering_limit(0.41 / 1.6).r_min_m == pytest.approx(1.6, abs=1e-9)
    assert L / math.tan(0.17) == pytest.approx(1.689, abs=1e-3)


geometries = st.builds(
    lambda wb, b, s, frac, pressure: PusherGeometry(wb, b, s, frac * s / 2, pressure, bumper_width=2 * s),
    st.floats(0.1, 1.0),
    st.floats(0.0, 0.3),
    st.floats(0.02, 0.3),
    st.floats(-1.0, 1.0),
    st.sampled_from(["uniform-square", "disc", "corners"]),
)


@given(st.floats(0.05, 2.0), geometries)
def test_symbolic_matches_closed_forms(mu: float, g: PusherGeometry) -> None:
    ell = steering_limit(mu, g)
    stable = steering_limit(mu, g, "stable")
    left, right = oracle_ellipsoid(mu, g)
    assert ell.r_min_left_m == pytest.approx(left, rel=1e-9, abs=1e-12)
    assert ell.r_min_right_m == pytest.approx(right, rel=1e-9, abs=1e-12)
    assert ell.r_min_m == pytest.approx(max(left, right), rel=1e-9)
    assert ell.steer_max_rad == pytest.approx(math.atan(g.wheelbase / max(left, right)), rel=1e-9)
    s_left, s_right = oracle_stable(mu, g)
    assert stable.r_min_left_m == pytest.approx(s_left, rel=1e-9)
    assert stable.r_min_right_m == pytest.approx(s_right, rel=1e-9)
    d, a = g.axle_to_block, g.half_side
    expected = "friction" if d / mu >= d + g.c**2 / a else "rotation"
    assume(abs(d / mu - (d + g.c**2 / a)) > 1e-9)
    assert ell.binding_left == ell.binding_right == expected


@given(st.floats(0.05, 1.0), geometries)
def test_stable_is_conservative_for_mu_up_to_one(mu: float, g: PusherGeometry) -> None:
    assert steering_limit(mu, g, "stable").r_min_m >= steering_limit(mu, g).r_min_m - 1e-12


def test_lateral_offset_shifts_the_two_sides() -> None:
    g = PusherGeometry(lateral_offset=0.03)
    lim = steering_limit(0.3, g)
    assert lim.r_min_left_m - lim.r_min_right_m == pytest.approx(0.06)
    assert lim.r_min_m == lim.r_min_left_m and lim.steer_right_rad > lim.steer_left_rad


def test_rotation_binds_at_high_friction() -> None:
    lim = steering_limit(1.0)
    a, c = 0.05, pressure_c("uniform-square", 0.1)
    assert lim.binding == "rotation"
    assert lim.r_min_m == pytest.approx(D + c**2 / a)


def test_vectorized_sweep_equals_scalar_calls() -> None:
    mus = np.linspace(0.1, 0.9, 81)
    sweep = steering_limits(mus)
    for i in (0, 17, 80):
        one = steering_limit(float(mus[i]))
        assert sweep["r_min_m"][i] == pytest.approx(one.r_min_m, rel=1e-12)
        assert sweep["steer_max_rad"][i] == pytest.approx(one.steer_max_rad, rel=1e-12)


def test_pressure_distributions() -> None:
    s = 0.1
    assert pressure_c("uniform-square", s) == pytest.approx(0.3826 * s, abs=1e-5)
    assert pressure_c("disc", s) == pytest.approx(2 * (s / math.sqrt(2)) / 3)
    assert pressure_c("corners", s) == pytest.approx(s / math.sqrt(2))
    assert pressure_c(0.03, s) == 0.03
    # a uniform square's mean distance from its centre, by Monte Carlo
    pts = np.random.default_rng(0).uniform(-s / 2, s / 2, size=(400_000, 2))
    assert np.linalg.norm(pts, axis=1).mean() == pytest.approx(pressure_c("uniform-square", s), rel=2e-3)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"block_size": -0.1}, "block_size"),
        ({"wheelbase": 0.0}, "wheelbase"),
        ({"bumper_offset": -0.01}, "bumper_offset"),
        ({"lateral_offset": 0.06}, "offset"),
        ({"pressure": "cloud"}, "pressure"),
        ({"pressure": 0.5}, "pressure"),
    ],
)
def test_bad_geometry(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(MechanicsInputError) as info:
        PusherGeometry(**kwargs)  # type: ignore[arg-type]
    assert info.value.field == field and "\n" not in str(info.value)


@pytest.mark.parametrize("mu", [0.0, -0.3, math.nan, math.inf])
def test_bad_mu(mu: float) -> None:
    with pytest.raises(MechanicsInputError, match="^mu: "):
        steering_limit(mu)


# ---- the motion cone against an independent NNLS membership test --------------------------
def nnls_member(v: np.ndarray, mu: float, a: float, c: float) -> tuple[bool, float]:
    """V is in the motion cone iff A^-1 V is a non-negative combination of the wrench cone's edges."""
    edges = np.array(list(contact_wrench_edges(mu, a).values()), dtype=float).T  # 3 x 4
    force = np.array([v[0], v[1], c**2 * v[2]])
    _, residual = nnls(edges, force)
    return bool(residual <= 1e-9 * max(1.0, float(np.linalg.norm(force)))), float(residual)


@given(st.floats(0.05, 1.5), st.sampled_from([0.05, 0.03, 0.1]), st.floats(0.1, 0.7), st.integers(0, 2**32 - 1))
def test_motion_cone_agrees_with_nnls(mu: float, a: float, c_frac: float, seed: int) -> None:
    c = c_frac * a * math.sqrt(2)
    rng = np.random.default_rng(seed)
    twists = rng.normal(size=(50, 3)) * np.array([1.0, 1.0, 1.0 / a])
    margins = motion_cone_margins(twists, mu, a, c)
    for v, m in zip(twists, margins, strict=True):
        inside = bool(m.min() >= 0)
        near = abs(m.min()) < 1e-7 * np.linalg.norm(v)
        if not near:
            assert nnls_member(v, mu, a, c)[0] is inside


def test_motion_cone_inside_and_outside_samples() -> None:
    """Twists built as positive combinations of the cone's edges are inside; their mirror images are not."""
    mu, a, c = 0.4, 0.05, pressure_c("uniform-square", 0.1)
    edges = np.array([twist_of_wrench(w, c) for w in contact_wrench_edges(mu, a).values()])
    rng = np.random.default_rng(7)
    inside = rng.uniform(0.05, 1.0, size=(200, 4)) @ edges
    outside = inside * np.array([-1.0, 1.0, 1.0])  # pulling instead of pushing
    assert (motion_cone_margins(inside, mu, a, c).min(axis=1) > 0).all()
    assert (motion_cone_margins(outside, mu, a, c).min(axis=1) < 0).all()
    assert all(nnls_member(v, mu, a, c)[0] for v in inside)
    assert not any(nnls_member(v, mu, a, c)[0] for v in outside)


def test_symbolic_twist_map_is_the_limit_surface_gradient() -> None:
    f = twist_of_wrench_function()
    for force, c in [((1.0, 0.2, -0.01), 0.038), ((0.3, -0.1, 0.004), 0.05)]:
        assert np.asarray(f(ca.DM(force), c)).ravel() == pytest.approx(twist_of_wrench(force, c))


def test_car_twist_at_r_min_is_on_the_cone_boundary() -> None:
    lim = steering_limit(0.3)
    a, c = MUSHR.half_side, MUSHR.c
    for radius, expect_inside in ((lim.r_min_m * 1.01, True), (lim.r_min_m * 0.99, False)):
        twist = np.array([radius, D, 1.0])
        assert bool(motion_cone_margins(twist, 0.3, a, c).min() >= 0) is expect_inside
    at = motion_cone_margins(np.array([lim.r_min_m, D, 1.0]), 0.3, a, c)
    assert at.min() == pytest.approx(0.0, abs=1e-12)


# ---- the sliding model ---------------------------------------------------------------------
A, C = MUSHR.half_side, MUSHR.c


def test_inside_the_cone_the_block_moves_with_the_pusher() -> None:
    steer = math.atan(L / 2.0)  # R = 2 m > R_min(0.3) = 1.367 m
    vp = car_pusher_twist(0.4, steer, L, D)
    result = quasistatic_contact(vp, 0.3, A, C)
    assert result.mode == "stick" and result.sticking
    assert result.block_twist == pytest.approx(vp)
    assert result.slip_velocity == 0.0 and result.relative_rotation_rate == 0.0


@pytest.mark.parametrize("turn", [1, -1])
def test_outside_the_cone_the_block_slides_on_the_boundary(turn: int) -> None:
    mu = 0.3
    steer = turn * math.atan(L / 0.8)  # R = 0.8 m < R_min = 1.367 m
    vp = car_pusher_twist(0.4, steer, L, D)
    result = quasistatic_contact(vp, mu, A, C)
    assert result.mode == ("slide+" if turn == 1 else "slide-")
    vb = result.block_twist
    assert vb[0] == pytest.approx(vp[0]) and vb[2] == pytest.approx(vp[2])  # normal velocity and rotation kept
    assert vb[1] == pytest.approx(turn * mu * vp[0])  # on the friction facet |v_y| = mu v_x
    margins = motion_cone_margins(vb, mu, A, C)
    assert margins.min() == pytest.approx(0.0, abs=1e-12)
    # the block lags: turning left it slides right along the bumper (and vice versa)
    assert np.sign(result.slip_velocity) == -turn
    assert abs(result.slip_velocity) == pytest.approx(abs(vp[1] - vb[1]))
    assert result.wrench[1] == pytest.approx(turn * mu)


def test_pivot_and_separate_modes() -> None:
    # pressing only at the +y end, turning hard: the block pivots about r1
    vp = np.array([0.2, 0.0, -8.0])
    result = quasistatic_contact(vp, 0.8, A, C)
    assert result.mode.startswith("pivot1")
    assert result.relative_rotation_rate != 0.0
    away = quasistatic_contact(np.array([-0.1, 0.05, 0.2]), 0.3, A, C)
    assert away.mode == "separate" and not away.block_twist.any()


@given(
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-20, 20)),
    st.floats(0.05, 1.5),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
)
def test_exactly_one_mode(vp: tuple[float, float, float], mu: float, lo: float, hi: float) -> None:
    lo, hi = sorted((lo * A, hi * A))
    assume(hi - lo > 1e-6)
    assume(max(abs(vp[0]), abs(vp[1]), abs(vp[2]) * A) > 1e-3)
    modes = all_consistent_modes(np.array(vp), mu, A, C, lo, hi)
    assert len(modes) >= 1
    if len(modes) > 1:  # only on a mode boundary, where the candidates agree
        for m in modes[1:]:
            assert m.block_twist == pytest.approx(modes[0].block_twist, abs=1e-6)


def test_contact_segment_outside_the_face_is_rejected() -> None:
    with pytest.raises(ValueError, match="contact segment"):
        quasistatic_contact([0.4, 0.0, 0.0], 0.3, A, C, y_lo=-0.2, y_hi=0.0)


# ---- the car's limits and the STABLE model's range (issue 17, item 7) ------------------------------
def test_usable_limit_is_the_smaller_of_the_two() -> None:
    lim = steering_limit(0.6)  # phi_push 0.401 rad > MuSHR's 0.314 rad
    assert lim.car_steer_max_rad == 0.314 and lim.car_limit_binds
    assert lim.usable_steer_rad == 0.314 and lim.usable_r_min_m == pytest.approx(L / math.tan(0.314))
    low = steering_limit(0.25)
    assert not low.car_limit_binds and low.usable_steer_rad == low.steer_max_rad and low.usable_r_min_m == low.r_min_m
    sweep = steering_limits(np.linspace(0.1, 0.9, 81), PusherGeometry(steer_max=0.2))
    np.testing.assert_array_equal(sweep["usable_steer_rad"], np.minimum(sweep["steer_max_rad"], 0.2))
    np.testing.assert_array_equal(sweep["car_limit_binds"], sweep["steer_max_rad"] > 0.2)


@pytest.mark.parametrize(
    ("kwargs", "field", "text"),
    [
        ({"block_size": 0.3}, "block_size", "the 0.3 m block is wider than the 0.25 m bumper"),
        ({"block_size": 0.1, "bumper_width": 0.09}, "block_size", "wider than the 0.09 m bumper"),
        ({"block_size": 0.2, "lateral_offset": -0.04}, "offset", "hangs 0.015 m over the edge"),
        ({"bumper_width": -1.0}, "bumper_width", "must be > 0 m"),
        ({"steer_max": 0.0}, "steer_max", "must be in (0, pi/2) rad"),
    ],
)
def test_block_must_fit_on_the_bumper(kwargs: dict[str, float], field: str, text: str) -> None:
    with pytest.raises(MechanicsInputError) as info:
        PusherGeometry(**kwargs)
    assert info.value.field == field and text in info.value.problem
    PusherGeometry(block_size=0.2, lateral_offset=0.025)  # 0.125 m: exactly at the bumper's edge


@given(geometries)
def test_stable_crossover(g: PusherGeometry) -> None:
    """STABLE (no-slip only) falls below the ellipsoid's pivot bound exactly above mu* >= 1."""
    from pushing_mechanics.limits import STABLE_CONSERVATIVE_MU, stable_crossover_mu

    corners = PusherGeometry(g.wheelbase, g.bumper_offset, g.block_size, g.lateral_offset, "corners", g.bumper_width)
    assert stable_crossover_mu(corners) == pytest.approx(STABLE_CONSERVATIVE_MU, rel=1e-12)
    crossover = stable_crossover_mu(g)
    assert crossover >= 1.0 - 1e-12
    above, below = 1.01 * crossover, 0.99 * crossover
    assert steering_limit(above, g, "stable").r_min_m < steering_limit(above, g).r_min_m
    assert steering_limit(below, g, "stable").r_min_m >= steering_limit(below, g).r_min_m
    assert steering_limit(above, g).binding == "rotation"  # the ellipsoid model's pivot bound D + c^2/a


def test_limit_warnings() -> None:
    from pushing_mechanics.limits import limit_warnings

    assert limit_warnings(0.25) == [] and limit_warnings(1.0, PusherGeometry(steer_max=1.0), "stable") == []
    (car,) = limit_warnings(0.6)
    assert car.field == "steer_max" and "ellipsoid phi_push 0.401 rad exceeds the car's steering limit 0.314" in str(
        car
    )
    fields = [w.field for w in limit_warnings(1.05, model="stable")]
    assert fields == ["steer_max", "mu"]
    (only,) = limit_warnings(1.05, PusherGeometry(steer_max=1.0), "stable")
    assert "not conservative for mu 1.05 > 1" in only.problem and "above mu 1.18" in only.problem
    assert limit_warnings(1.05, PusherGeometry(steer_max=1.0), "ellipsoid") == []


# ---- the sweep figure ------------------------------------------------------------------------------
def _dashed(ax: Axes) -> list[Line2D]:
    return [line for line in ax.get_lines() if line.get_linestyle() == "--"]


def _legend_labels(ax: Axes) -> list[str]:
    legend = ax.get_legend()
    return [] if legend is None else [t.get_text() for t in legend.get_texts()]


def test_sweep_figure_draws_the_cars_limit_and_labels_every_dashed_line() -> None:
    import matplotlib.pyplot as plt

    from pushing_mechanics.figures import sweep_figure

    fig = sweep_figure(np.linspace(0.1, 0.9, 81))
    try:
        ax_r, ax_p = fig.axes
        limits = [ln for ln in _dashed(ax_p) if np.allclose(ln.get_ydata(), 0.314)]
        assert len(limits) == 1 and "phi_max" in str(limits[0].get_label())
        radius = [ln for ln in _dashed(ax_r) if np.allclose(ln.get_ydata(), L / math.tan(0.314))]
        assert len(radius) == 1
        for ax in (ax_r, ax_p):
            dashed = _dashed(ax)
            assert len(dashed) == 2  # the car's limit and the planner's default 0.17 rad
            assert {str(ln.get_label()) for ln in dashed} <= set(_legend_labels(ax))
    finally:
        plt.close(fig)


def _reference_markers(fig: Figure) -> list[str]:
    labels = [str(ln.get_label()) for ax in fig.axes for ln in ax.get_lines()]
    return [label for label in labels if label.startswith(("paper", "upstream"))]


@pytest.mark.parametrize(
    ("geometry", "mu", "expected"),
    [
        (PusherGeometry(), (0.1, 0.9), 4),  # two points on two panels
        (PusherGeometry(pressure="disc"), (0.1, 0.9), 4),  # both points are friction-bound: c does not matter
        (PusherGeometry(wheelbase=0.33), (0.1, 0.9), 0),
        (PusherGeometry(block_size=0.15), (0.1, 0.9), 0),
        (PusherGeometry(lateral_offset=0.02), (0.1, 0.9), 0),
        (PusherGeometry(), (0.3, 0.9), 2),  # the upstream script's mu 0.214 is outside the range
    ],
)
def test_reference_markers_only_for_their_geometry(
    geometry: PusherGeometry, mu: tuple[float, float], expected: int
) -> None:
    import matplotlib.pyplot as plt

    from pushing_mechanics.figures import sweep_figure

    fig = sweep_figure(np.linspace(*mu, 41), geometry)
    try:
        assert len(_reference_markers(fig)) == expected
    finally:
        plt.close(fig)


# ---- the speed-aware stable set (docs/pushing.md, "The speed-aware stable set") --------------
FLOOR_MU, G = 0.3, 9.81


def oracle_wrench_margin(radius: float, v: float, mu: float, geometry: PusherGeometry, turn: int) -> float:
    """Least margin of the contact wrench the bumper must supply to the wrench cone, written in wrench space.

    Independent of ``effective_twist``: a 0.6 kg block at constant speed v on a circle about the rear-axle
    line; the floor friction is the ellipsoidal limit surface with f_max = mu_g m g along the block's twist,
    and Newton adds m times the centripetal acceleration omega^2 (q - 0) towards the rotation centre q.  The
    wrench cone in closed form: f_x >= 0, |f_y| <= mu f_x, |m + a f_y| <= a f_x (full face).
    """
    mass = 0.6
    a, c, d, e = geometry.half_side, geometry.c, geometry.axle_to_block, geometry.lateral_offset
    q = np.array([-d, turn * radius - e])  # rotation centre, block frame
    omega = turn * v / radius
    twist = np.array([omega * q[1], -omega * q[0], omega])  # omega z x (0 - q)
    f_max = FLOOR_MU * mass * G
    floor = f_max * np.array([twist[0], twist[1], c**2 * twist[2]]) / math.hypot(twist[0], twist[1], c * twist[2])
    wrench = floor + mass * omega**2 * np.array([q[0], q[1], 0.0])
    fx, fy, m = wrench
    return min(mu * fx - fy, mu * fx + fy, a * fx - m - a * fy, a * fx + m + a * fy) / f_max


def oracle_speed_aware(v: float, mu: float, geometry: PusherGeometry, turn: int = 1) -> float:
    """The least radius where the oracle's margin is >= 0, by Brent's method above the quasistatic radius."""
    from scipy.optimize import brentq

    quasistatic = max(oracle_ellipsoid(mu, geometry)[0 if turn == 1 else 1], 1e-6)
    return float(brentq(oracle_wrench_margin, quasistatic, 20 * quasistatic, (v, mu, geometry, turn), xtol=1e-14))


def friction_closed_form(v: float, mu: float, c: float = MUSHR.c) -> float:
    """A centred block, friction bound: mu R = D + k (rho / R) (1 + mu D / R), k = v^2 / (mu_g g),
    rho = sqrt(R^2 + D^2 + c^2) (docs/pushing.md), solved with Brent's method."""
    from scipy.optimize import brentq

    k = v**2 / (FLOOR_MU * G)

    def gap(r: float) -> float:
        return mu * r - D - k * math.sqrt(r**2 + D**2 + c**2) / r * (1 + mu * D / r)

    return float(brentq(gap, D / mu, 10 * (D + k) / mu, xtol=1e-14))


SPEED_GEOMETRIES = [
    MUSHR,
    PusherGeometry(lateral_offset=0.03),
    PusherGeometry(0.4, 0.1, 0.2, -0.04, "corners", bumper_width=0.4),
    PusherGeometry(0.2, 0.0, 0.05, 0.01, "disc"),
]


def test_speed_aware_radius_at_speed_zero_is_the_quasistatic_closed_form() -> None:
    for g in SPEED_GEOMETRIES:
        for mu in (0.2, 0.6, 1.5):
            left, right = oracle_ellipsoid(mu, g)
            still = speed_aware_limit(mu, 0.0, g)
            assert (still.r_min_left_m, still.r_min_right_m) == pytest.approx((left, right), rel=1e-12)
            assert still.binding == steering_limit(mu, g).binding
            slow = speed_aware_limit(mu, 1e-4, g)  # continuous at 0: the correction is O(v^2)
            assert slow.r_min_left_m == pytest.approx(left, rel=1e-6) and slow.r_min_left_m >= left


def test_speed_aware_radius_matches_the_wrench_space_oracle() -> None:
    speeds, mus = np.array([0.1, 0.25, 0.4, 1.0]), np.array([0.15, 0.3, 0.6, 1.2])
    for g in SPEED_GEOMETRIES:
        fast = speed_aware_limits(mus[:, None], speeds[None, :], g)
        for i, mu in enumerate(mus):
            for j, v in enumerate(speeds):
                assert fast["r_min_left_m"][i, j] == pytest.approx(oracle_speed_aware(v, mu, g, 1), rel=1e-10)
                assert fast["r_min_right_m"][i, j] == pytest.approx(oracle_speed_aware(v, mu, g, -1), rel=1e-10)


def test_speed_aware_friction_bound_closed_form_and_the_first_order_estimate() -> None:
    mus = np.array([0.1, 0.2, 0.3, 0.4])
    speeds = np.array([0.1, 0.25, 0.4])
    fast = speed_aware_limits(mus[:, None], speeds[None, :])
    estimate = speed_corrected_estimate(mus[:, None], speeds[None, :])
    for i, mu in enumerate(mus):
        for j, v in enumerate(speeds):
            assert fast["r_min_m"][i, j] == pytest.approx(friction_closed_form(v, mu), rel=1e-10)
    np.testing.assert_allclose(estimate, (D + speeds**2 / (FLOOR_MU * G)) / mus[:, None], rtol=1e-15)
    # The estimate drops (rho / R)(1 + mu D / R) - 1 > 0, so it lies below; for mu <= 0.4 and v <= 0.4 m/s by
    # at most 2.5 % (2.4 % at mu 0.4, 0.4 m/s: 1.189 m against 1.161 m), by at most 0.2 % at mu 0.1.
    ratio = fast["r_min_m"] / estimate
    assert (ratio > 1.0).all() and ratio.max() < 1.025 and ratio[0].max() < 1.002
    assert fast["r_min_m"][3, 2] == pytest.approx(1.1887, abs=1e-4) and estimate[3, 2] == pytest.approx(1.1609, 1e-4)


def test_speed_aware_radius_grows_with_the_speed() -> None:
    speeds = np.linspace(0.0, 1.5, 31)
    for g in SPEED_GEOMETRIES:
        for mu in (0.25, 0.9):
            fast = speed_aware_limits(mu, speeds, g)
            for key in ("r_min_left_m", "r_min_right_m", "r_min_m"):
                assert (np.diff(fast[key]) > 0).all(), (g, mu, key)
            assert (np.diff(fast["steer_max_rad"]) < 0).all()
    # MuSHR at mu 0.25 (the simulators' default), 0.4 m/s: 1.875 m / 0.153 rad against 1.64 m / 0.175 rad
    limit = speed_aware_limit(0.25, 0.4)
    assert limit.r_min_m == pytest.approx(1.8748, abs=1e-4) and limit.steer_max_rad == pytest.approx(0.1535, abs=1e-4)


def test_the_speed_aware_radius_is_where_every_margin_turns_non_negative() -> None:
    """Above the radius every facet's margin is >= 0 (out to 50 R); just below it one is negative."""
    for g in SPEED_GEOMETRIES:
        for mu, v in ((0.3, 0.4), (1.2, 0.4), (0.2, 2.0)):
            limit = speed_aware_limit(mu, v, g)
            for turn, radius in ((1, limit.r_min_left_m), (-1, limit.r_min_right_m)):
                grid = radius * np.geomspace(1.0, 50.0, 200)
                margins = _speed_margins(grid, turn, v, mu, g)
                assert margins.min() >= -1e-12 * v, (g, mu, v, turn)
                assert _speed_margins(np.array([radius * (1 - 1e-9)]), turn, v, mu, g).min() < 0


def _speed_margins(radii: np.ndarray, turn: int, v: float, mu: float, g: PusherGeometry) -> np.ndarray:
    f = speed_aware_function().map(radii.size)
    args = (turn, v, mu, g.half_side, g.axle_to_block, g.lateral_offset, g.c, FLOOR_MU, G)
    return np.asarray(f(radii[None, :], *args), dtype=float).T


def test_effective_twist_reduces_to_the_motion_cone_when_slow() -> None:
    rng = np.random.default_rng(3)
    a, c = 0.05, MUSHR.c
    for twist in rng.normal(size=(20, 3)) * np.array([1.0, 1.0, 10.0]):
        slow = 1e-6 * twist
        quasi = motion_cone_margins(slow, 0.4, a, c)
        fast = speed_aware_expressions(slow, 0.4, a, c, FLOOR_MU, G, smoothing=0.0)
        assert [float(fast[k]) for k in FACETS] == pytest.approx(list(quasi), rel=1e-5, abs=1e-15)
    # at V = 0 (a push step standing still) the smoothed expressions are 0 with finite derivatives
    u = ca.SX.sym("u", 3)
    margins = ca.vertcat(*speed_aware_expressions(u, 0.4, a, c, FLOOR_MU, G).values())
    hessian = ca.Function("h", [u], [ca.hessian(margins[0], u)[0]])(ca.DM.zeros(3))
    assert np.isfinite(np.asarray(hessian)).all()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"speed": -0.1}, "speed"),
        ({"speed": math.nan}, "speed"),
        ({"speed": math.inf}, "speed"),
        ({"floor_mu": 0.0}, "floor_mu"),
        ({"gravity": -9.81}, "gravity"),
    ],
)
def test_bad_speed_inputs(kwargs: dict[str, float], field: str) -> None:
    args = {"speed": 0.4} | kwargs
    with pytest.raises(MechanicsInputError) as info:
        speed_aware_limit(0.3, args.pop("speed"), **args)  # type: ignore[arg-type]
    assert info.value.field == field and "\n" not in str(info.value)
