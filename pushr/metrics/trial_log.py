"""A trial's log as a long-format table (``pushr run --log``): one row per (time, entity), CSV or parquet.

Columns, in this order:

=============  ========  ==================================================================================
column         type      meaning
=============  ========  ==================================================================================
``t``          float     s since the plan's publication; the control periods ``k = 0 .. K-1`` and the end
``entity``     str       ``robot`` or ``block``
``id``         str       the robot's or block's id in the scenario
``x``, ``y``   float     m, world frame: a robot's rear axle, a block's centre (true poses)
``yaw``        float     rad, CCW, wrapped to (-pi, pi]
``v_cmd``      float     robots: the speed command computed at ``t`` (m/s); NaN for blocks and at the end
``steer_cmd``  float     robots: the steering command (rad); NaN for blocks and at the end
``solve_ms``   float     robots: the controller's solve time for that command (ms); NaN likewise
``contact``    str       blocks: the id of the robot whose bumper pushes the block at ``t``, ``""`` if none;
                         always ``""`` for robots
=============  ========  ==================================================================================

Rows are ordered by time, then robots (scenario order), then blocks (scenario order): a trial with ``K`` control
periods, ``n`` robots and ``m`` blocks has ``(K + 1) * (n + m)`` rows, the last ``n + m`` being the state after
the last period (at ``TrialLog.end_time``).  A trial the supervisor repaired (docs/recovery.md) has one more row
per repair after those, in time order: ``entity`` ``repair``, ``id`` the robot it was for, ``x``, ``y``, ``yaw``
that robot's pose at the repair's period, ``solve_ms`` its planning time, and ``contact`` what it did:
``"<cause> <scope> <replanned robots, comma-separated, or 'no-plan'> <blocks, comma-separated>"``.
The format follows the file's suffix: ``.csv`` (pandas) or
``.parquet`` (pyarrow).  Files are written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from pushr.sim.executor import TrialLog
from pushr.util.atomic import atomic_path
from pushr.util.errors import FieldError

LOG_SUFFIXES = (".parquet", ".csv")
COLUMNS = ("t", "entity", "id", "x", "y", "yaw", "v_cmd", "steer_cmd", "solve_ms", "contact")
FLOAT_COLUMNS = ("t", "x", "y", "yaw", "v_cmd", "steer_cmd", "solve_ms")
STRING_COLUMNS = ("entity", "id", "contact")


def log_format(path: str | os.PathLike[str], field: str = "--log") -> str:
    """``csv`` or ``parquet`` from the file's suffix; a :class:`FieldError` on ``field`` for anything else."""
    suffix = Path(path).suffix.lower()
    if suffix not in LOG_SUFFIXES:
        raise FieldError(field, f"unsupported log format '{suffix or Path(path).name}' (use .parquet or .csv)")
    return suffix[1:]


def _normalized(frame: pd.DataFrame) -> pd.DataFrame:
    """The table with its columns in order and of their types (the same after a round trip through a file)."""
    out = frame.loc[:, list(COLUMNS)].copy()
    for name in FLOAT_COLUMNS:
        out[name] = out[name].astype(np.float64)
    for name in STRING_COLUMNS:
        out[name] = out[name].fillna("").astype(str)
    return out.reset_index(drop=True)


def trial_log_frame(log: TrialLog, block_ids: Sequence[str]) -> pd.DataFrame:
    """The long-format table of ``log`` (see the module docstring); ``block_ids`` name the log's blocks."""
    robots = list(log.robots)
    blocks = list(block_ids)
    n, m = len(robots), len(blocks)
    poses = log.all_poses
    rows = poses.shape[0]  # K + 1
    block_poses = log.all_block_poses if m else np.zeros((rows, 0, 3))
    if block_poses.shape != (rows, m, 3):
        raise ValueError(f"the log's blocks {block_poses.shape[1:2]} do not match {m} block ids")
    k = len(log.times)
    entities = n + m
    xyz = np.concatenate([poses, block_poses], axis=1).reshape(-1, 3)
    per_entity = np.full((rows, entities, 3), np.nan)  # v_cmd, steer_cmd, solve_ms
    per_entity[:k, :n, :2] = log.commands
    per_entity[:k, :n, 2] = log.solve_ms
    commands = per_entity.reshape(-1, 3)
    contact = np.full((rows, entities), "", dtype=object)
    if m:
        index = log.all_block_contact
        names = np.array(robots + [""], dtype=object)  # -1 (free) picks the trailing ""
        contact[:, n:] = names[np.where(index >= 0, index, n)]
    frame = pd.DataFrame(
        {
            "t": np.repeat(log.all_times, entities),
            "entity": np.tile(np.array(["robot"] * n + ["block"] * m, dtype=object), rows),
            "id": np.tile(np.array(robots + blocks, dtype=object), rows),
            "x": xyz[:, 0],
            "y": xyz[:, 1],
            "yaw": xyz[:, 2],
            "v_cmd": commands[:, 0],
            "steer_cmd": commands[:, 1],
            "solve_ms": commands[:, 2],
            "contact": contact.reshape(-1),
        }
    )
    if log.repairs:
        frame = pd.concat([frame, _repair_rows(log)], ignore_index=True)
    return _normalized(frame)


def _repair_rows(log: TrialLog) -> pd.DataFrame:
    """One row per repair (module docstring)."""
    rows = []
    times = log.all_times
    poses = log.all_poses
    for rep in log.repairs:
        record = rep.as_dict()
        robot = record["robots"][0]
        k = min(int(np.searchsorted(times, record["time_s"] - 1e-9)), len(times) - 1)
        x, y, yaw = poses[k, log.robots.index(robot)]
        what = ",".join(record["replanned"]) or "no-plan"
        rows.append(
            {
                "t": record["time_s"],
                "entity": "repair",
                "id": robot,
                "x": x,
                "y": y,
                "yaw": yaw,
                "v_cmd": np.nan,
                "steer_cmd": np.nan,
                "solve_ms": 1e3 * record["planning_s"],
                "contact": f"{record['cause']} {record['scope']} {what} {','.join(record['blocks']) or '-'}",
            }
        )
    return pd.DataFrame(rows)


def empty_trial_log_frame() -> pd.DataFrame:
    """The table of a trial that never ran (``planning_failed``): the columns, no rows."""
    return _normalized(pd.DataFrame({name: pd.Series(dtype=object) for name in COLUMNS}))


def write_trial_log(
    log: TrialLog | None, block_ids: Sequence[str], path: str | os.PathLike[str], field: str = "--log"
) -> Path:
    """Write the table of ``log`` to ``path`` (``.csv`` or ``.parquet``) atomically; returns the path.  Without a
    log (the trial never ran) the table has its columns and no rows."""
    fmt = log_format(path, field)
    frame = trial_log_frame(log, block_ids) if log is not None else empty_trial_log_frame()
    with atomic_path(path, field) as tmp:
        if fmt == "csv":
            frame.to_csv(tmp, index=False)
        else:
            frame.to_parquet(tmp, index=False)
    return Path(path)


def read_trial_log(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a table written by :func:`write_trial_log` (the format from the suffix), with its column types."""
    fmt = log_format(path, "log")
    if fmt == "csv":
        frame = pd.read_csv(path, dtype={name: str for name in STRING_COLUMNS}, keep_default_na=False, na_values=[""])
    else:
        frame = pd.read_parquet(path)
    missing = [c for c in COLUMNS if c not in frame.columns]
    if missing:
        raise FieldError("log", f"{path} is not a trial log: no column(s) {', '.join(missing)}")
    return _normalized(frame)
