"""The paper's three tables from the results store, with the paper's values beside ours (REFERENCE_NOTES.md §7).

Per (system, scenario), over the stored trials:

- success rate: successful / trials;
- makespan: mean and standard deviation over the *successful* trials (s);
- minimum distance between robots: mean and standard deviation over the successful trials (m);
- and, beyond the paper, the failed trials by failure reason (``failures``: reason -> count).

Standard deviations are the sample standard deviation (ddof = 1; 0 for a single trial). The paper reports all
three tables for every system; REFERENCE_NOTES.md keeps its success rates for every system and its makespans
and minimum distances for PuSHR, so those are the values shown beside ours.
"""

from __future__ import annotations

import json
import math
from typing import Any

import pandas as pd

from pushr.errors import FieldError

SCENARIOS = ("S2.a", "S2.b", "S3.a", "S3.b", "S3.c", "S4.a", "S4.b", "S4.c")
SYSTEMS = ("lc", "ta-lc", "gp", "gp-ca", "pushr")
SYSTEM_NAMES = {"lc": "LC", "ta-lc": "TA-LC", "gp": "GP", "gp-ca": "GP-CA", "pushr": "PuSHR"}
FORMATS = ("markdown", "latex", "csv")

PAPER_SUCCESS: dict[str, tuple[float, ...]] = {
    "lc": (0.99, 0, 0, 0, 0, 0, 0, 0),
    "ta-lc": (0.99, 0.99, 0.89, 0.99, 0, 0.98, 0, 0.73),
    "gp": (0.99, 0.98, 0.88, 1, 0, 0.99, 0, 0.14),
    "gp-ca": (1, 0.98, 0.82, 0.99, 0, 0.96, 0.20, 0.92),
    "pushr": (1, 0.99, 0.99, 1, 0.96, 0.99, 1, 0.98),
}
PAPER_MAKESPAN_PUSHR = (20.02, 13.02, 22.01, 20.61, 51.55, 23.36, 21.05, 18.03)
PAPER_MIN_DISTANCE_PUSHR = (0.67, 0.94, 0.42, 0.72, 0.73, 0.73, 0.39, 1.07)


def paper_value(table: dict[str, tuple[float, ...]] | tuple[float, ...], system: str, scenario: str) -> float | None:
    if scenario not in SCENARIOS:
        return None
    i = SCENARIOS.index(scenario)
    if isinstance(table, dict):
        return float(table[system][i]) if system in table else None
    return float(table[i]) if system == "pushr" else None


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One record per (system, scenario) with the JSON keys of ``pushr experiment tables --json``."""
    if not rows:
        return []
    df = pd.DataFrame(rows)
    out = []
    order_sys = {s: i for i, s in enumerate(SYSTEMS)}
    order_sc = {s: i for i, s in enumerate(SCENARIOS)}
    keys = sorted(
        {(r["system"], r["scenario"]) for r in rows},
        key=lambda k: (order_sys.get(k[0], 99), k[0], order_sc.get(k[1], 99), k[1]),
    )
    for system, scenario in keys:
        cell = df[(df["system"] == system) & (df["scenario"] == scenario)]
        ok = cell[cell["success"].astype(bool)]
        out.append(
            {
                "system": system,
                "scenario": scenario,
                "trials": int(len(cell)),
                "success_rate": float(len(ok) / len(cell)),
                "makespan_mean_s": _mean(ok["makespan_s"]),
                "makespan_std_s": _std(ok["makespan_s"]),
                "min_distance_mean_m": _mean(ok["min_distance_m"]),
                "min_distance_std_m": _std(ok["min_distance_m"]),
                "paper_success_rate": paper_value(PAPER_SUCCESS, system, scenario),
                "paper_makespan_s": paper_value(PAPER_MAKESPAN_PUSHR, system, scenario),
                "paper_min_distance_m": paper_value(PAPER_MIN_DISTANCE_PUSHR, system, scenario),
                "failures": _failures(cell),
            }
        )
    return out


def _failures(cell: pd.DataFrame) -> dict[str, int]:
    """Failed trials per failure reason, most frequent first (ties by name)."""
    reasons = cell.loc[~cell["success"].astype(bool), "failure_reason"].fillna("unknown")
    counts = reasons.value_counts()
    return {str(k): int(counts[k]) for k in sorted(counts.index, key=lambda k: (-counts[k], str(k)))}


def _mean(values: pd.Series) -> float | None:
    v = pd.to_numeric(values, errors="coerce").dropna()
    return float(v.mean()) if len(v) else None


def _std(values: pd.Series) -> float | None:
    v = pd.to_numeric(values, errors="coerce").dropna()
    if not len(v):
        return None
    return float(v.std(ddof=1)) if len(v) > 1 else 0.0


def _fmt(value: float | None, digits: int) -> str:
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def _mean_std(record: dict[str, Any], metric: str, unit: str) -> str:
    """``mean ± std`` of a metric (``–`` without successful trials), with the paper's value in parentheses."""
    mean, std, paper = (record[f"{metric}_mean{unit}"], record[f"{metric}_std{unit}"], record[f"paper_{metric}{unit}"])
    text = "–" if mean is None else f"{_fmt(mean, 2)} ± {_fmt(std, 2)}"
    return text + (f" ({paper:.2f})" if paper is not None else "")


