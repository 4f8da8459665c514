"""pybullet check of the stable-pushing prediction: a bumper pushes a 0.1 m cube along arcs.

Reference numbers (ellipsoidal limit surface, D = 0.41 m, a = 0.05 m, c = 0.3826*0.1 m):
R_min = max(D/mu, D + c^2/a) = 1.367 m for mu = 0.3.  At 0.4 m/s the bumper must also supply the centripetal force,
R_min ~ (D + v^2/(floor_mu*g))/mu = 1.548 m (docs/pushing.md, "Checked in a physics engine").
"""

from __future__ import annotations

import dataclasses
import math

import pytest

import pushing_mechanics.pybullet_validation as pv
from pushing_mechanics.pybullet_validation import (
    SLIP_THRESHOLD_M,
    MinRadiusResult,
    PushRun,
    PushSetup,
    empirical_min_radius,
    push_arc,
)

D = 0.41
R_ELLIPSOID_MU_03 = max(D / 0.3, D + (0.3826 * 0.1) ** 2 / 0.05)  # 1.367 m


def speed_corrected(mu: float, speed: float, floor_mu: float = 0.3) -> float:
    return (D + speed**2 / (floor_mu * 9.81)) / mu


def numbers_of(run: PushRun) -> dict[str, object]:
    """Every field but the wall-clock time."""
    return {k: v for k, v in dataclasses.asdict(run).items() if k != "wall_s"}


def test_ellipsoid_reference_value() -> None:
    assert math.isclose(R_ELLIPSOID_MU_03, 1.367, abs_tol=1e-3)
    assert PushSetup(mu=0.3).axle_to_block == pytest.approx(D)


# --- acceptance checks of the project issue -------------------------------------------------------------------------


def test_push_at_one_and_a_half_ellipsoid_radius_is_stable() -> None:
    """R = 1.5 * 1.367 m, mu = 0.3: the cube stays on the bumper and slips < 1 cm over 2 m (measured 0.24 mm)."""
    run = push_arc(PushSetup(mu=0.3), 1.5 * R_ELLIPSOID_MU_03)
    assert not run.lost
    assert run.max_slip_m < 0.01
    assert run.stable
    assert run.travelled_m == pytest.approx(2.0)
    assert run.max_rotation_rad < 0.01


def test_push_at_half_ellipsoid_radius_is_unstable() -> None:
    """R = 0.5 * 1.367 m, mu = 0.3: the cube slides toward the outside of the turn (-y for a left turn) and leaves the
    bumper (measured: lost after 0.46 m, the notes say within 0.2-0.9 m)."""
    run = push_arc(PushSetup(mu=0.3), 0.5 * R_ELLIPSOID_MU_03)
    assert run.lost or run.max_slip_m > 0.05
    assert run.lost
    assert run.final_slip_m < -0.05
    assert 0.2 < run.travelled_m < 0.9
    assert run.steps < math.ceil((2.0 / 0.4 + pv.RAMP_TIME_S / 2) * 240)
    assert not run.stable


# --- symmetry, determinism ------------------------------------------------------------------------------------------


def test_right_turn_mirrors_left_turn() -> None:
    """At R = 1.367 m (below the speed-corrected 1.548 m) the cube slides outward: measured -72.49 mm left and
    +72.49 mm right.  The mirror image must agree to 5 % of the slip (the setup is mirror-symmetric; only the solver's
    contact order differs)."""
    setup = PushSetup(mu=0.3)
    left = push_arc(setup, R_ELLIPSOID_MU_03, turn=1)
    right = push_arc(setup, R_ELLIPSOID_MU_03, turn=-1)
    assert not left.lost and not right.lost
    assert left.final_slip_m < -0.02
    assert right.final_slip_m > 0.02
    assert right.final_slip_m == pytest.approx(-left.final_slip_m, rel=0.05)
    assert right.max_slip_m == pytest.approx(left.max_slip_m, rel=0.05)
    assert right.max_rotation_rad == pytest.approx(left.max_rotation_rad, rel=0.1, abs=1e-3)
    assert (left.turn, right.turn) == (1, -1)


def test_same_setup_gives_identical_numbers() -> None:
    setup = PushSetup(mu=0.3, distance=1.0)
    first = push_arc(setup, 1.45)
    second = push_arc(setup, 1.45)
    assert numbers_of(first) == numbers_of(second)


def test_lateral_offset_toward_the_inside_needs_a_larger_radius() -> None:
    """The sticking condition gives R_left = e + D/mu, R_right = -e + D/mu for a cube offset e to the left.  With
    e = 5 cm at R = 1.548 m (the speed-corrected centred value) measured: left 17.9 mm (unstable), right 1.8 mm."""
    setup = PushSetup(mu=0.3, lateral_offset=0.05)
    left = push_arc(setup, 1.548, turn=1)
    right = push_arc(setup, 1.548, turn=-1)
    assert not left.stable
    assert right.stable


# --- the empirical minimum radius -----------------------------------------------------------------------------------


@pytest.mark.slow
def test_empirical_min_radius_matches_speed_corrected_prediction() -> None:
    """mu = 0.3, 0.4 m/s: measured R_min = 1.540 m in 10 runs = 1.127x the ellipsoid value (1.367 m) and 0.995x the
    speed-corrected estimate (1.548 m).  Assert 1.05-1.25x the ellipsoid value (the centripetal term adds 13 %, the
    1 cm slip threshold lets R_min fall slightly below the sticking bound) and within 5 % of the speed-corrected one."""
    result = empirical_min_radius(PushSetup(mu=0.3), guess=R_ELLIPSOID_MU_03)
    assert 1.05 * R_ELLIPSOID_MU_03 < result.r_min_m < 1.25 * R_ELLIPSOID_MU_03
    assert result.r_min_m == pytest.approx(speed_corrected(0.3, 0.4), rel=0.05)
    lo, hi = result.bracket
    assert hi == result.r_min_m
    assert hi / lo - 1 < 0.01
    assert len(result.runs) <= 24
    by_radius = {run.radius_m: run for run in result.runs}
    assert by_radius[hi].stable
    assert not by_radius[lo].stable


