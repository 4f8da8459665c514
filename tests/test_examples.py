"""Every script in examples/ runs, from a folder outside the checkout, and writes what it says with real numbers;
the Python snippets of docs/api.md run too."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import pushr
from pushr.metrics.trial_log import read_trial_log

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

pytestmark = pytest.mark.slow  # whole trials and experiments: about a minute together


def _run(script: Path, out: Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``python examples/NAME.py OUT`` from ``cwd`` with the checkout's package (the examples are not in the wheel)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, str(script), str(out)], cwd=cwd, env=env, capture_output=True, text=True, timeout=600
    )


def _png(path: Path) -> None:
    assert path.read_bytes().startswith(PNG_MAGIC) and path.stat().st_size > 5_000, path


def _steering_limit(out: Path) -> None:
    rows = json.loads((out / "limit.json").read_text())
    expected = pushr.derive_limit(0.4, speed=0.4)
    assert rows == expected.rows()
    ellipsoid, stable = rows
    assert (ellipsoid["model"], stable["model"]) == ("ellipsoid", "stable")
    assert 0.9 < ellipsoid["r_min_m"] < stable["r_min_m"] < 1.5  # m: mu 0.4 turns tighter than the paper's 1.6 m
    assert ellipsoid["r_min_speed_aware_m"] > ellipsoid["r_min_m"]
    sweep = pd.read_csv(out / "sweep.csv")
    assert len(sweep) == 17 and np.isfinite(sweep.select_dtypes("number").to_numpy()).all()
    assert sweep["mu"].iloc[0] == 0.1 and sweep["mu"].iloc[-1] == 0.9
    assert (np.diff(sweep["stable_r_min_m"]) < 0).all()
    _png(out / "sweep.png")
    check = pushr.check_plan(out / "plan.json")
    assert check.valid, check.summary()
    assert check.document["statistics"]["makespan_s"] > 10.0


def _compare_mpcs(out: Path) -> None:
    table = pd.read_csv(out / "comparison.csv")
    assert sorted(set(table["controller"])) == ["pushing-nmpc", "sampling"] and len(table) == 4
    assert set(table["seed"]) == {0, 1}
    for column in ("block_error_max_m", "tracking_error_mean_m", "solve_ms_median"):
        assert np.isfinite(table[column]).all() and (table[column] > 0).all(), column
    assert (table.loc[table["success"], "makespan_s"] > 10.0).all()
    for controller, seed in zip(table["controller"], table["seed"], strict=True):
        log = read_trial_log(out / f"{controller}-seed{seed}.parquet")
        robots = log[log["entity"] == "robot"]
        assert robots["solve_ms"].median() == pytest.approx(
            table.loc[(table["controller"] == controller) & (table["seed"] == seed), "solve_ms_median"].item()
        )


def _custom_experiment(out: Path) -> None:
    trials = pushr.read_results(out / "results.sqlite")
    assert len(trials) == 8 and set(trials["scenario"]) == {"S2.a", "S2.b"} and set(trials["seed"]) == {0, 1}
    assert trials["config_hash"].nunique() == 2  # the two cases: each its own setting
    assert len(pushr.read_results(out / "results.sqlite", where={"recovery": True})) == 4
    written = pd.read_csv(out / "trials.csv")
    assert len(written) == 8 and written["makespan_s"].dropna().gt(10.0).all()
    tables = (out / "tables.md").read_text()
    assert "PuSHR" in tables and "sim_mu=0.2" in tables and "recovery=True" in tables


def _figure_from_store(out: Path) -> None:
    for name in ("ablation.png", "ablation.pdf", "tables.md", "tables.tex"):
        assert (out / "figures" / name).stat().st_size > 500, name
    _png(out / "figures" / "ablation.png")
    _png(out / "block_errors.png")
    assert "recovery=True" in (out / "figures" / "tables.md").read_text()


CHECKS: dict[str, Callable[[Path], None]] = {
    "steering_limit": _steering_limit,
    "compare_mpcs": _compare_mpcs,
    "custom_experiment": _custom_experiment,
    "figure_from_store": _figure_from_store,
}
# figure_from_store draws the store custom_experiment writes (it runs the experiment itself when there is none)
NEEDS = {"figure_from_store": "custom_experiment"}


def test_every_example_has_its_check() -> None:
    assert sorted(p.stem for p in EXAMPLES) == sorted(CHECKS)


@pytest.fixture(scope="module")
def outputs() -> dict[str, Path]:
    """Each example's output folder, as the examples run (each once, from a folder of its own)."""
    return {}


@pytest.mark.parametrize("name", [p.stem for p in EXAMPLES if p.stem not in NEEDS] + list(NEEDS))
def test_the_example_runs_and_writes_real_numbers(
    name: str, outputs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> None:
    cwd = tmp_path_factory.mktemp(f"cwd-{name}")
    out = tmp_path_factory.mktemp(f"out-{name}")
    if NEEDS.get(name) in outputs:  # (run alone, it makes its own)
        shutil.copy(outputs[NEEDS[name]] / "results.sqlite", out / "results.sqlite")
    proc = _run(ROOT / "examples" / f"{name}.py", out, cwd)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"wrote {out}" in proc.stdout
    assert list(cwd.iterdir()) == []  # everything went to the folder given
    CHECKS[name](out)
    outputs[name] = out


def _api_snippets() -> str:
    text = (ROOT / "docs" / "api.md").read_text()
    blocks = re.findall(r"^```python\n(.*?)^```$", text, re.S | re.M)
    assert len(blocks) >= 5, "docs/api.md shows the API in ```python blocks"
    return "\n".join(blocks)


def test_the_snippets_of_docs_api_md_run(tmp_path: Path) -> None:
    """The snippets, in order, as one script run in an empty folder (they write there)."""
    script = tmp_path / "snippets.py"
    script.write_text(_api_snippets())
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
