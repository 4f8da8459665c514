"""The results store: an SQLite database with one row per trial, written in a transaction as each trial finishes.

Schema (``SCHEMA_VERSION`` 3; docs/experiments.md):

``trials``  -- primary key (config_hash, scenario, system, plant, seed)

=================  =======  =================================================================================
column             type     meaning
=================  =======  =================================================================================
config_hash        TEXT     :attr:`experiments.config.ExperimentConfig.config_hash` (plant + overrides)
scenario           TEXT     scenario name (S2.a ...)
system             TEXT     lc, ta-lc, gp, gp-ca, pushr, pushr-nmpc
plant              TEXT     kinematic or pybullet
seed               INTEGER  the trial's seed (start perturbation and plant noise)
success            INTEGER  1 or 0
failure_reason     TEXT     NULL, collision, block_lost, block_missed, timeout, arena, planning_failed,
                            controller_error, fault (lab)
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
controller_statuses TEXT    JSON {robot id: {controller status: control periods}} (schema 2; lab: as reported)
study_metrics      TEXT     JSON: a study's own per-trial figures ({} for a plain trial; experiments.studies)
repairs            TEXT     JSON list: the supervisor's repairs, in time order, each
                            :meth:`pushr.control.supervisor.Repair.as_dict` ({time_s, cause, robots, blocks,
                            replanned, scope, planning_s, ok, detail}); ``[]`` without recovery (schema 3)
=================  =======  =================================================================================

``meta`` -- (key TEXT PRIMARY KEY, value TEXT): ``schema_version``.  A version 1 store (without
``study_metrics``) is upgraded in place when opened: the column is added, its trials read ``{}``.

Rows are built by :func:`pushr.metrics.row.trial_row` (simulation and the lab alike).  Migration: a database of
schema 1 (before ``controller_statuses``) gains the column when it is opened (``ALTER TABLE ... ADD COLUMN``,
``{}`` in its rows) and becomes schema 2; a row without the column is stored with ``{}``.  Likewise a database
of schema 1 or 2 gains ``repairs`` (``[]`` in its rows) and becomes schema 3.  A database of a newer
schema than this pushr's is refused.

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

SCHEMA_VERSION = 3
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
    "controller_statuses",
    "study_metrics",
    "repairs",
)
JSON_COLUMNS = (
    "block_errors_m",
    "tracking_error_m",
    "assignment",
    "overrides",
    "versions",
    "controller_statuses",
    "study_metrics",
    "repairs",
)
# Columns added after schema 1: their SQL (for the migration) and the value of a row without them.
ADDED_COLUMNS: dict[str, tuple[str, Any]] = {
    "controller_statuses": ("TEXT NOT NULL DEFAULT '{}'", {}),
    "study_metrics": ("TEXT NOT NULL DEFAULT '{}'", {}),
    "repairs": ("TEXT NOT NULL DEFAULT '[]'", []),
}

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
    controller_statuses TEXT NOT NULL DEFAULT '{}',
    study_metrics TEXT NOT NULL DEFAULT '{}',
    repairs TEXT NOT NULL DEFAULT '[]',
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
            elif int(row[0]) > SCHEMA_VERSION:
                raise FieldError(
                    field, f"'{self.path}' has schema version {row[0]}, this pushr writes {SCHEMA_VERSION}"
                )
            elif int(row[0]) < SCHEMA_VERSION:
                self._migrate()
        except sqlite3.DatabaseError as exc:
            raise FieldError(field, f"'{self.path}' is not a usable SQLite database: {exc}") from None

    def _migrate(self) -> None:
        """Bring an older schema's database to this one: add the columns it lacks (module docstring)."""
        # One transaction, taken before looking (another process may be migrating it too): wholly or not at all.
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            have = {r[1] for r in self.conn.execute("PRAGMA table_info(trials)")}
            for column, (sql, _) in ADDED_COLUMNS.items():
                if column not in have:
                    self.conn.execute(f"ALTER TABLE trials ADD COLUMN {column} {sql}")
            self.conn.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))
        except BaseException:
            self.conn.rollback()
            raise
        self.conn.commit()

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
        full = {c: default for c, (_, default) in ADDED_COLUMNS.items()} | dict(row)
        values = [json.dumps(full[c], sort_keys=True) if c in JSON_COLUMNS else full.get(c) for c in COLUMNS]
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
