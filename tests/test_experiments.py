"""Experiments: configs, the results store, the runner (resume after a kill, determinism, Ray), the tables."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from experiments.config import ConfigError, Overrides, load_config, parse_config
from experiments.runner import run_experiment
from experiments.store import KEY, ResultsStore
from experiments.tables import render, summarize
from pushr.cli.main import main
from pushr.util.errors import FieldError

from .signal_helpers import SIGNALS, PushrProcess, session_members, wait_until_gone
from .store_helpers import PAPER, config_hash, store_cells

TINY = """format: pushr-experiment/1
name: tiny
systems: [pushr]
scenarios: [S2.b]
plant: kinematic
trials: {trials}
"""
VOLATILE = ("wall_s", "planning_s", "host", "finished_at", "versions")


def tiny(tmp_path: Path, trials: int = 3, systems: str = "[pushr]") -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY.format(trials=trials).replace("[pushr]", systems))
    return path


def stable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows without what the clock or the host decide (a repair's planning time too)."""
    return [
        {k: v for k, v in r.items() if k not in VOLATILE}
        | {"repairs": [{k: v for k, v in rep.items() if k != "planning_s"} for rep in r["repairs"]]}
        for r in rows
    ]


def test_built_in_configs() -> None:
    full, quick = load_config("ablation"), load_config("ablation-quick")
    assert len(full.trial_specs()) == 6 * 8 * 100 and len(quick.trial_specs()) == 6 * 8 * 5  # 5 + pushr-nmpc
    assert full.config_hash == quick.config_hash  # the quick trials are the first five of the full ones
    assert {s.key for s in quick.trial_specs()} <= {s.key for s in full.trial_specs()}
    assert full.trial_specs()[0].seed == 0 and full.trial_specs()[-1].seed == 99


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"format": "x"}, "format"),
        ({"systems": ["pushr", "nope"]}, "systems[1]"),
        ({"systems": []}, "systems"),
        ({"scenarios": ["S9.z"]}, "scenarios[0]"),
        ({"plant": "mujoco"}, "plant"),
        ({"trials": 0}, "trials"),
        ({"trials": 1.5}, "trials"),
        ({"overrides": {"sim_mu": -1}}, "overrides.sim_mu"),
        ({"overrides": {"weights": {"a_x": 1}}}, "overrides.weights.a_x"),
        ({"overrides": {"colour": 1}}, "overrides.colour"),
        ({"extra": 1}, "extra"),
    ],
)
def test_bad_configs_name_the_field(change: dict[str, Any], field: str) -> None:
    doc: dict[str, Any] = {
        "format": "pushr-experiment/1",
        "name": "x",
        "systems": ["pushr"],
        "scenarios": ["S2.b"],
        "plant": "kinematic",
        "trials": 2,
    }
    doc.update(change)
    with pytest.raises(ConfigError) as info:
        parse_config(doc)
    assert info.value.field == field
    assert "\n" not in str(info.value)


def test_the_overrides_change_the_hash_and_reach_the_trial(tmp_path: Path) -> None:
    base = load_config(str(tiny(tmp_path)))
    path = tmp_path / "mu.yaml"
    path.write_text(TINY.format(trials=1) + "overrides: {sim_mu: 0.1, weights: {a_col: 0}}\n")
    changed = load_config(str(path))
    assert changed.config_hash != base.config_hash
    from experiments.runner import trial_config

    config = trial_config(changed.trial_specs()[0])
    assert config.block_physics.mu == 0.1 and config.weights == {"a_col": 0.0}


