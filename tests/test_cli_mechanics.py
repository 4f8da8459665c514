"""pushr mechanics derive / sweep / figure: outputs and bad input."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
KEYS = {"model", "r_min_m", "steer_max_rad", "r_min_left_m", "r_min_right_m", "binding"}


def test_derive_json_both_models(cli) -> None:
    result = cli("mechanics", "derive", "--mu", "0.214", "--json")
    assert result.code == 0, result.err
    rows = json.loads(result.out)
    assert [r["model"] for r in rows] == ["ellipsoid", "stable"]
    for r in rows:
        assert set(r) >= KEYS
    assert rows[0]["r_min_m"] == pytest.approx(1.916, abs=1e-3)
    assert rows[0]["steer_max_rad"] == pytest.approx(0.150, abs=1e-3)
    assert rows[1]["r_min_m"] == pytest.approx(2.200, abs=1e-3)
    assert rows[0]["binding"] == "friction"


def test_derive_one_model_with_geometry(cli) -> None:
    result = cli(
        "mechanics",
        "derive",
        "--mu",
        "0.3",
        "--model",
        "ellipsoid",
        "--offset",
        "0.02",
        "--pressure",
        "corners",
        "--block-size",
        "0.12",
        "--wheelbase",
        "0.33",
        "--bumper-offset",
        "0.05",
        "--json",
    )
    (row,) = json.loads(result.out)
    d = 0.33 + 0.05 + 0.06
    assert row["r_min_left_m"] == pytest.approx(0.02 + d / 0.3)
    assert row["r_min_right_m"] == pytest.approx(-0.02 + d / 0.3)
    assert row["steer_max_rad"] == pytest.approx(math.atan(0.33 / (0.02 + d / 0.3)))
    text = cli("mechanics", "derive", "--mu", "1.2", "--model", "ellipsoid")
    assert text.code == 0 and "binding: rotation" in text.out


def test_sweep_writes_csv_and_png(cli, tmp_path: Path) -> None:
    out_csv, out_png = tmp_path / "s.csv", tmp_path / "s.png"
    result = cli("mechanics", "sweep", "--mu", "0.1:0.9:0.01", "--csv", str(out_csv), "--png", str(out_png), "--json")
    assert result.code == 0, result.err
    assert json.loads(result.out)["points"] == 81
    rows = list(csv.DictReader(out_csv.open()))
    assert len(rows) == 81 and float(rows[0]["mu"]) == 0.1 and float(rows[-1]["mu"]) == pytest.approx(0.9)
    row = next(r for r in rows if r["mu"] == "0.25")
    assert float(row["ellipsoid_r_min_m"]) == pytest.approx(1.64, abs=1e-6)
    assert float(row["stable_r_min_m"]) == pytest.approx(1.89, abs=1e-6)
    assert out_png.read_bytes().startswith(PNG_MAGIC)


def test_figure(cli, tmp_path: Path) -> None:
    out = tmp_path / "f.png"
    result = cli("mechanics", "figure", "--mu", "0.6", "--png", str(out))
    assert result.code == 0, result.err
    assert out.read_bytes().startswith(PNG_MAGIC) and out.stat().st_size > 50_000


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--mu", "0"], "--mu: friction coefficient must be a finite number > 0, got 0"),
        (["--mu", "-0.3"], "--mu: friction coefficient must be a finite number > 0"),
        (["--mu", "abc"], "--mu: expected a number"),
        (["--mu", "0.3", "--block-size", "-0.1"], "--block-size: must be > 0 m"),
        (["--mu", "0.3", "--wheelbase", "-1"], "--wheelbase: must be > 0 m"),
        (["--mu", "0.3", "--bumper-offset", "-0.07"], "--bumper-offset: must be >= 0 m"),
        (["--mu", "0.3", "--offset", "0.051"], "--offset: |0.051| m is beyond half the block (0.05 m)"),
        (["--mu", "0.3", "--pressure", "fog"], "--pressure: unknown distribution 'fog'"),
        (["--mu", "0.3", "--pressure", "0.2"], "--pressure: c must be in (0, 0.07071] m"),
        (["--mu", "0.3,0.4"], "--mu: expected one value, got 2"),
        (["--mu", "0.3", "--wheelbase", "nan"], "argument --wheelbase: expected a finite number"),
    ],
)
def test_bad_input(cli, args: list[str], message: str) -> None:
    result = cli("mechanics", "derive", *args)
    assert result.code == 2
    assert len(result.err.strip().splitlines()) == 1, result.err
    assert message in result.err, result.err


def test_bad_sweep_range(cli, tmp_path: Path) -> None:
    result = cli("mechanics", "sweep", "--mu", "0.9:0.1:0.01", "--csv", str(tmp_path / "x.csv"))
    assert result.code == 2 and "needs start <= stop" in result.err
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.slow
def test_validate_cli(cli) -> None:
    result = cli("mechanics", "validate", "--mu", "0.3", "--json")
    assert result.code == 0, result.err
    assert result.err == ""  # no pybullet banner
    row = json.loads(result.out)
    assert row["ellipsoid_r_min_m"] == pytest.approx(1.367, abs=1e-3)
    assert 1.0 < row["ratio_to_ellipsoid"] < 1.25
    assert row["slip_at_1.5x_m"] < 0.01 and row["slip_at_0.5x_m"] > 0.05
    assert 0 <= row["rotation_at_1.5x_rad"] < 0.01
    # at the default 0.4 m/s: the speed-aware prediction 1.569 m, the engine within 3 % of it (docs/pushing.md)
    assert row["speed_m_s"] == 0.4 and row["speed_aware_r_min_m"] == pytest.approx(1.5687, abs=1e-4)
    assert row["ratio_to_speed_aware"] == pytest.approx(row["empirical_r_min_m"] / row["speed_aware_r_min_m"])
    assert 0.97 < row["ratio_to_speed_aware"] < 1.03


def test_validate_bad_physics_flag(cli) -> None:
    result = cli("mechanics", "validate", "--mu", "0.3", "--block-mass", "0")
    assert result.code == 2 and result.err.strip() == "pushr: error: --block-mass: must be > 0, got 0.0"


def test_pushing_mechanics_does_not_import_pushr() -> None:
    import subprocess
    import sys

    code = (
        "import pkgutil, importlib, sys, pushing_mechanics\n"
        "for m in pkgutil.iter_modules(pushing_mechanics.__path__):\n"
        "    importlib.import_module('pushing_mechanics.' + m.name)\n"
        "bad = [n for n in sys.modules if n == 'pushr' or n.startswith('pushr.')]\n"
        "assert not bad, bad\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


# ---- answers that exceed the car (issue 17, item 7) ----------------------------------------------
CAR_STEER_MAX = 0.314  # MuSHR's steering limit (pushr.models.car.CarParams.steer_max)
CAR_R_MIN = 0.29 / math.tan(CAR_STEER_MAX)  # 0.893 m: the tightest turn the car can make at all


def _warning_lines(err: str) -> list[str]:
    return [line.removeprefix("pushr: warning: ") for line in err.splitlines() if line.startswith("pushr: warning: ")]


def test_derive_reports_the_usable_limit_when_the_car_binds(cli) -> None:
    result = cli("mechanics", "derive", "--mu", "0.6", "--json")
    assert result.code == 0, result.err
    ellipsoid, stable = json.loads(result.out)
    # the old keys keep the stable-pushing answer: D / mu = 0.683 m, atan(0.29 / 0.683) = 0.401 rad
    assert ellipsoid["steer_max_rad"] == pytest.approx(math.atan(0.29 / (0.41 / 0.6)))
    assert stable["steer_max_rad"] == pytest.approx(math.atan(0.29 / (0.05 + 0.46 / 0.6)))  # 0.341 rad
    for row in (ellipsoid, stable):
        assert row["car_steer_max_rad"] == CAR_STEER_MAX
        assert row["usable_steer_rad"] == CAR_STEER_MAX
        assert row["usable_r_min_m"] == pytest.approx(CAR_R_MIN)
        assert row["car_limit_binds"] is True
        (warning,) = row["warnings"]
        assert warning.startswith("--steer-max: ") and "exceeds the car's steering limit 0.314 rad" in warning
    assert _warning_lines(result.err) == ellipsoid["warnings"] + stable["warnings"]
    assert len(result.err.strip().splitlines()) == 2

    text = cli("mechanics", "derive", "--mu", "0.6")
    assert text.out.count("usable 0.314 rad / 0.893 m (the car's limit binds)") == 2
    assert len(_warning_lines(text.err)) == 2


def test_derive_usable_limit_when_the_car_does_not_bind(cli) -> None:
    low = json.loads(cli("mechanics", "derive", "--mu", "0.25", "--json").out)
    for row in low:
        assert row["car_limit_binds"] is False and row["warnings"] == []
        assert row["usable_steer_rad"] == row["steer_max_rad"] and row["usable_r_min_m"] == row["r_min_m"]
    # a car that steers further: at mu 0.6 only the ellipsoid model's 0.401 rad exceeds 0.38 rad
    result = cli("mechanics", "derive", "--mu", "0.6", "--steer-max", "0.38", "--json")
    ellipsoid, stable = json.loads(result.out)
    assert ellipsoid["car_limit_binds"] is True and ellipsoid["usable_steer_rad"] == 0.38
    assert stable["car_limit_binds"] is False and stable["usable_steer_rad"] == pytest.approx(0.341213, abs=1e-6)
    assert len(_warning_lines(result.err)) == 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--block-size", "0.3"], "--block-size: the 0.3 m block is wider than the 0.25 m bumper"),
        (["--block-size", "0.2", "--offset", "0.05"], "--offset: a 0.2 m block 0.05 m off centre hangs 0.025 m over"),
        (["--bumper-width", "0.08"], "--block-size: the 0.1 m block is wider than the 0.08 m bumper"),
        (["--bumper-width", "0"], "--bumper-width: must be > 0 m"),
        (["--steer-max", "1.6"], "--steer-max: must be in (0, pi/2) rad"),
    ],
)
def test_block_must_fit_on_the_bumper(cli, tmp_path: Path, args: list[str], message: str) -> None:
    for command in ("derive", "sweep"):
        out = tmp_path / f"{command}.csv"
        extra = ["--mu", "0.3"] if command == "derive" else ["--mu", "0.2:0.4:0.1", "--csv", str(out)]
        result = cli("mechanics", command, *extra, *args)
        assert result.code == 2, result.out
        assert len(result.err.strip().splitlines()) == 1 and message in result.err, result.err
        assert not out.exists()


def test_wide_block_on_a_wide_bumper(cli) -> None:
    result = cli("mechanics", "derive", "--mu", "0.3", "--block-size", "0.3", "--bumper-width", "0.3", "--json")
    assert result.code == 0, result.err
    ellipsoid = json.loads(result.out)[0]
    assert ellipsoid["bumper_width_m"] == 0.3
    assert ellipsoid["r_min_m"] == pytest.approx((0.29 + 0.07 + 0.15) / 0.3)


def test_sweep_json_prints_the_data(cli) -> None:
    result = cli("mechanics", "sweep", "--mu", "0.1:0.9:0.01", "--json")
    assert result.code == 0, result.err
    data = json.loads(result.out)
    assert data["points"] == 81 and data["car_steer_max_rad"] == CAR_STEER_MAX
    mu = np.array(data["mu"])
    assert mu.shape == (81,) and mu[0] == 0.1 and mu[-1] == pytest.approx(0.9)
    # the JSON contract's columns, spelled out here (not read from the command's table: a rename must fail)
    columns = (  # noqa: SIM905 (a string: as a list, SWEEP_COLUMNS again line for line)
        "ellipsoid_r_min_m ellipsoid_steer_rad ellipsoid_binding stable_r_min_m stable_steer_rad "
        "ellipsoid_usable_steer_rad ellipsoid_car_limit_binds stable_usable_steer_rad stable_car_limit_binds"
    ).split()
    for key in columns:
        assert len(data[key]) == 81, key
    np.testing.assert_allclose(data["ellipsoid_r_min_m"], 0.41 / mu, rtol=1e-12)  # friction binds below 0.93
    np.testing.assert_allclose(data["stable_r_min_m"], 0.05 + 0.46 / mu, rtol=1e-12)
    for model in ("ellipsoid", "stable"):
        steer = np.array(data[f"{model}_steer_rad"])
        np.testing.assert_allclose(data[f"{model}_usable_steer_rad"], np.minimum(steer, CAR_STEER_MAX))
        assert data[f"{model}_car_limit_binds"] == (steer > CAR_STEER_MAX).tolist()
    # the ellipsoid's 0.41 / mu passes L / tan(0.314) = 0.893 m at mu 0.459; STABLE's at mu 0.545
    assert mu[np.array(data["ellipsoid_car_limit_binds"])].min() == pytest.approx(0.46)
    assert mu[np.array(data["stable_car_limit_binds"])].min() == pytest.approx(0.55)
    assert data["warnings"] == _warning_lines(result.err) and len(data["warnings"]) == 2
    assert "ellipsoid phi_push for mu >= 0.46 (45 of 81 values)" in data["warnings"][0]


def test_stable_warns_above_mu_one(cli) -> None:
    (stable,) = json.loads(cli("mechanics", "derive", "--mu", "1.2", "--model", "stable", "--json").out)
    mu_warning = [w for w in stable["warnings"] if w.startswith("--mu: ")]
    assert len(mu_warning) == 1 and "the STABLE bound is not conservative for mu 1.2 > 1" in mu_warning[0]
    # 0.05 + 0.46 / 1.2 = 0.433 m, below D + c^2/a = 0.41 + 2 * 0.05 (corners) and 0.41 + 0.0293 (uniform)
    assert "its R_min 0.433 m" in mu_warning[0] and "(0.510 m)" in mu_warning[0] and "(0.439 m)" in mu_warning[0]
    for mu in ("1", "0.9"):
        (row,) = json.loads(cli("mechanics", "derive", "--mu", mu, "--model", "stable", "--json").out)
        assert not [w for w in row["warnings"] if w.startswith("--mu: ")]
    # the ellipsoid model gets no such warning
    (ellipsoid,) = json.loads(cli("mechanics", "derive", "--mu", "1.2", "--model", "ellipsoid", "--json").out)
    assert not [w for w in ellipsoid["warnings"] if w.startswith("--mu: ")]
    sweep = json.loads(cli("mechanics", "sweep", "--mu", "0.5:1.5:0.1", "--json").out)
    assert any(
        w.startswith("--mu: the STABLE bound is not conservative for mu > 1 (5 of 11") for w in sweep["warnings"]
    )


# ---- the speed-aware limit (issue 21) ----------------------------------------------------------------
SPEED_KEYS = {  # derive --json, the ellipsoid row, with --speed only
    "speed_m_s",
    "floor_mu",
    "gravity_m_s2",
    "r_min_speed_aware_m",
    "steer_max_speed_aware_rad",
    "r_min_left_speed_aware_m",
    "r_min_right_speed_aware_m",
    "steer_left_speed_aware_rad",
    "steer_right_speed_aware_rad",
    "binding_speed_aware",
    "binding_left_speed_aware",
    "binding_right_speed_aware",
    "usable_steer_speed_aware_rad",
    "usable_r_min_speed_aware_m",
    "car_limit_binds_speed_aware",
    "speed_corrected_estimate_m",
}


def test_derive_with_speed_adds_the_speed_aware_limit(cli) -> None:
    plain = cli("mechanics", "derive", "--mu", "0.3")
    fast = cli("mechanics", "derive", "--mu", "0.3", "--speed", "0.4")
    assert fast.code == 0, fast.err
    old_lines = plain.out.splitlines()
    assert fast.out.splitlines()[: len(old_lines)] == old_lines  # every quasistatic line as without --speed
    (extra,) = fast.out.splitlines()[len(old_lines) :]
    assert "at 0.4 m/s (speed-aware, ellipsoid; floor mu 0.3, g 9.81 m/s^2): R_min 1.569 m  phi_push 0.183 rad" in extra
    assert "first-order estimate (D + v^2/(mu_g g))/mu 1.548 m" in extra

    plain_rows = json.loads(cli("mechanics", "derive", "--mu", "0.3", "--json").out)
    ellipsoid, stable = json.loads(cli("mechanics", "derive", "--mu", "0.3", "--speed", "0.4", "--json").out)
    assert not SPEED_KEYS & set(plain_rows[0]) and set(ellipsoid) == set(plain_rows[0]) | SPEED_KEYS
    assert stable == plain_rows[1] and {k: ellipsoid[k] for k in plain_rows[0]} == plain_rows[0]
    # mu R = D + k (rho / R)(1 + mu D / R), k = 0.4^2 / (0.3 * 9.81): 1.569 m (test_mechanics checks the closed form)
    assert ellipsoid["r_min_speed_aware_m"] == pytest.approx(1.56872, abs=1e-5)
    assert ellipsoid["steer_max_speed_aware_rad"] == pytest.approx(math.atan(0.29 / ellipsoid["r_min_speed_aware_m"]))
    assert ellipsoid["speed_corrected_estimate_m"] == pytest.approx((0.41 + 0.16 / (0.3 * 9.81)) / 0.3)
    assert ellipsoid["binding_speed_aware"] == "friction" and ellipsoid["car_limit_binds_speed_aware"] is False
    assert (ellipsoid["speed_m_s"], ellipsoid["floor_mu"], ellipsoid["gravity_m_s2"]) == (0.4, 0.3, 9.81)
    # a slippery floor: the inertia weighs more against the floor friction the push balances
    (icy,) = json.loads(
        cli(
            "mechanics",
            "derive",
            "--mu",
            "0.3",
            "--speed",
            "0.4",
            "--floor-mu",
            "0.1",
            "--model",
            "ellipsoid",
            "--json",
        ).out
    )
    assert icy["r_min_speed_aware_m"] > 1.9 > ellipsoid["r_min_speed_aware_m"]
    (still,) = json.loads(
        cli("mechanics", "derive", "--mu", "0.3", "--speed", "0", "--model", "ellipsoid", "--json").out
    )
    assert still["r_min_speed_aware_m"] == still["r_min_m"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--speed", "-0.1"], "--speed: push speed must be a finite number >= 0 m/s, got -0.1"),
        (["--speed", "nan"], "--speed: push speed must be a finite number >= 0 m/s, got nan"),
        (["--speed", "fast"], "--speed: expected a number, a list a,b,c or a range start:stop:step, got 'fast'"),
        (["--speed", "0.1,0.4"], "--speed: expected one value, got 2"),
        (["--speed", "0.4", "--model", "stable"], "--speed: the speed-aware limit is derived for the ellipsoid model"),
        (["--floor-mu", "0.5"], "--floor-mu: is used only with --speed"),
        (["--gravity", "9.8"], "--gravity: is used only with --speed"),
        (["--speed", "0.4", "--floor-mu", "0"], "--floor-mu: must be > 0, got 0"),
        (["--speed", "0.4", "--gravity", "-9.81"], "--gravity: must be > 0, got -9.81"),
    ],
)
def test_bad_speed(cli, args: list[str], message: str) -> None:
    result = cli("mechanics", "derive", "--mu", "0.3", *args)
    assert result.code == 2 and result.out == ""
    assert len(result.err.strip().splitlines()) == 1 and result.err.startswith(f"pushr: error: {message}"), result.err


def test_sweep_over_speed(cli, tmp_path: Path) -> None:
    out = tmp_path / "v.csv"
    result = cli("mechanics", "sweep", "--mu", "0.3", "--speed", "0:0.5:0.05", "--csv", str(out), "--json")
    assert result.code == 0, result.err
    data = json.loads(result.out)
    assert data["points"] == 11 and (data["speed_min"], data["speed_max"]) == (0.0, pytest.approx(0.5))
    assert (data["floor_mu"], data["gravity_m_s2"]) == (0.3, 9.81)
    radius = np.array(data["ellipsoid_r_min_speed_aware_m"])
    assert radius[0] == pytest.approx(0.41 / 0.3, rel=1e-12)  # at rest: the quasistatic D / mu
    assert (np.diff(radius) > 0).all() and radius[8] == pytest.approx(1.56872, abs=1e-5)  # 0.4 m/s
    assert data["ellipsoid_r_min_m"] == [pytest.approx(0.41 / 0.3)] * 11  # the quasistatic columns stay
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 11 and float(rows[8]["speed_m_s"]) == pytest.approx(0.4)
    assert float(rows[8]["ellipsoid_r_min_speed_aware_m"]) == pytest.approx(1.568718, abs=1e-6)
    assert float(rows[8]["speed_corrected_estimate_m"]) == pytest.approx(1.547888, abs=1e-6)


def test_sweep_mu_at_one_speed_keeps_the_old_columns(cli) -> None:
    plain = json.loads(cli("mechanics", "sweep", "--mu", "0.2:0.8:0.1", "--json").out)
    fast = json.loads(cli("mechanics", "sweep", "--mu", "0.2:0.8:0.1", "--speed", "0.25", "--json").out)
    assert {k: fast[k] for k in plain} == plain
    assert fast["speed_m_s"] == [0.25] * 7 and len(fast["ellipsoid_steer_speed_aware_rad"]) == 7
    assert (np.array(fast["ellipsoid_steer_speed_aware_rad"]) < np.array(plain["ellipsoid_steer_rad"])).all()
    grid = json.loads(cli("mechanics", "sweep", "--mu", "0.2,0.4", "--speed", "0.1,0.4", "--json").out)
    assert grid["mu"] == [0.2, 0.2, 0.4, 0.4] and grid["speed_m_s"] == [0.1, 0.4, 0.1, 0.4]  # mu outer


def test_sweep_plots_against_speed(cli, tmp_path: Path) -> None:
    out = tmp_path / "v.png"
    result = cli("mechanics", "sweep", "--mu", "0.2,0.4", "--speed", "0:0.5:0.1", "--png", str(out), "--dpi", "40")
    assert result.code == 0 and out.read_bytes().startswith(PNG_MAGIC)
    many = cli("mechanics", "sweep", "--mu", "0.1:0.9:0.05", "--speed", "0:0.5:0.1", "--png", str(tmp_path / "x.png"))
    assert many.code == 2 and "--png: a plot against speed draws one curve per mu" in many.err
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--speed", "0"], "--speed: push speed must be a finite number > 0 m/s, got 0"),
        (["--speed", "0.1,-0.4"], "--speed: push speed must be a finite number > 0 m/s, got -0.4"),
        (["--floor-mu", "0"], "--floor-mu: must be > 0 for the models' predictions, got 0"),
    ],
)
def test_validate_bad_speed(cli, args: list[str], message: str) -> None:
    result = cli("mechanics", "validate", "--mu", "0.3", *args)
    assert result.code == 2 and result.err.strip() == f"pushr: error: {message}"
