"""The results store: an SQLite database with one row per trial, written in a transaction as each trial finishes.

Schema (``SCHEMA_VERSION`` 2; docs/experiments.md):

``trials``  -- primary key (config_hash, scenario, system, plant, seed)

=================  =======  =================================================================================
column             type     meaning
=================  =======  =================================================================================
config_hash        TEXT     :attr:`experiments.config.ExperimentConfig.config_hash` (plant + overrides)
scenario           TEXT     scenario name (S2.a ...)
system             TEXT     lc, ta-lc, gp, gp-ca, pushr
plant              TEXT     kinematic or pybullet
seed               INTEGER  the trial's seed (start perturbation and plant noise)
success            INTEGER  1 or 0
failure_reason     TEXT     NULL, collision, block_lost, block_missed, timeout, arena, planning_failed, fault (lab)
failure_detail     TEXT     who and where
makespan_s         REAL     NULL unless successful
min_distance_m     REAL     NULL when nothing ran
block_errors_m     TEXT     JSON {block id: final distance to its goal, m}
tracking_error_m   TEXT     JSON {robot id: mean cross-track error, m, or null}
assignment         TEXT     JSON {robot id: [block ids]}
planning_s         REAL     assignment + planning wall time
wall_s             REAL     the whole trial's wall time
overrides          TEXT     JSON of the overrides the trial ran with
versions           TEXT     JSON {pushr, commit, python, numpy, platform}
host               TEXT     where it ran (hostname:pid)
finished_at        TEXT     UTC ISO 8601
study_metrics      TEXT     JSON: a study's own per-trial figures ({} for a plain trial; experiments.studies)
=================  =======  =================================================================================

``meta`` -- (key TEXT PRIMARY KEY, value TEXT): ``schema_version``.  A version 1 store (without
``study_metrics``) is upgraded in place when opened: the column is added, its trials read ``{}``.

Durability: WAL journal, one transaction per trial (``INSERT OR IGNORE`` on the primary key), so a killed
runner loses at most the trials in flight and a re-run never stores a trial twice.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pushr.util.errors import FieldError

SCHEMA_VERSION = 2
KEY = ("config_hash", "scenario", "system", "plant", "seed")
COLUMNS = (
    *KEY,
    "success",
    "failure_reason",
    "failure_detail",
    "makespan_s",
    "min_distance_m",
    "block_errors_m",
    "tracking_error_m",
    "assignment",
    "planning_s",
    "wall_s",
    "overrides",
    "versions",
    "host",
    "finished_at",
    "study_metrics",
)
JSON_COLUMNS = ("block_errors_m", "tracking_error_m", "assignment", "overrides", "versions", "study_metrics")
OPTIONAL: dict[str, Any] = {"study_metrics": {}}  # columns a row may leave out (their value when it does)

_CREATE = """
CREATE TABLE IF NOT EXISTS trials (
    config_hash TEXT NOT NULL,
    scenario TEXT NOT NULL,
    system TEXT NOT NULL,
    plant TEXT NOT NULL,
    seed INTEGER NOT NULL,
    success INTEGER NOT NULL,
    failure_reason TEXT,
    failure_detail TEXT NOT NULL DEFAULT '',
    makespan_s REAL,
    min_distance_m REAL,
    block_errors_m TEXT NOT NULL,
    tracking_error_m TEXT NOT NULL,
    assignment TEXT NOT NULL,
    planning_s REAL NOT NULL,
    wall_s REAL NOT NULL,
    overrides TEXT NOT NULL,
    versions TEXT NOT NULL,
    host TEXT NOT NULL DEFAULT '',
    finished_at TEXT NOT NULL,
    study_metrics TEXT NOT NULL DEFAULT '{}',
    PRIMARY KEY (config_hash, scenario, system, plant, seed)
);
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
"""


class ResultsStore:
    """One SQLite results database (created on first use)."""

    def __init__(self, path: str | Path, field: str = "--db") -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise FieldError(field, f"'{self.path}' is a directory, expected a database file")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.conn = sqlite3.connect(self.path, timeout=30.0)
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA synchronous=NORMAL")
            self.conn.executescript(_CREATE)
            row = self.conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
            if row is None:
                with self.conn:
                    self.conn.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            elif int(row[0]) == 1:
                self._upgrade_from_1()
            elif int(row[0]) != SCHEMA_VERSION:
                raise FieldError(
                    field, f"'{self.path}' has schema version {row[0]}, this pushr writes {SCHEMA_VERSION}"
                )
        except sqlite3.DatabaseError as exc:
            raise FieldError(field, f"'{self.path}' is not a usable SQLite database: {exc}") from None

    def _upgrade_from_1(self) -> None:
        """Version 1 -> 2: the ``study_metrics`` column, ``{}`` for the trials stored before."""
        with self.conn:
            self.conn.execute("ALTER TABLE trials ADD COLUMN study_metrics TEXT NOT NULL DEFAULT '{}'")
            self.conn.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def done_keys(self, config_hash: str | None = None) -> set[tuple[Any, ...]]:
        """Keys of the stored trials (of one config hash, or all)."""
        sql = f"SELECT {', '.join(KEY)} FROM trials"
        if config_hash:
            return {tuple(r) for r in self.conn.execute(sql + " WHERE config_hash = ?", (config_hash,))}
        return {tuple(r) for r in self.conn.execute(sql)}

    def add(self, row: Mapping[str, Any]) -> bool:
        """Store one trial in its own transaction; False if it was already there (never stored twice)."""
        values = [
            json.dumps(row[c] if c in row else OPTIONAL[c], sort_keys=True) if c in JSON_COLUMNS else row.get(c)
            for c in COLUMNS
        ]
        values[COLUMNS.index("success")] = int(bool(row["success"]))
        with self.conn:
            cur = self.conn.execute(
                f"INSERT OR IGNORE INTO trials ({', '.join(COLUMNS)}) VALUES ({', '.join('?' * len(COLUMNS))})",
                values,
            )
        return cur.rowcount == 1

    def rows(self, config_hash: str | None = None) -> list[dict[str, Any]]:
        """Every stored trial as a dict (JSON columns decoded), in key order."""
        sql = f"SELECT {', '.join(COLUMNS)} FROM trials"
        args: Iterable[Any] = ()
        if config_hash:
            sql += " WHERE config_hash = ?"
            args = (config_hash,)
        out = []
        for r in self.conn.execute(sql + f" ORDER BY {', '.join(KEY)}", tuple(args)):
            d = dict(zip(COLUMNS, r, strict=True))
            for c in JSON_COLUMNS:
                d[c] = json.loads(d[c])
            d["success"] = bool(d["success"])
            out.append(d)
        return out

    def count(self) -> int:
        return int(self.conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0])


__all__ = ["COLUMNS", "JSON_COLUMNS", "KEY", "SCHEMA_VERSION", "ResultsStore"]