def test_the_studies_keep_the_first_releases_hashes_and_tell_their_own_apart() -> None:
    """Overrides added for the studies, at their defaults, and the ``trial`` study stay out of the hash: a store
    written before keeps resuming (the ablation's hash as it was, 42ee2155...)."""
    ablation = load_config("ablation")
    assert ablation.config_hash == "42ee215548a9e0dc" and "controller" not in ablation.overrides.as_dict()
    doc: dict[str, Any] = {
        "format": "pushr-experiment/1", "name": "x", "systems": ["pushr"], "scenarios": ["S2.a"],
        "plant": "kinematic", "trials": 1,
    }  # fmt: skip
    push = parse_config(doc | {"study": "push"})
    nmpc = parse_config(doc | {"overrides": {"controller": "pushing-nmpc", "controller_options": {"mu": 0.2}}})
    tracking = parse_config(doc | {"study": "tracking", "systems": ["tracking"], "overrides": {"controller": "gp"}})
    hashes = {ablation.config_hash, push.config_hash, nmpc.config_hash, tracking.config_hash}
    assert len(hashes) == 4
    from experiments.runner import trial_config

    config = trial_config(nmpc.trial_specs()[0])
    assert config.controller_options == {"mu": 0.2}
    steer = parse_config(doc | {"overrides": {"plan_steer": 0.2}})
    assert trial_config(steer.trial_specs()[0]).planner.steer_push == 0.2
    for change, field in [
        ({"study": "sweep"}, "study"),
        ({"study": "tracking", "systems": ["tracking"]}, "overrides.controller"),
        ({"study": "tracking", "overrides": {"controller": "gp"}}, "systems[0]"),
        ({"overrides": {"controller": "mppi"}}, "overrides.controller"),
        ({"overrides": {"hold": {"car1": -1}}}, "overrides.hold.car1"),
    ]:
        with pytest.raises(ConfigError) as info:
            parse_config(doc | change)
        assert info.value.field == field


def test_a_version_1_store_is_upgraded_in_place(tmp_path: Path) -> None:
    from experiments.store import COLUMNS

    db = tmp_path / "v1.sqlite"
    old = [c for c in COLUMNS if c not in ("controller_statuses", "study_metrics", "repairs")]  # schema 1's
    with sqlite3.connect(db) as conn:
        conn.execute(f"CREATE TABLE trials ({', '.join(old)}, PRIMARY KEY ({', '.join(KEY)}))")
        conn.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
        conn.execute("INSERT INTO meta VALUES ('schema_version', '1')")
        values = ["h", "S2.a", "pushr", "kinematic", 0, 1, None, "", 10.0, 0.5, "{}", "{}", "{}", 0.1, 1.0, "{}"]
        conn.execute(f"INSERT INTO trials VALUES ({', '.join('?' * len(old))})", [*values, "{}", "h:1", "t"])
    conn.close()
    with ResultsStore(db) as store:
        (row,) = store.rows()
    assert row["study_metrics"] == {} and row["controller_statuses"] == {} and row["makespan_s"] == 10.0
    assert row["repairs"] == []
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0] == "3"
    conn.close()


def test_the_store_never_stores_a_trial_twice(tmp_path: Path) -> None:
    row = {
        "config_hash": "h",
        "scenario": "S2.a",
        "system": "pushr",
        "plant": "kinematic",
        "seed": 0,
        "success": True,
        "failure_reason": None,
        "failure_detail": "",
        "makespan_s": 10.0,
        "min_distance_m": 0.5,
        "block_errors_m": {"b": 0.01},
        "tracking_error_m": {"r": 0.002},
        "assignment": {"r": ["b"]},
        "planning_s": 0.1,
        "wall_s": 1.0,
        "overrides": {},
        "versions": {"pushr": "x"},
        "host": "h:1",
        "finished_at": "2026-12-13T00:00:00+00:00",
    }
    with ResultsStore(tmp_path / "r.sqlite") as store:
        assert store.add(row) is True
        assert store.add(dict(row, makespan_s=99.0)) is False
        assert store.count() == 1
        (back,) = store.rows()
    assert back["makespan_s"] == 10.0 and back["block_errors_m"] == {"b": 0.01} and back["success"] is True


