"""The robustness study's headline table: successes per (plant, system) and simulated friction, pooled.

    python benchmarks/robustness_summary.py --db robust.sqlite [--config robustness] [--by delay_steps] [--json]

Reads the store through the public API (:func:`pushr.experiment_tables` with ``sweep``) and adds up the
cells' counts over the scenarios (and, unless ``--by delay_steps``, the actuation delays): per (plant, system,
simulated μ) the successful trials out of n, and the block error's mean over every trial of those cells (the
mean of the cells' means weighted by their trial counts, m).  Pooling counts is only a summary: the per-cell
table with its Wilson intervals is ``pushr experiment tables --db DB --config robustness --sweep``.  The
failures are the reasons of the failed trials, pooled the same way.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from typing import Any

import pushr


def pooled(records: list[dict[str, Any]], by: list[str]) -> list[dict[str, Any]]:
    """The sweep ``records`` added up per (plant, system, ``by`` fields, sim_mu)."""
    cells: dict[tuple[Any, ...], dict[str, Any]] = {}
    for r in records:
        sweep = r["sweep"]
        key = (sweep["plant"], r["system"], *(sweep[f] for f in by), sweep["sim_mu"])
        cell = cells.setdefault(
            key, {"n": 0, "n_successful": 0, "error_sum_m": 0.0, "error_n": 0, "failures": defaultdict(int)}
        )
        cell["n"] += r["n"]
        cell["n_successful"] += r["n_successful"]
        if r["block_error_mean_m"] is not None:
            cell["error_sum_m"] += r["block_error_mean_m"] * r["block_error_n"]
            cell["error_n"] += r["block_error_n"]
        for reason, count in r["failures"].items():
            cell["failures"][reason] += count
    out = []
    for key, cell in cells.items():
        plant, system, *rest = key
        out.append(
            {
                "plant": plant,
                "system": system,
                **dict(zip([*by, "sim_mu"], rest, strict=True)),
                "n": cell["n"],
                "n_successful": cell["n_successful"],
                "block_error_mean_m": cell["error_sum_m"] / cell["error_n"] if cell["error_n"] else None,
                "failures": dict(sorted(cell["failures"].items(), key=lambda kv: (-kv[1], kv[0]))),
            }
        )
    return out


def render(rows: list[dict[str, Any]], by: list[str]) -> str:
    """One markdown line per (plant, system, ``by``), a column per simulated μ: successes/n and the error (cm)."""
    mus = sorted({r["sim_mu"] for r in rows})
    lines: dict[tuple[Any, ...], dict[float, str]] = {}
    for r in rows:
        err = r["block_error_mean_m"]
        text = f"{r['n_successful']}/{r['n']}" + ("" if err is None else f" ({100 * err:.1f} cm)")
        lines.setdefault((r["plant"], r["system"], *(r[f] for f in by)), {})[r["sim_mu"]] = text
    head = ["plant", "system", *by, *(f"μ {m:g}" for m in mus)]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, cols in lines.items():
        out.append("| " + " | ".join([*map(str, key), *(cols.get(m, "") for m in mus)]) + " |")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--db", required=True, help="the results store")
    parser.add_argument("--config", default="robustness", help="the study's config (default robustness)")
    parser.add_argument("--by", default="", help="comma-separated swept fields kept apart (e.g. delay_steps)")
    parser.add_argument("--json", action="store_true", help="print the pooled rows as JSON")
    args = parser.parse_args()
    by = [f for f in args.by.split(",") if f]
    tables = pushr.experiment_tables(args.db, config=args.config, sweep=["plant", "delay_steps", "sim_mu"])
    rows = pooled(tables.records, by)
    print(json.dumps(rows, indent=2) if args.json else render(rows, by))


if __name__ == "__main__":
    main()
