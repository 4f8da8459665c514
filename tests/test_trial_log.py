"""The trial log table (pushr.metrics.trial_log): its rows, columns, and round trips through CSV and parquet."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pushr.metrics.trial_log import COLUMNS, read_trial_log, trial_log_frame, write_trial_log
from pushr.sim.executor import TrialLog
from pushr.util.errors import FieldError


def _log(k: int = 3) -> TrialLog:
    """Two robots, two blocks, ``k`` periods; block 0 pushed by robot 1 from period 1 on, to the end."""
    rng = np.random.default_rng(0)
    contact = np.full((k, 2), -1, dtype=np.int64)
    contact[1:, 0] = 1
    return TrialLog(
        robots=("car1", "car2"),
        times=np.arange(k) * 0.02,
        poses=rng.normal(size=(k, 2, 3)),
        commands=rng.normal(size=(k, 2, 2)),
        solve_ms=rng.uniform(0.1, 1.0, size=(k, 2)),
        final_poses=rng.normal(size=(2, 3)),
        block_poses=rng.normal(size=(k, 2, 3)),
        block_contact=contact,
        final_block_poses=rng.normal(size=(2, 3)),
        end_time=k * 0.02,
        end_reason="finished",
        final_block_contact=np.array([1, -1]),
    )


def test_one_row_per_time_and_entity() -> None:
    log = _log(3)
    frame = trial_log_frame(log, ["block1", "block2"])
    assert list(frame.columns) == list(COLUMNS)
    assert len(frame) == (3 + 1) * (2 + 2)
    assert list(frame["entity"][:4]) == ["robot", "robot", "block", "block"]
    assert list(frame["id"][:4]) == ["car1", "car2", "block1", "block2"]
    np.testing.assert_array_equal(frame["t"].to_numpy().reshape(4, 4)[:, 0], log.all_times)
    robots = frame[frame["entity"] == "robot"]
    blocks = frame[frame["entity"] == "block"]
    np.testing.assert_array_equal(robots[["x", "y", "yaw"]].to_numpy().reshape(4, 2, 3), log.all_poses)
    np.testing.assert_array_equal(blocks[["x", "y", "yaw"]].to_numpy().reshape(4, 2, 3), log.all_block_poses)
    np.testing.assert_array_equal(robots[["v_cmd", "steer_cmd"]].to_numpy()[:6].reshape(3, 2, 2), log.commands)
    np.testing.assert_array_equal(robots["solve_ms"].to_numpy()[:6].reshape(3, 2), log.solve_ms)
    assert robots[["v_cmd", "steer_cmd", "solve_ms"]].iloc[-2:].isna().all().all()  # no command after the end
    assert blocks[["v_cmd", "steer_cmd", "solve_ms"]].isna().all().all()
    assert list(blocks["contact"]) == ["", "", "car2", "", "car2", "", "car2", ""]
    assert (robots["contact"] == "").all()


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip(tmp_path: Path, suffix: str) -> None:
    log = _log(5)
    path = write_trial_log(log, ["block1", "block2"], tmp_path / f"sub/log{suffix}")
    back = read_trial_log(path)
    pd.testing.assert_frame_equal(back, trial_log_frame(log, ["block1", "block2"]))
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # written atomically: no temporary left


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_a_trial_that_never_ran_has_an_empty_table(tmp_path: Path, suffix: str) -> None:
    back = read_trial_log(write_trial_log(None, ["block1"], tmp_path / f"log{suffix}"))
    assert list(back.columns) == list(COLUMNS) and len(back) == 0


def test_unknown_format_is_a_field_error(tmp_path: Path) -> None:
    with pytest.raises(FieldError, match="--log: unsupported log format '.txt'"):
        write_trial_log(_log(), ["block1", "block2"], tmp_path / "log.txt")
    assert list(tmp_path.iterdir()) == []
