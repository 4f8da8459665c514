"""A trial's repairs in its pictures (``pushr run --png/--gif``, issue 19) and in the results store: the repaired
legs and each repair's marker drawn from the trial's plan history; trials without repairs drawn as before."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from matplotlib.text import Annotation
from PIL import Image, ImageChops

from experiments.store import ResultsStore
from experiments.tables import render, summarize
from pushr.control.supervisor import Repair
from pushr.metrics.evaluate import never_ran
from pushr.metrics.row import trial_row
from pushr.models.scenario_io import load_scenario
from pushr.trial.run import TrialConfig, TrialResult, run_trial
from pushr.trial.systems import get_system
from pushr.viz.repairs import repair_marks, repaired_legs
from pushr.viz.trial import REPAIR_STYLE, trial_animation, trial_figure

from .store_helpers import BASE_ROW

SHIFT = np.array([0.0, 0.3, 0.0])  # the fake repaired plan: car1's first plan moved 0.3 m in +y


@cache
def plain() -> TrialResult:
    """S2.a (PuSHR, kinematic) for 2 s, no start noise: nothing goes wrong, so no repair."""
    result = run_trial(load_scenario("S2.a"), get_system("pushr", None), TrialConfig(time_limit=2.0, start_noise=0.0))
    assert result.repairs == [] and [s for s, _, _ in result.plan_history] == [0.0] * len(result.robot_plans)
    return result


def repaired(times: tuple[float, ...] = (1.0,), ok: bool = True) -> TrialResult:
    """:func:`plain` with car1 repaired at each of ``times`` (s): its first plan shifted by ``k * SHIFT``."""
    result = plain()
    first = result.robot_plans[0]
    assert first.robot == "car1"
    repairs, history = [], list(result.plan_history)
    for k, t in enumerate(times, start=1):
        plan = replace(first, poses=first.poses + k * SHIFT)
        repairs.append(
            Repair(
                t,
                "block_lost",
                ("car1",),
                ("block1",),
                ("car1",) if ok else (),
                "robots",
                0.01,
                ok,
                "",
                plans={"car1": plan} if ok else {},
            )
        )
        if ok:
            history.append((t, "car1", plan))
    return replace(result, repairs=repairs, plan_history=history)


def _lines(fig) -> list[tuple[str, np.ndarray]]:
    return [(line.get_linestyle(), np.asarray(line.get_xydata())) for line in fig.axes[0].get_lines()]


def test_the_repaired_leg_and_the_repair_marker_are_drawn_where_they_were() -> None:
    result = repaired()
    first = result.robot_plans[0]
    fig = trial_figure(result)
    legs = [xy for style, xy in _lines(fig) if style == REPAIR_STYLE]
    assert len(legs) == 1
    np.testing.assert_allclose(legs[0], first.poses[:, :2] + SHIFT[:2])  # car1's only repair: its whole plan
    k = int(np.searchsorted(result.log.all_times, 1.0 - 1e-9))
    assert result.log.all_times[k] == pytest.approx(1.0)
    where = result.log.all_poses[k, 0, :2]  # car1's executed pose at the repair
    notes = [a for a in fig.axes[0].texts if isinstance(a, Annotation) and a.get_text().startswith("R")]
    assert [(a.get_text(), *a.xy) for a in notes] == [("R1 block_lost", *where)]
    markers = [line for line in fig.axes[0].get_lines() if line.get_marker() == "o"]
    assert len(markers) == 1 and np.allclose(markers[0].get_xydata(), [where])
    assert "repaired plans: dash-dot" in fig.axes[0].get_title()


def test_a_trial_without_repairs_draws_what_it_drew_before() -> None:
    """The repaired figure is the plain one plus the repair's artists, the plain one has none of them."""
    plain_fig, fig = trial_figure(plain()), trial_figure(repaired())
    before, after = _lines(plain_fig), _lines(fig)
    assert REPAIR_STYLE not in [style for style, _ in before] and not any(
        m.get_marker() == "o" for m in plain_fig.axes[0].get_lines()
    )
    assert len(after) == len(before) + 2  # the leg and the marker, after everything else
    for (s0, xy0), (s1, xy1) in zip(before, after, strict=False):
        assert s0 == s1 and np.array_equal(xy0, xy1)
    assert "repaired plans" not in plain_fig.axes[0].get_title()  # no repair, no line about them
    assert len(plain_fig.axes[0].texts) == len(fig.axes[0].texts) - 1


def test_a_replaced_leg_is_drawn_up_to_the_next_repair() -> None:
    result = repaired(times=(1.0, 1.5))
    legs = repaired_legs(result)
    first = result.robot_plans[0]
    dt = float(first.times[1] - first.times[0])
    # the first repaired plan was in force 0.5 s: its poses at t = 0 .. 0.5 s of its own clock
    assert [(leg.start, leg.end, leg.used) for leg in legs] == [
        (1.0, 1.5, int(round(0.5 / dt)) + 1),
        (1.0 + 0.5, np.inf, len(first.times)),
    ]
    np.testing.assert_allclose(legs[0].in_force[-1, :2], (first.poses + SHIFT)[legs[0].used - 1, :2])
    drawn = [xy for style, xy in _lines(trial_figure(result)) if style == REPAIR_STYLE]
    assert [len(xy) for xy in drawn] == [legs[0].used, len(first.times)]