# The trials table as schema 1 made it (before controller_statuses), for the migration.
SCHEMA_1 = """
CREATE TABLE trials (
    config_hash TEXT NOT NULL, scenario TEXT NOT NULL, system TEXT NOT NULL, plant TEXT NOT NULL,
    seed INTEGER NOT NULL, success INTEGER NOT NULL, failure_reason TEXT, failure_detail TEXT NOT NULL DEFAULT '',
    makespan_s REAL, min_distance_m REAL, block_errors_m TEXT NOT NULL, tracking_error_m TEXT NOT NULL,
    assignment TEXT NOT NULL, planning_s REAL NOT NULL, wall_s REAL NOT NULL, overrides TEXT NOT NULL,
    versions TEXT NOT NULL, host TEXT NOT NULL DEFAULT '', finished_at TEXT NOT NULL,
    PRIMARY KEY (config_hash, scenario, system, plant, seed)
);
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
INSERT INTO meta VALUES ('schema_version', '1');
INSERT INTO trials VALUES ('h', 'S2.a', 'pushr', 'kinematic', 0, 1, NULL, '', 21.5, 0.61, '{"block1": 0.03}',
    '{"car1": 0.004}', '{"car1": ["block1"]}', 0.2, 3.0, '{}', '{"pushr": "x"}', 'h:1', '2026-12-13T00:00:00+00:00');
"""


def test_a_schema_1_database_gains_controller_statuses_and_keeps_its_rows(tmp_path: Path) -> None:
    db = tmp_path / "old.sqlite"
    with sqlite3.connect(db) as conn:
        conn.executescript(SCHEMA_1)
    with ResultsStore(db) as store:
        (old,) = store.rows()
        assert old["controller_statuses"] == {}  # the migrated rows: nothing was counted
        assert (old["makespan_s"], old["min_distance_m"], old["block_errors_m"]) == (21.5, 0.61, {"block1": 0.03})
        assert old["tracking_error_m"] == {"car1": 0.004} and old["success"] is True
        new = dict(old, seed=1, controller_statuses={"car1": {"ok": 1000, "stop": 75}})
        assert store.add(new)
        del new["controller_statuses"]  # a row of an older writer
        assert store.add(dict(new, seed=2))
    with ResultsStore(db) as store:  # opened again: nothing more to migrate
        statuses = {r["seed"]: r["controller_statuses"] for r in store.rows()}
    assert statuses == {0: {}, 1: {"car1": {"ok": 1000, "stop": 75}}, 2: {}}
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone() == ("3",)
        conn.execute("UPDATE meta SET value = '4' WHERE key = 'schema_version'")
    with pytest.raises(FieldError, match="schema version 4, this pushr writes 3"):
        ResultsStore(db)


def test_compare_rows_names_every_difference_and_missing_trial(tmp_path: Path) -> None:
    cells = [("pushr", "S2.a", True, 10.0, 0.5), ("gp", "S2.a", False, None, 0.3), ("lc", "S2.a", True, 12.0, 0.4)]
    before, after, fewer = tmp_path / "before.sqlite", tmp_path / "after.sqlite", tmp_path / "fewer.sqlite"
    store_cells(before, cells)
    store_cells(after, [cells[0], ("gp", "S2.a", False, None, 0.30000000000000004), cells[2]])
    store_cells(fewer, cells[:1])
    script = [sys.executable, str(Path(__file__).parents[1] / "benchmarks" / "compare_rows.py")]

    def run(*args: Path | str) -> tuple[int, list[str]]:
        done = subprocess.run([*script, *map(str, args)], capture_output=True, text=True)
        return done.returncode, done.stdout.splitlines()

    code, out = run(before, before)
    assert code == 0 and out[0].startswith("3 rows compared in 12 columns") and out[-1] == "no differences"
    code, out = run(before, after)
    key = f"{config_hash('kinematic', PAPER)}/S2.a/gp/kinematic/1"
    assert code == 1 and out[1:] == [f"{key}: min_distance_m: 0.3 != 0.30000000000000004", "1 differences"]
    assert run(before, fewer, "--subset")[0] == 0  # fewer's one trial is before's
    code, out = run(before, fewer)
    assert code == 1 and out[0].startswith("1 rows compared") and len(out) == 4 and "not in" in out[1]


