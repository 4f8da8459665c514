"""pushr mechanics derive / sweep / figure: outputs and bad input."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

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
