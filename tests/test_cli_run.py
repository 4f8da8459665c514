"""``pushr run`` (one trial: metrics, log, pictures; bad input checked before it runs) and ``pushr demo``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pushr.trial.run
from pushr.control.factory import CONTROLLERS
from pushr.metrics.trial_log import read_trial_log
from pushr.trial.run import TrialResult
from pushr.trial.systems import SYSTEMS

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
GIF_MAGIC = b"GIF89a"
REQUIRED = {
    "scenario": str,
    "system": str,
    "sim": str,
    "seed": int,
    "success": bool,
    "makespan_s": float,
    "min_distance_m": float,
    "block_errors_m": dict,
    "planning_s": float,
    "wall_s": float,
}


def test_run_json_log_and_pictures(cli, tmp_path: Path, trials: list[TrialResult]) -> None:
    log, png, gif = tmp_path / "out" / "log.csv", tmp_path / "out" / "t.png", tmp_path / "out" / "t.gif"
    result = cli("run", "S2.b", "--json", "--log", str(log), "--png", str(png), "--gif", str(gif))
    assert result.code == 0, result.err
    data = json.loads(result.out)
    for key, kind in REQUIRED.items():
        assert isinstance(data[key], kind), (key, data[key])
    assert data["failure_reason"] is None and data["success"] is True
    assert (data["scenario"], data["system"], data["sim"], data["seed"]) == ("S2.b", "pushr", "kinematic", 0)
    assert set(data["block_errors_m"]) == {"block1", "block2"} and max(data["block_errors_m"].values()) < 0.1
    assert data["outputs"] == {"log": str(log), "png": str(png), "gif": str(gif)}
    assert png.read_bytes().startswith(PNG_MAGIC) and gif.read_bytes().startswith(GIF_MAGIC)
    assert sorted(p.name for p in log.parent.iterdir()) == ["log.csv", "t.gif", "t.png"]  # no temporaries

    (trial,) = trials
    assert trial.log is not None
    k, n, m = len(trial.log.times), len(trial.log.robots), trial.log.block_poses.shape[1]
    full = read_trial_log(log)
    repairs = full[full["entity"] == "repair"]  # one row per repair, after the states
    assert len(repairs) == len(trial.repairs) and list(repairs.index) == list(
        range(len(full) - len(repairs), len(full))
    )
    table = full[full["entity"] != "repair"]
    assert len(table) == (k + 1) * (n + m)
    assert (table["entity"] == "robot").sum() == (k + 1) * n and (table["entity"] == "block").sum() == (k + 1) * m
    assert table["t"].nunique() == k + 1 and math.isclose(table["t"].iloc[-1], trial.log.end_time)
    final = table[table["t"] == table["t"].iloc[-1]]
    np.testing.assert_allclose(final[final["entity"] == "block"][["x", "y", "yaw"]], trial.log.final_block_poses)
    assert set(table["contact"]) == {"", "car1", "car2"}  # each car pushed its block
    assert data["makespan_s"] == trial.makespan_s


def test_run_prints_a_metrics_table(cli, tmp_path: Path) -> None:
    log = tmp_path / "log.parquet"
    result = cli("run", "S2.b", "--log", str(log))
    assert result.code == 0, result.err
    for text in ("S2.b: system pushr, kinematic plant, seed 0", "success", "makespan", "min distance", "block1"):
        assert text in result.out
    assert "car1" in result.out and "tracking error" in result.out and "wall time" in result.out
    assert f"wrote {log}" in result.out
    assert len(read_trial_log(log)) > 0


def test_a_failed_trial_is_a_result_exit_0(cli) -> None:
    result = cli("run", "S2.b", "--time-limit", "1", "--json")
    assert result.code == 0, result.err
    data = json.loads(result.out)
    assert data["success"] is False and data["failure_reason"] == "timeout" and data["makespan_s"] is None
    assert "from its goal" in data["failure_detail"]
    text = cli("run", "S2.b", "--time-limit", "1")
    assert text.code == 0 and "FAILED: timeout" in text.out


def test_help_documents_exit_status_and_names(cli) -> None:
    result = cli("run", "--help")
    assert result.code == 0
    text = " ".join(result.out.split())
    assert "Exit status: 0 when the trial ran, whether it succeeded or not" in text
    for name in (*SYSTEMS, *CONTROLLERS):
        assert name in text
    assert "run" in cli("--help").out


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (("nope",), "SCENARIO"),
        (("S2.b", "--system", "nope"), "--system"),
        (("S2.b", "--sim", "nope"), "--sim"),
        (("S2.b", "--controller", "nope"), "--controller"),
        (("S2.b", "--system", "lc", "--controller", "sampling"), "--controller"),
        (("S2.b", "--log", "{tmp}/out.txt"), "--log"),
        (("S2.b", "--png", "{tmp}/out.xyz"), "--png"),
        (("S2.b", "--gif", "{tmp}/out.png"), "--gif"),
        (("S2.b", "--video", "{tmp}/out.avi"), "--video"),
        (("S2.b", "--video", "{tmp}/out.mp4"), "--video"),  # kinematic plant: no video
        (("S2.b", "--gui"), "--gui"),
        (("S2.b", "--seed", "-1"), "--seed"),
        (("S2.b", "--time-limit", "0"), "--time-limit"),
        (("S2.b", "--mu", "-0.2"), "--mu"),
        (("S2.b", "--png", "{tmp}"), "--png"),  # a directory
        (("S2.b", "--log", "{tmp}/file/log.csv"), "--log"),  # under a file: cannot be created
        (("S2.b", "--png", "{tmp}/ok.png", "--gif", "{tmp}/file/t.gif"), "--gif"),
    ],
)
def test_bad_input_exit_2_before_the_trial(
    cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: tuple[str, ...], field: str
) -> None:
    def never(*_a: Any, **_k: Any) -> None:
        raise AssertionError("the trial ran despite bad input")

    monkeypatch.setattr(pushr.trial.run, "run_trial", never)
    (tmp_path / "file").write_text("a file, not a folder\n")
    result = cli("run", *(a.replace("{tmp}", str(tmp_path)) for a in args))
    assert result.code == 2, result.err
    lines = result.err.strip().splitlines()
    assert len(lines) == 1 and f"{field}:" in lines[0] and "Traceback" not in result.err, result.err
    assert [p.name for p in tmp_path.iterdir()] == ["file"]  # nothing written
    assert result.out == ""


def test_pictures_of_a_trial_that_never_ran(tmp_path: Path) -> None:
    from pushr.viz.scene import save_figure
    from pushr.viz.trial import trial_animation, trial_figure

    from .test_trial_gif import never_ran

    failed = never_ran("S2.a")
    save_figure(trial_figure(failed), tmp_path / "f.png")
    trial_animation(failed, tmp_path / "f.gif")
    assert (tmp_path / "f.png").stat().st_size > 0 and (tmp_path / "f.gif").read_bytes().startswith(GIF_MAGIC)


def test_demo_writes_its_three_files(cli, tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result = cli("demo", "--out", str(out), "--json")
    assert result.code == 0, result.err
    data = json.loads(result.out)
    assert (data["scenario"], data["system"], data["sim"], data["seed"]) == ("S4.a", "pushr", "kinematic", 0)
    assert data["success"] is True and isinstance(data["makespan_s"], float)
    assert data["outputs"] == {
        "scenario_png": str(out / "S4.a-scenario.png"),
        "trial_png": str(out / "S4.a-trial.png"),
        "trial_gif": str(out / "S4.a-trial.gif"),
    }
    assert sorted(p.name for p in out.iterdir()) == ["S4.a-scenario.png", "S4.a-trial.gif", "S4.a-trial.png"]
    assert (out / "S4.a-scenario.png").read_bytes().startswith(PNG_MAGIC)
    assert (out / "S4.a-trial.png").read_bytes().startswith(PNG_MAGIC)
    assert (out / "S4.a-trial.gif").read_bytes().startswith(GIF_MAGIC)


@pytest.mark.slow  # a second demo (~4 s); the JSON one above covers the files
def test_demo_text_names_its_folder_and_files(cli, tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result = cli("demo", "--out", str(out))
    assert result.code == 0, result.err
    assert "S4.a: system pushr, kinematic plant, seed 0" in result.out and "success" in result.out
    assert f"outputs in {out}/:" in result.out
    for name in ("S4.a-scenario.png", "S4.a-trial.png", "S4.a-trial.gif"):
        assert name in result.out and (out / name).stat().st_size > 0


def test_controller_options_on_the_command_line(cli) -> None:
    from pushr.cli.common import parse_options

    assert parse_options(["d_safe=0.4", "collision=false", "offset=centred"]) == {
        "d_safe": 0.4,
        "collision": False,
        "offset": "centred",
    }
    for args, says in [
        (("--option", "mu=0.3"), "'mu' is not an option of controller 'sampling'"),
        (("--controller", "nmpc", "--option", "d_safe=-1"), "options.d_safe: must be > 0 m"),
        (("--option", "d_safe"), "expected KEY=VALUE"),
    ]:
        result = cli("run", "S2.a", *args)
        assert result.code == 2 and says in result.err and result.err.count("\n") == 1, result.err