def test_a_foreign_file_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"not a database at all" * 100)
    assert main(["experiment", "tables", "--db", str(junk)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--db" in err[0]


def _count(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(db, timeout=5) as conn:
            return int(conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0])
    except sqlite3.OperationalError:
        return 0


def test_resume_after_kill_9_finishes_with_every_trial_once(tmp_path: Path) -> None:
    config, db = tiny(tmp_path, trials=6), tmp_path / "r.sqlite"
    cmd = [sys.executable, "-m", "pushr.cli.main", "experiment", "run", str(config), "--db", str(db), "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while _count(db) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    stored = _count(db)
    assert 2 <= stored < 6  # killed mid-run: some trials stored, some not
    done = subprocess.run(cmd + ["--json"], capture_output=True, text=True, check=True)
    summary = json.loads(done.stdout)
    assert summary["already_done"] == stored and summary["ran"] == 6 - stored
    with ResultsStore(db) as store:
        rows = store.rows()
    assert len(rows) == 6 and len({tuple(r[k] for k in KEY) for r in rows}) == 6
    assert sorted(r["seed"] for r in rows) == list(range(6))


def test_same_config_and_seeds_give_identical_metrics_in_process_and_in_a_pool(tmp_path: Path) -> None:
    config = load_config(str(tiny(tmp_path, trials=2, systems="[gp, gp-ca, pushr]")))
    run_experiment(config, str(tmp_path / "a.sqlite"), workers=1, progress=False)
    run_experiment(config, str(tmp_path / "b.sqlite"), workers=2, progress=False)
    with ResultsStore(tmp_path / "a.sqlite") as a, ResultsStore(tmp_path / "b.sqlite") as b:
        rows_a, rows_b = a.rows(), b.rows()
    assert len(rows_a) == 6
    assert stable(rows_a) == stable(rows_b)
    # every robot's controller called once per control period: the same total for every robot of a trial
    for row in rows_a:
        totals = {sum(counts.values()) for counts in row["controller_statuses"].values()}
        assert len(row["controller_statuses"]) == 2 and len(totals) == 1 and totals.pop() > 500
    # gp and gp-ca shared each seed's plan (same assignment and planner): the same planning time was reported
    plans = {(r["seed"], r["system"]): r["planning_s"] for r in rows_a}
    assert plans[(0, "gp")] == plans[(0, "gp-ca")] and plans[(1, "gp")] == plans[(1, "gp-ca")]


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed")
def test_ray_gives_the_same_rows_as_the_local_backend(tmp_path: Path) -> None:
    # open loop: a repair's search has a wall-clock budget (1.5 s, as on a robot), which a loaded machine can run
    # out of; the backends are compared on what the clock does not decide
    path = tiny(tmp_path, trials=2, systems="[gp-ca, pushr]")
    path.write_text(path.read_text() + "overrides: {recovery: false}\n")
    config = load_config(str(path))
    run_experiment(config, str(tmp_path / "local.sqlite"), workers=1, progress=False)
    summary = run_experiment(config, str(tmp_path / "ray.sqlite"), workers=2, backend="ray", progress=False)
    assert summary.ran == 4
    with ResultsStore(tmp_path / "local.sqlite") as a, ResultsStore(tmp_path / "ray.sqlite") as b:
        assert stable(a.rows()) == stable(b.rows())


def _synthetic(db: Path) -> None:
    store_cells(
        db,
        [  # (system, scenario, success, makespan, min distance)
            ("pushr", "S2.a", True, 10.0, 0.5),
            ("pushr", "S2.a", True, 12.0, 0.6),
            ("pushr", "S2.a", True, 14.0, 0.7),
            ("pushr", "S2.a", False, None, 0.2),
            ("gp", "S2.a", False, None, 0.3),
            ("gp", "S2.a", True, 30.0, 0.4),
        ],
    )


def test_tables_match_hand_computed_values(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "s.sqlite"
    _synthetic(db)
    with ResultsStore(db) as store:
        records = {(r["system"], r["scenario"]): r for r in summarize(store.rows())}
    p = records[("pushr", "S2.a")]
    assert p["trials"] == 4 and p["success_rate"] == 0.75
    assert p["makespan_mean_s"] == pytest.approx(12.0) and p["makespan_std_s"] == pytest.approx(2.0)
    assert p["min_distance_mean_m"] == pytest.approx(0.6) and p["min_distance_std_m"] == pytest.approx(0.1)
    assert p["paper_success_rate"] == 1.0 and p["paper_makespan_s"] == 20.02
    g = records[("gp", "S2.a")]
    assert g["success_rate"] == 0.5 and g["makespan_mean_s"] == 30.0 and g["makespan_std_s"] == 0.0
    assert g["paper_success_rate"] == 0.99
    assert p["failures"] == {"collision": 1} and g["failures"] == {"collision": 1}
    assert list(records) == [("gp", "S2.a"), ("pushr", "S2.a")]  # the paper's system order
    md = render(list(records.values()), "markdown")
    assert "| PuSHR | 0.75 (1.00) n=4 |" in md and "12.00 ± 2.00 (20.02) n=3" in md and "| GP | 0.50 (0.99) n=2 |" in md
    assert "Failed trials by reason" in md and "| PuSHR | collision 1 |" in md
    tex = render(list(records.values()), "latex")
    assert r"12.00 $\pm$ 2.00 (20.02) n=3" in tex and r"\toprule" in tex
    assert main(["experiment", "tables", "--db", str(db), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    keys = {"system", "scenario", "trials", "success_rate", "makespan_mean_s", "makespan_std_s"}
    assert keys | {"min_distance_mean_m", "min_distance_std_m", "paper_success_rate"} <= set(out[0])
    assert main(["experiment", "tables", "--db", str(db), "--format", "csv"]) == 0
    assert capsys.readouterr().out.count("\n") == 3  # header + two cells


MU_02, MU_01 = Overrides(sim_mu=0.2, recovery=False), Overrides(sim_mu=0.1, recovery=False)


def mixed_settings(db: Path) -> None:
    """PuSHR on S2.a under three settings, two trials each: the paper's (10 s, 12 s), sim_mu 0.2 (both succeed in
    20 s and 22 s), sim_mu 0.1 (both fail): pooled, they would be one cell of 4/6."""
    store_cells(db, [("pushr", "S2.a", True, 10.0, 0.5), ("pushr", "S2.a", True, 12.0, 0.7)])
    store_cells(db, [("pushr", "S2.a", True, 20.0, 0.4), ("pushr", "S2.a", True, 22.0, 0.6)], overrides=MU_02)
    store_cells(db, [("pushr", "S2.a", False, None, 0.3), ("pushr", "S2.a", False, None, 0.3)], overrides=MU_01)


def test_tables_never_pool_trials_of_different_overrides(tmp_path: Path) -> None:
    db = tmp_path / "mixed.sqlite"
    mixed_settings(db)
    with ResultsStore(db) as store:
        records = summarize(store.rows())
    assert [(r["system"], r["scenario"], r["trials"]) for r in records] == [("pushr", "S2.a", 2)] * 3  # not 1 x 6
    assert [r["n"] for r in records] == [2, 2, 2]
    paper, mu01, mu02 = records  # the paper's settings first, then the others by their description
    assert (
        paper["paper_settings"]
        and paper["changes"] == {}
        and paper["config_hash"] == load_config("ablation").config_hash
    )
    assert paper["success_rate"] == 1.0 and paper["makespan_mean_s"] == pytest.approx(11.0)
    assert paper["paper_success_rate"] == 1.0 and paper["paper_makespan_s"] == 20.02
    assert mu01["changes"] == {"sim_mu": 0.1} and mu01["setting"] == "kinematic plant, overrides sim_mu=0.1"
    assert mu01["success_rate"] == 0.0 and mu01["n_successful"] == 0 and mu01["failures"] == {"collision": 2}
    assert mu02["success_rate"] == 1.0 and mu02["makespan_mean_s"] == pytest.approx(21.0)
    assert mu02["makespan_std_s"] == pytest.approx(2**0.5) and mu02["config_hash"] == config_hash("kinematic", MU_02)
    for other in (mu01, mu02):  # not the paper's settings: no paper values beside them
        assert not other["paper_settings"]
        assert other["paper_success_rate"] is None and other["paper_makespan_s"] is None
        assert other["paper_min_distance_m"] is None
    md = render(records, "markdown")
    assert "of 3 settings, never averaged together" in md
    blocks = md.split("**Success rate")[1:]
    assert len(blocks) == 3
    assert "the paper's settings" in blocks[0] and "| PuSHR | 1.00 (1.00) n=2 |" in blocks[0]
    assert "11.00 ± 1.41 (20.02) n=2" in blocks[0]
    assert (
        "overrides sim_mu=0.1" in blocks[1] and "| PuSHR | 0.00 n=2 |" in blocks[1] and "| PuSHR | – n=0 |" in blocks[1]
    )
    assert (
        "overrides sim_mu=0.2" in blocks[2] and "| PuSHR | 1.00 n=2 |" in blocks[2] and "21.00 ± 1.41 n=2" in blocks[2]
    )
    assert md.count("(1.00)") == 1 and md.count("(20.02)") == 1  # the paper's values beside the paper's cell only
    tex = render(records, "latex")
    assert r"\footnotesize kinematic plant, overrides sim\_mu=0.1" in tex


def test_tables_cli_chooses_a_setting_with_where_or_config_hash(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "mixed.sqlite"
    mixed_settings(db)

    def tables(*flags: str) -> list[dict[str, Any]]:
        assert main(["experiment", "tables", "--db", str(db), "--json", *flags]) == 0
        return list(json.loads(capsys.readouterr().out))

    every = tables()
    assert len(every) == 3 and sorted(r["success_rate"] for r in every) == [0.0, 1.0, 1.0]
    old = {"system", "scenario", "trials", "success_rate", "makespan_mean_s", "makespan_std_s", "min_distance_mean_m"}
    new = {"n", "n_successful", "config_hash", "plant", "overrides", "setting", "changes", "paper_settings"}
    assert old | new | {"min_distance_std_m", "paper_success_rate", "failures", "scenario_name"} <= set(every[0])
    (only,) = tables("--where", "sim_mu=0.1")
    assert only["success_rate"] == 0.0 and only["n"] == 2 and only["overrides"]["sim_mu"] == 0.1
    (paper,) = tables("--where", "sim_mu=default", "--where", "plant=kinematic")
    assert paper["paper_settings"] and paper["paper_success_rate"] == 1.0
    (mu02,) = tables("--config-hash", config_hash("kinematic", MU_02)[:6])
    assert mu02["makespan_mean_s"] == pytest.approx(21.0)
    assert tables("--where", "plant=kinematic") == every
    assert main(["experiment", "tables", "--db", str(db), "--where", "sim_mu=0.1"]) == 0
    text = capsys.readouterr().out
    assert "overrides sim_mu=0.1" in text and "sim_mu=0.2" not in text and "never averaged" not in text
    for bad, field in (
        (["--where", "colour=red"], "--where"),
        (["--where", "sim_mu"], "--where"),
        (["--where", "sim_mu=slippery"], "--where"),
        (["--where", "sim_mu=0.3"], "--where"),
        (["--config-hash", "zz"], "--config-hash"),
        (["--config-hash", "0000000"], "--config-hash"),
    ):
        assert main(["experiment", "tables", "--db", str(db), *bad]) == 2, bad
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line.startswith(f"pushr: error: {field}: "), line
    assert main(["experiment", "tables", "--db", str(db), "--where", "sim_mu=0.3"]) == 2
    err = capsys.readouterr().err  # names what the database does hold
    assert "sim_mu=0.1" in err and "sim_mu=0.2" in err and config_hash("kinematic", MU_01) in err


def test_a_custom_scenario_is_shown_by_its_name_without_the_papers_values(tmp_path: Path) -> None:
    import dataclasses

    from pushr.models.scenario_io import load_scenario, scenario_to_yaml

    path = tmp_path / "scenarios" / "my-file.yaml"
    path.parent.mkdir()
    path.write_text(scenario_to_yaml(dataclasses.replace(load_scenario("S2.a"), name="corridor")))
    db = tmp_path / "custom.sqlite"
    store_cells(db, [("pushr", str(path), True, 9.0, 0.5), ("pushr", "S2.a", True, 10.0, 0.5)])
    with ResultsStore(db) as store:
        records = summarize(store.rows())
    md = render(records, "markdown")
    assert "| system | S2.a | corridor |" in md and str(path) not in md and "my-file" not in md
    assert "| PuSHR | 1.00 (1.00) n=1 | 1.00 n=1 |" in md  # a custom scenario has no paper values
    built_in, custom = records  # the paper's scenarios first
    assert custom["scenario"] == str(path) and custom["scenario_name"] == "corridor"
    assert custom["paper_settings"] and custom["paper_success_rate"] is None and custom["paper_makespan_s"] is None
    assert built_in["scenario_name"] == "S2.a" and built_in["paper_success_rate"] == 1.0
    path.unlink()  # gone since the run: the file's name stands in
    from experiments.tables import scenario_name

    scenario_name.cache_clear()
    with ResultsStore(db) as store:
        assert summarize(store.rows())[1]["scenario_name"] == "my-file"


def test_run_cli_json_and_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "r.sqlite"
    assert main(["experiment", "run", str(tiny(tmp_path, 1)), "--db", str(db), "--workers", "1", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["ran"] == 1 and summary["total"] == 1 and summary["failures"] == 0
    assert main(["experiment", "run", "nope", "--db", str(db)]) == 2
    assert main(["experiment", "run", str(tiny(tmp_path, 1)), "--db", str(db), "--workers", "0"]) == 2
    assert main(["experiment", "run", str(tiny(tmp_path, 1)), "--db", str(db), "--ray-address", "x:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("pushr: error: ") for line in err)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize(("signum", "code"), SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_signal_to_the_runner_stops_it_and_its_workers_keeping_what_finished(
    tmp_path: Path, signum: int, code: int
) -> None:
    """SIGINT or SIGTERM to the runner alone (not its process group) after its first finished trial, with trials
    still running on 2 workers: it exits 130 / 143 with a resume hint, its workers stop too (they do not finish
    their unstorable trials), the finished trials are kept, and the same command resumes."""
    config, db = tiny(tmp_path, trials=4), tmp_path / "r.sqlite"
    args = ["experiment", "run", str(config), "--db", str(db), "--workers", "2"]
    run = PushrProcess(args, tmp_path)
    try:
        assert "0/4 trials, 0 failed" in run.wait_for("experiment tiny:")  # progress off a terminal, at once
        run.wait_for("1/4 trials")
        run.send(signum)
        assert run.finish() == code
        assert wait_until_gone(run.sid) == []  # no worker (nor forkserver) left
    finally:
        run.kill_session()
    assert "interrupted" in run.stderr and "run the same command to resume" in run.stderr
    # The pool's queues are closed on the way out: the resource tracker used to warn of leaked semaphores.
    assert "leaked" not in run.stderr and "Warning" not in run.stderr, run.stderr
    stored = _count(db)
    assert 1 <= stored < 4  # what finished is kept; the trials in flight were abandoned
    again = PushrProcess([*args, "--json", "--no-progress"], tmp_path)
    assert again.finish() == 0 and again.stderr == ""
    summary = json.loads(again.stdout)
    assert summary["already_done"] == stored and summary["ran"] == 4 - stored
    assert _count(db) == 4


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_kill_9_of_the_runner_leaves_no_process_of_its_pool(tmp_path: Path) -> None:
    """``kill -9`` of the runner mid-run (its 2 workers inside trials): no worker, forkserver or resource tracker
    of its pool survives it (they used to run on, parented to init)."""
    config, db = tiny(tmp_path, trials=6), tmp_path / "r.sqlite"
    run = PushrProcess(["experiment", "run", str(config), "--db", str(db), "--workers", "2"], tmp_path)
    try:
        run.wait_for("1/6 trials")  # the pool is up and its workers are running the next trials
        assert len(session_members(run.sid)) >= 4  # the runner, the forkserver, 2 workers (and a resource tracker)
        run.send(signal.SIGKILL)
        assert run.finish() == -signal.SIGKILL
        survivors = wait_until_gone(run.sid)
    finally:
        run.kill_session()
    assert survivors == []
    assert 1 <= _count(db) < 6