@pytest.mark.slow
def test_quasistatic_prediction_holds_at_low_speed() -> None:
    """At 0.1 m/s the centripetal term is 1 % and the ellipsoid value should be accurate (notes: 0.98-1.01x; a full
    bisection measured 1.382 m = 1.011x).  Measured slip over 2 m: 58 mm at 0.9x, 0.7 mm at 1.1x."""
    setup = PushSetup(mu=0.3, speed=0.1)
    assert push_arc(setup, 1.1 * R_ELLIPSOID_MU_03).stable
    assert not push_arc(setup, 0.9 * R_ELLIPSOID_MU_03).stable


def test_pybullet_floor_friction_pushes_the_cube_sideways() -> None:
    """The notes' unreliable mode: with pybullet's own floor friction the cube slips even at 1.5x the ellipsoid
    radius, where the hand-made Coulomb grid holds it (measured 42.5 mm against 0.24 mm)."""
    radius = 1.5 * R_ELLIPSOID_MU_03
    engine = push_arc(PushSetup(mu=0.3, floor_friction="pybullet"), radius)
    grid = push_arc(PushSetup(mu=0.3), radius)
    assert grid.stable
    assert engine.max_slip_m > 5 * grid.max_slip_m
    assert math.isfinite(engine.final_slip_m)


# --- the bisection, with a stand-in for the physics -----------------------------------------------------------------


def fake_push(threshold: float):
    def run(setup: PushSetup, radius: float, turn: int = 1) -> PushRun:
        slip = 0.0 if radius >= threshold else 0.1
        return PushRun(
            radius_m=radius,
            turn=turn,
            max_slip_m=slip,
            final_slip_m=-turn * slip,
            max_rotation_rad=0.0,
            lost=False,
            travelled_m=setup.distance,
            steps=1,
            wall_s=0.0,
        )

    return run


@pytest.mark.parametrize("guess", [0.1, 1.0, 1.234, 3.0, 40.0])
def test_bisection_brackets_from_any_guess(monkeypatch: pytest.MonkeyPatch, guess: float) -> None:
    monkeypatch.setattr(pv, "push_arc", fake_push(1.234))
    result = empirical_min_radius(PushSetup(mu=0.3), guess=guess, rel_tol=0.001, max_runs=40)
    assert isinstance(result, MinRadiusResult)
    lo, hi = result.bracket
    assert lo < 1.234 <= hi
    assert hi / lo - 1 < 0.001
    assert result.r_min_m == hi
    assert result.runs[0].radius_m == pytest.approx(guess / 2)


def test_bisection_out_of_runs_raises(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(pv, "push_arc", fake_push(1.234))
    with pytest.raises(ValueError, match="max_runs"):
        empirical_min_radius(PushSetup(mu=0.3), guess=0.01, max_runs=4)


# --- validation -----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mu", 0.0),
        ("mu", -0.3),
        ("mu", math.nan),
        ("block_size", 0.0),
        ("block_mass", -1.0),
        ("floor_mu", -0.1),
        ("wheelbase", 0.0),
        ("bumper_offset", -0.01),
        ("car_width", 0.05),
        ("lateral_offset", 0.06),
        ("lateral_offset", -0.06),
        ("speed", 0.0),
        ("distance", math.inf),
        ("dt", 0.0),
        ("dt", 0.1),
        ("floor_friction", "viscous"),
        ("support_grid", 0),
        ("support_grid", 2.5),
        ("mu", "0.3"),
    ],
)
def test_invalid_setup_names_the_field(field: str, value: object) -> None:
    kwargs: dict[str, object] = {"mu": 0.3, field: value}
    with pytest.raises(ValueError, match=rf"^{field}: "):
        PushSetup(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(("radius", "turn", "field"), [(0.0, 1, "radius"), (-1.0, 1, "radius"), (1.0, 0, "turn")])
def test_invalid_arc_names_the_argument(radius: float, turn: int, field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field}: "):
        push_arc(PushSetup(mu=0.3), radius, turn)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"guess": 0.0}, "guess"),
        ({"guess": 1.0, "turn": 2}, "turn"),
        ({"guess": 1.0, "rel_tol": 0.0}, "rel_tol"),
        ({"guess": 1.0, "slip_threshold": -0.01}, "slip_threshold"),
        ({"guess": 1.0, "max_runs": 1}, "max_runs"),
    ],
)
def test_invalid_search_names_the_argument(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field}: "):
        empirical_min_radius(PushSetup(mu=0.3), **kwargs)  # type: ignore[arg-type]


def test_stable_uses_the_module_threshold() -> None:
    base = PushRun(
        radius_m=1.0,
        turn=1,
        max_slip_m=0.0,
        final_slip_m=0.0,
        max_rotation_rad=0.0,
        lost=False,
        travelled_m=2.0,
        steps=10,
        wall_s=0.0,
    )
    assert base.stable
    assert not dataclasses.replace(base, max_slip_m=SLIP_THRESHOLD_M).stable
    assert not dataclasses.replace(base, lost=True).stable
