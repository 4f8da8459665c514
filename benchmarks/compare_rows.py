"""Are two results databases' trials the same?  Every stored metric of every trial, compared exactly.

    python benchmarks/compare_rows.py BEFORE.sqlite AFTER.sqlite [--subset]

For every trial key (config hash, scenario, system, plant, seed) the columns both databases store are compared,
except what differs from run to run by nature: ``wall_s``, ``planning_s`` (wall times), ``host``,
``finished_at`` and ``versions`` (the commit), and each repair's ``planning_s`` in ``repairs`` (a wall time
too; the rest of every repair record is compared).  Numbers must be equal exactly (NaN equals NaN), JSON columns
equal once decoded.  A column only one database has (a newer schema's) is named and not compared.  Prints the
number of rows compared and every difference, and exits 1 on a difference or on a trial missing from either
database (``--subset``: AFTER holds some of BEFORE's trials: only AFTER's are compared, each must be in
BEFORE).  The databases are opened read-only: a database of an older schema is not migrated by comparing it.

Used for the refactors that must not change behaviour (issue 18): the quick ablation run by main before the
change and by the branch after, equal rows in every stored metric.
"""

from __future__ import annotations

import argparse
import json
import math
import sqlite3
import sys
from pathlib import Path
from typing import Any

from experiments.store import JSON_COLUMNS, KEY

NOT_COMPARED = ("wall_s", "planning_s", "host", "finished_at", "versions")
NOT_COMPARED_IN_REPAIRS = ("planning_s",)  # keys of a repairs record (pushr.control.supervisor.Repair.as_dict)


def read_trials(path: Path) -> tuple[list[str], dict[tuple[Any, ...], dict[str, Any]]]:
    """The ``trials`` table's columns and its rows by key (JSON columns decoded), read-only."""
    if not path.is_file():
        raise SystemExit(f"compare_rows: {path}: no such database")
    conn = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
    try:
        columns = [r[1] for r in conn.execute("PRAGMA table_info(trials)")]
        if not columns:
            raise SystemExit(f"compare_rows: {path}: no trials table")
        rows = {}
        for values in conn.execute(f"SELECT {', '.join(columns)} FROM trials"):
            row = dict(zip(columns, values, strict=True))
            for c in JSON_COLUMNS:
                if c in row and row[c] is not None:
                    row[c] = json.loads(row[c])
            if isinstance(row.get("repairs"), list):
                row["repairs"] = [
                    {k: v for k, v in rep.items() if k not in NOT_COMPARED_IN_REPAIRS} for rep in row["repairs"]
                ]
            rows[tuple(row[k] for k in KEY)] = row
    finally:
        conn.close()
    return columns, rows


def same(a: Any, b: Any) -> bool:
    """Exactly equal, recursively through JSON values; NaN equals NaN; a bool is not a number."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if type(a) is not type(b) and not (isinstance(a, int | float) and isinstance(b, int | float)):
        return False
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def compare(before: Path, after: Path, subset: bool = False) -> tuple[int, list[str], list[str]]:
    """(rows compared, differences, columns compared) of two databases (module docstring)."""
    cols_before, rows_before = read_trials(before)
    cols_after, rows_after = read_trials(after)
    columns = [c for c in cols_before if c in cols_after and c not in KEY and c not in NOT_COMPARED]
    problems = []
    for c in cols_before:
        if c not in cols_after:
            problems.append(f"column {c}: only in {before} (not compared)")
    for c in cols_after:
        if c not in cols_before:
            print(f"column {c}: only in {after} (not compared)")
    keys = sorted(rows_after if subset else rows_before.keys() | rows_after.keys(), key=str)
    compared = 0
    for key in keys:
        name = "/".join(str(k) for k in key)
        if key not in rows_before:
            problems.append(f"{name}: not in {before}")
            continue
        if key not in rows_after:
            problems.append(f"{name}: not in {after}")
            continue
        compared += 1
        one, two = rows_before[key], rows_after[key]
        problems += [f"{name}: {c}: {one[c]!r} != {two[c]!r}" for c in columns if not same(one[c], two[c])]
    return compared, problems, columns


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--subset", action="store_true", help="AFTER holds some of BEFORE's trials")
    args = parser.parse_args()
    compared, problems, columns = compare(args.before, args.after, args.subset)
    print(f"{compared} rows compared in {len(columns)} columns ({', '.join(columns)})")
    for line in problems:
        print(line)
    print(f"{len(problems)} differences" if problems else "no differences")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