def _cells(records: list[dict[str, Any]]) -> dict[str, pd.DataFrame]:
    """The three tables as DataFrames of formatted cells: rows systems, columns scenarios."""
    systems = list(dict.fromkeys(r["system"] for r in records))
    scenarios = sorted(
        {r["scenario"] for r in records}, key=lambda s: (SCENARIOS.index(s) if s in SCENARIOS else 99, s)
    )
    tables: dict[str, dict[str, dict[str, str]]] = {"success": {}, "makespan": {}, "min_distance": {}, "failures": {}}
    for r in records:
        name = SYSTEM_NAMES.get(r["system"], r["system"])
        paper_s = r["paper_success_rate"]
        tables["success"].setdefault(name, {})[r["scenario"]] = _fmt(r["success_rate"], 2) + (
            f" ({paper_s:.2f})" if paper_s is not None else ""
        )
        tables["makespan"].setdefault(name, {})[r["scenario"]] = _mean_std(r, "makespan", "_s")
        tables["min_distance"].setdefault(name, {})[r["scenario"]] = _mean_std(r, "min_distance", "_m")
        failures = r.get("failures") or {}
        tables["failures"].setdefault(name, {})[r["scenario"]] = ", ".join(f"{k} {n}" for k, n in failures.items())
    names = [SYSTEM_NAMES.get(s, s) for s in systems]
    return {
        k: pd.DataFrame.from_dict(v, orient="index")
        .reindex(index=names, columns=scenarios)
        .fillna("–")
        .replace("", "–")
        for k, v in tables.items()
    }


TITLES = {
    "success": "Success rate — ours (paper)",
    "makespan": "Makespan (s), mean ± std over successful trials — ours (paper, PuSHR)",
    "min_distance": "Minimum distance between robots (m), mean ± std over successful trials — ours (paper, PuSHR)",
    "failures": "Failed trials by reason — ours (not in the paper)",
}


def render(records: list[dict[str, Any]], fmt: str) -> str:
    """The three tables (and the failure reasons) as markdown, LaTeX (booktabs) or CSV (long format: one line per
    cell, ``failures`` as JSON)."""
    if fmt not in FORMATS:
        raise FieldError("--format", f"unknown format {fmt!r}; choose from {', '.join(FORMATS)}")
    if fmt == "csv":
        frame = pd.DataFrame(records)
        if "failures" in frame:
            frame["failures"] = frame["failures"].map(lambda f: json.dumps(f, separators=(",", ":")))
        return frame.to_csv(index=False)
    if not records:
        return "(no trials in the database)\n"
    parts = []
    for key, table in _cells(records).items():
        header = ["system", *table.columns]
        lines = [[str(i), *map(str, row)] for i, row in zip(table.index, table.to_numpy(), strict=True)]
        if fmt == "markdown":
            md = [f"**{TITLES[key]}**", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            md += ["| " + " | ".join(cells) + " |" for cells in lines]
            parts.append("\n".join(md) + "\n")
        else:  # hand-written: pandas' to_latex needs jinja2, not a dependency
            tex = [f"% {TITLES[key]}", r"\begin{tabular}{l" + "c" * len(table.columns) + "}", r"\toprule"]
            tex.append(" & ".join(_tex(h) for h in header) + r" \\")
            tex.append(r"\midrule")
            tex += [" & ".join(_tex(c) for c in cells) + r" \\" for cells in lines]
            tex += [r"\bottomrule", r"\end{tabular}"]
            parts.append("\n".join(tex) + "\n")
    return "\n".join(parts)


def _tex(text: str) -> str:
    return text.replace("_", r"\_").replace("±", r"$\pm$").replace("–", "--")


__all__ = ["FORMATS", "PAPER_SUCCESS", "render", "summarize"]
