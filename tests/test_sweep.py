"""``pushr experiment tables --sweep`` (experiments.sweep): a study's cells with n, the success rate and its Wilson
interval, the block error's mean and standard error, on synthetic trials of a small grid config."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from experiments.config import load_config
from experiments.store import ResultsStore
from experiments.sweep import block_error_m, sweep, wilson
from pushr.cli.main import main

from .store_helpers import store_study

STUDY = {
    "format": "pushr-experiment/1", "name": "study", "systems": ["pushr", "pushr-nmpc"], "scenarios": ["S4.a"],
    "trials": 4, "overrides": {"planner_mu": 0.25, "recovery": False},
    "grid": {"plant": ["kinematic"], "delay_steps": [1, 3], "sim_mu": [0.15, 0.6]},
}  # fmt: skip
WINS = {("pushr", 0.15): 3, ("pushr", 0.6): 1, ("pushr-nmpc", 0.15): 4, ("pushr-nmpc", 0.6): 0}  # seeds < k succeed


def outcome(system: str, scenario: str, plant: str, delay: int, mu: float, seed: int) -> tuple[bool, dict[str, float]]:
    """pushr at mu 0.15, delay 1: seeds 0-2 succeed; block errors 0.01 * (seed + 1) and 3x that (mean 0.02 (s+1))."""
    wins = WINS[(system, mu)] - (delay == 3)
    e = 0.01 * (seed + 1) * (2 if system == "pushr-nmpc" else 1)
    return seed < wins, {"b1": e, "b2": 3 * e}


def study(tmp_path: Path) -> tuple[Path, Path]:
    path, db = tmp_path / "study.yaml", tmp_path / "r.sqlite"
    path.write_text(json.dumps(STUDY))
    assert store_study(db, load_config(str(path)), outcome) == 2 * 1 * 4 * 4
    return path, db


def test_the_wilson_interval_is_the_score_equations_roots() -> None:
    z = 1.959963984540054
    for k, n in ((3, 4), (1, 20), (19, 20), (7, 13)):
        p = k / n
        # (p - q)^2 = z^2 q (1 - q) / n, a quadratic in q: (1 + z^2/n) q^2 - (2p + z^2/n) q + p^2 = 0
        roots = sorted(np.roots([1 + z * z / n, -(2 * p + z * z / n), p * p]).real)
        assert wilson(k, n) == pytest.approx(tuple(roots), abs=1e-12)
    assert wilson(0, 4) == pytest.approx((0.0, z * z / (4 + z * z)), abs=1e-12)  # 0.4899
    assert wilson(4, 4)[1] == 1.0 and wilson(0, 4)[0] == 0.0
    assert block_error_m({"block_errors_m": {"a": 0.1, "b": 0.3}}) == pytest.approx(0.2)
    assert block_error_m({"block_errors_m": {}}) is None


@given(n=st.integers(1, 500), data=st.data())
def test_the_wilson_interval_holds_the_rate_and_ends_at_0_and_1_exactly(n: int, data: st.DataObject) -> None:
    # A figure draws rate - low and high - rate as error bars: neither may be negative, not even by rounding (the
    # robustness figure failed on 0 of 14, whose low end came out 1.4e-17).
    k = data.draw(st.integers(0, n))
    low, high = wilson(k, n)
    assert 0.0 <= low <= k / n <= high <= 1.0
    assert (low == 0.0) == (k == 0) and (high == 1.0) == (k == n)


def test_sweep_records_give_each_cell_its_n_rate_interval_and_block_error(tmp_path: Path) -> None:
    path, db = study(tmp_path)
    with ResultsStore(db) as store:
        records = sweep(store.rows(), ["plant", "delay_steps", "sim_mu"])
    assert len(records) == 8
    # ordered by plant, delay, then scenario and system, the last swept field (sim_mu) fastest
    assert [(r["sweep"]["delay_steps"], r["system"], r["sweep"]["sim_mu"]) for r in records[:4]] == [
        (1, "pushr", 0.15),
        (1, "pushr", 0.6),
        (1, "pushr-nmpc", 0.15),
        (1, "pushr-nmpc", 0.6),
    ]
    first = records[0]
    assert first["sweep"] == {"plant": "kinematic", "delay_steps": 1, "sim_mu": 0.15}
    assert (first["n"], first["n_successful"], first["success_rate"]) == (4, 3, 0.75)
    assert (first["success_low"], first["success_high"]) == pytest.approx(wilson(3, 4))
    # per trial 0.02 (seed + 1) m: mean 0.05, standard error std([0.02, 0.04, 0.06, 0.08]) / 2
    assert first["block_error_mean_m"] == pytest.approx(0.05)
    assert first["block_error_se_m"] == pytest.approx(math.sqrt(((0.03**2 + 0.01**2) * 2) / 3) / 2)
    assert first["failures"] == {"block_lost": 1} and first["block_error_n"] == 4
    slow = next(r for r in records if r["system"] == "pushr-nmpc" and r["sweep"]["delay_steps"] == 3)
    assert slow["sweep"]["sim_mu"] == 0.15 and slow["success_rate"] == 0.75
    assert slow["block_error_mean_m"] == pytest.approx(0.1)
    # the fields shown first, then every other that differs (none here); nothing of another setting pooled
    with ResultsStore(db) as store:
        auto = sweep(store.rows())
    assert list(auto[0]["sweep"]) == ["sim_mu", "delay_steps"] and len(auto) == 8


def test_tables_sweep_on_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, db = study(tmp_path)
    args = ["experiment", "tables", "--db", str(db), "--config", str(path), "--sweep"]
    assert main(args) == 0
    md = capsys.readouterr().out
    assert "| plant | delay_steps | sim_mu | scenario | system | n | success | 95 % interval |" in md
    assert "| kinematic | 1 | 0.15 | S4.a | PuSHR | 4 | 0.75 | [0.30, 0.95] | 0.050 ± 0.013 | block_lost 1 |" in md
    assert "| kinematic | 3 | 0.6 | S4.a | PuSHR-NMPC | 4 | 0.00 | [0.00, 0.49] | 0.100 ± 0.026 | block_lost 4 |" in md
    assert "other overrides: planner_mu=0.25" in md and md.count("| kinematic |") == 8
    assert main([*args, "--json"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert records[0]["case"] == "plant=kinematic,delay_steps=1,sim_mu=0.15" and records[0]["success_rate"] == 0.75
    assert main([*args, "--format", "csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("plant,delay_steps,sim_mu,system,scenario,scenario_name,n,") and len(lines) == 9
    assert main([*args[:-1], "--sweep", "sim_mu", "--format", "latex"]) == 0
    tex = capsys.readouterr().out
    assert r"sim\_mu & delay\_steps & scenario" in tex and r"0.050 $\pm$ 0.013" in tex  # plant: one value
    assert main([*args[:-1], "--sweep", "mu"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--sweep: unknown field 'mu'" in err
