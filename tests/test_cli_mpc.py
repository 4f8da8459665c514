"""``pushr mpc compare`` and ``pushr mpc bench``: the JSON contract, CSV output, errors."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from experiments.studies.tracking import RUN_KEYS, SUMMARY_KEYS

BENCH_KEYS = {"controller", "solve_ms_median", "solve_ms_p95"}


@pytest.fixture(scope="module")
def s2a_plan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from pushr.models.scenario_io import load_scenario
    from pushr.planning.pipeline import plan_document

    path = tmp_path_factory.mktemp("plan") / "S2.a.json"
    path.write_text(json.dumps(plan_document(load_scenario("S2.a"))))
    return path


def test_compare_json_and_csv(cli, s2a_plan: Path, tmp_path: Path) -> None:
    out = tmp_path / "runs.csv"
    result = cli(
        "mpc",
        "compare",
        "S2.a",
        "--plan",
        str(s2a_plan),
        "--controllers",
        "sampling,gp",
        "--seeds",
        "2",
        "--csv",
        str(out),
        "--json",
        "--db",
        str(tmp_path / "a.sqlite"),
    )
    assert result.code == 0, result.err
    rows = json.loads(result.out)
    assert [r["controller"] for r in rows] == ["sampling", "gp"]
    for row in rows:
        assert set(SUMMARY_KEYS) <= set(row)
        assert 0.0 <= row["cte_mean_m"] <= row["cte_max_m"] < 0.05  # the plans are tracked to centimetres
        assert row["reached_contact"] == 1.0 and row["contacts_total"] == 4  # 2 robots x 2 seeds
        assert row["min_dist_m"] > 0.3
        assert 0.0 < row["solve_ms_median"] <= row["solve_ms_p95"] <= row["solve_ms_max"]
        assert row["time_err_mean_s"] < 0.2
    with out.open() as f:
        table = list(csv.DictReader(f))
    assert [(r["controller"], r["seed"]) for r in table] == [
        ("sampling", "0"),
        ("sampling", "1"),
        ("gp", "0"),
        ("gp", "1"),
    ]
    assert set(table[0]) == {"scenario", *RUN_KEYS}
    assert table[0]["scenario"] == "S2.a"
    # the seeds differ (noise), but each run is reproducible (run again into another store)
    again = cli(
        "mpc", "compare", "S2.a", "--plan", str(s2a_plan), "--controllers", "sampling", "--seeds", "2", "--json",
        "--db", str(tmp_path / "b.sqlite"),
    )  # fmt: skip
    assert json.loads(again.out)[0]["cte_max_m"] == rows[0]["cte_max_m"]
    # the runs are stored, one tracking trial per (controller, seed), the controller in the overrides
    from experiments.store import ResultsStore

    with ResultsStore(tmp_path / "a.sqlite") as store:
        stored = store.rows()
    assert sorted((r["overrides"]["controller"], r["seed"]) for r in stored) == sorted(
        (r["controller"], int(r["seed"])) for r in table
    )
    assert {r["system"] for r in stored} == {"tracking"} and all(r["success"] for r in stored)
    by = {(r["overrides"]["controller"], r["seed"]): r for r in stored}
    for r in table:
        assert float(r["cte_max_m"]) == by[(r["controller"], int(r["seed"]))]["study_metrics"]["cte_max_m"]
    # resumed: the same command takes every run from the store, with the same figures
    resumed = cli(
        "mpc", "compare", "S2.a", "--plan", str(s2a_plan), "--controllers", "sampling,gp", "--seeds", "2", "--json",
        "--db", str(tmp_path / "a.sqlite"),
    )  # fmt: skip
    assert json.loads(resumed.out) == rows
    with ResultsStore(tmp_path / "a.sqlite") as store:
        assert store.count() == 4


def test_compare_text_output(cli, s2a_plan: Path, tmp_path: Path) -> None:
    result = cli(
        "mpc", "compare", "S2.a", "--plan", str(s2a_plan), "--controllers", "gp", "--seeds", "1", "--no-noise",
        "--db", str(tmp_path / "r.sqlite"),
    )  # fmt: skip
    assert result.code == 0, result.err
    assert "S2.a: 2 robots" in result.out and "gp" in result.out


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (("--controllers", "sampling,mppi"), "--controllers"),
        (("--controllers", ","), "--controllers"),
        (("--seeds", "0"), "--seeds"),
        (("--settle", "-1"), "--settle"),
    ],
)
def test_compare_bad_input_is_one_line_exit_2(cli, s2a_plan: Path, args: tuple[str, ...], field: str) -> None:
    result = cli("mpc", "compare", "S2.a", "--plan", str(s2a_plan), *args)
    assert result.code == 2
    assert field in result.err and len(result.err.strip().splitlines()) == 1


def test_compare_rejects_a_plan_for_another_scenario(cli, s2a_plan: Path, tmp_path: Path) -> None:
    db = tmp_path / "r.sqlite"
    result = cli(
        "mpc", "compare", "S2.b", "--plan", str(s2a_plan), "--controllers", "gp", "--seeds", "1", "--db", str(db)
    )
    assert result.code == 2 and "--plan" in result.err and not db.exists()  # bad input writes nothing


def test_bench_json(cli) -> None:
    result = cli("mpc", "bench", "--controllers", "sampling,gp", "--duration", "0.5", "--json")
    assert result.code == 0, result.err
    rows = json.loads(result.out)
    assert [r["controller"] for r in rows] == ["sampling", "gp"]
    for row in rows:
        assert set(row) >= BENCH_KEYS
        assert 0.0 < row["solve_ms_median"] <= row["solve_ms_p95"]
        assert row["calls"] == 4 * (25 - 10)  # 4 robots, 25 calls each, 10 warm-up calls not counted


def test_bench_bad_controller(cli) -> None:
    result = cli("mpc", "bench", "--controllers", "nope")
    assert result.code == 2 and "--controllers" in result.err