def test_a_repair_without_a_plan_is_marked_with_a_cross_and_draws_no_leg() -> None:
    result = repaired(ok=False)
    assert repaired_legs(result) == []
    (mark,) = repair_marks(result)
    assert (mark.label, mark.ok, mark.robot) == ("R1 block_lost (no plan)", False, 0)
    assert [line.get_marker() for line in trial_figure(result).axes[0].get_lines()].count("X") == 1


def test_the_gif_shows_a_repair_from_its_time_on(tmp_path: Path) -> None:
    """Frames (t = 0, 0.1, ... 2 s) before the repair at 1 s are those of the plain trial's GIF; from it on not."""
    a = trial_animation(plain(), tmp_path / "plain.gif")
    b = trial_animation(repaired(), tmp_path / "repaired.gif")
    differ = []
    with Image.open(a) as one, Image.open(b) as two:
        assert one.n_frames == two.n_frames == 21
        for k in range(one.n_frames):
            one.seek(k)
            two.seek(k)
            differ.append(ImageChops.difference(one.convert("RGB"), two.convert("RGB")).getbbox() is not None)
    assert differ == [False] * 10 + [True] * 11


def test_the_store_keeps_the_repairs_and_the_tables_count_them(tmp_path: Path) -> None:
    records = [r.as_dict() for r in repaired(times=(1.0, 1.5)).repairs]
    row = trial_row(
        config_hash=BASE_ROW["config_hash"],
        scenario="S2.a",
        system="pushr",
        plant="kinematic",
        seed=0,
        evaluation=never_ran(load_scenario("S2.a").blocks, "timeout", "test"),
        assignment={},
        planning_s=0.0,
        wall_s=0.0,
        overrides=BASE_ROW["overrides"],
        versions={},
        host="",
        controller_statuses={},
        warmup_ms={},
        repairs=records,
    )
    plain_row = dict(row, seed=1, repairs=[])
    with ResultsStore(tmp_path / "r.sqlite") as store:
        assert store.add(row) and store.add(plain_row)
        rows = store.rows()
    assert [len(r["repairs"]) for r in rows] == [2, 0]
    assert rows[0]["repairs"][1] == {
        "time_s": 1.5,
        "cause": "block_lost",
        "robots": ["car1"],
        "blocks": ["block1"],
        "replanned": ["car1"],
        "scope": "robots",
        "planning_s": 0.01,
        "ok": True,
        "detail": "",
    }
    (cell,) = summarize(rows)
    assert (cell["repairs_mean"], cell["repaired_trials"], cell["repair_causes"]) == (1.0, 1, {"block_lost": 2})
    md = render([cell], "markdown")
    assert "**Repairs per trial, mean over every trial" in md and "| PuSHR | 1.00 (1/2) |" in md
    assert "repairs_mean" in render([cell], "csv").splitlines()[0]
    (quiet,) = summarize(rows[1:])  # no trial repaired: no repairs table, no repair columns
    assert "Repairs" not in render([quiet], "markdown") and "repair" not in render([quiet], "csv")


def test_a_schema_2_store_gains_the_repairs_column(tmp_path: Path) -> None:
    db = tmp_path / "v2.sqlite"
    with ResultsStore(db) as store:
        store.add(
            BASE_ROW
            | {
                "scenario": "S2.a",
                "system": "pushr",
                "seed": 0,
                "success": True,
                "failure_reason": None,
                "makespan_s": 9.0,
                "min_distance_m": 0.5,
            }
        )
    with sqlite3.connect(db) as conn:  # as schema 2 left it: no repairs column
        conn.execute("ALTER TABLE trials DROP COLUMN repairs")
        conn.execute("UPDATE meta SET value = '2' WHERE key = 'schema_version'")
    conn.close()
    with ResultsStore(db) as store:
        (old,) = store.rows()
        assert old["repairs"] == [] and old["makespan_s"] == 9.0
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone() == ("3",)
        assert json.loads(conn.execute("SELECT repairs FROM trials").fetchone()[0]) == []
    conn.close()


def test_compare_rows_compares_the_repairs_but_not_their_planning_times(tmp_path: Path) -> None:
    records = [r.as_dict() for r in repaired().repairs]
    row = BASE_ROW | {"scenario": "S2.a", "system": "pushr", "seed": 0, "success": True, "failure_reason": None}
    row |= {"makespan_s": 9.0, "min_distance_m": 0.5, "repairs": records}
    dbs = {name: tmp_path / f"{name}.sqlite" for name in ("a", "slower", "other")}
    for name, repairs in (
        ("a", records),
        ("slower", [dict(records[0], planning_s=1.5)]),
        ("other", [dict(records[0], cause="block_missed")]),
    ):
        with ResultsStore(dbs[name]) as store:
            store.add(row | {"repairs": repairs})
    script = [sys.executable, str(Path(__file__).parents[1] / "benchmarks" / "compare_rows.py")]

    def run(other: str) -> tuple[int, list[str]]:
        done = subprocess.run([*script, str(dbs["a"]), str(dbs[other])], capture_output=True, text=True)
        return done.returncode, done.stdout.splitlines()

    assert run("slower")[0] == 0 and run("slower")[1][-1] == "no differences"
    code, out = run("other")
    assert code == 1 and out[-1] == "1 differences" and "repairs" in out[1] and "block_missed" in out[1]
