"""The paper's three tables from the results store, with the paper's values beside ours.

Per cell -- (setting, config hash, system, scenario): trials of different plants, overrides or config hashes
are never pooled (:mod:`experiments.settings`) -- over the stored trials:

- success rate: successful / trials;
- makespan: mean and standard deviation over the *successful* trials (s);
- minimum distance between robots: mean and standard deviation over the successful trials (m);
- and, beyond the paper, the failed trials by failure reason (``failures``: reason -> count) and the
  supervisor's repairs (the store's ``repairs`` column; every record counts, one that found no plan too):
  ``repairs_mean`` (repairs per trial, over every trial), ``repaired_trials`` (trials with at least one) and
  ``repair_causes`` (cause -> repairs).  The repairs table (markdown, LaTeX) and the repair columns (CSV) appear
  only where some trial was repaired: the tables of trials without repairs are as they were before recovery.

Standard deviations are the sample standard deviation (ddof = 1; 0 for a single trial); every cell gives its n
(trials for the success rate, successful trials for the means).  The paper's values (its success rates for every
system, its makespans and minimum distances for PuSHR) are shown only beside cells of the paper's settings (the
built-in ``ablation`` config's config hash) and the paper's scenarios; ``pushr-nmpc`` is not in the paper: its
cells have no paper value, even there.  A scenario file's column is the
scenario's name, not the file's path.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path
from typing import Any

import pandas as pd

from experiments.settings import Setting, paper_config_hash, setting_of
from pushr.models.scenario_io import builtin_names, load_scenario
from pushr.util.errors import FieldError

SCENARIOS = ("S2.a", "S2.b", "S3.a", "S3.b", "S3.c", "S4.a", "S4.b", "S4.c")
SYSTEMS = ("lc", "ta-lc", "gp", "gp-ca", "pushr", "pushr-nmpc")  # the paper's five, then ours (no paper values)
SYSTEM_NAMES = {
    "lc": "LC",
    "ta-lc": "TA-LC",
    "gp": "GP",
    "gp-ca": "GP-CA",
    "pushr": "PuSHR",
    "pushr-nmpc": "PuSHR-NMPC",
}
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


@lru_cache(maxsize=256)
def scenario_name(source: str) -> str:
    """The name a stored scenario is shown by: a built-in's name as stored; a scenario file's ``name`` (read from
    the file when it is still where the trials ran it from, else the file's name without its extension)."""
    if source in builtin_names():
        return source
    path = Path(source)
    if path.is_file():
        with contextlib.suppress(FieldError):  # no longer a valid scenario: fall back to the file name
            return load_scenario(path).name
    return path.stem if len(path.parts) > 1 or path.suffix.lower() in (".yaml", ".yml", ".json") else source


def _scenario_names(sources: set[str]) -> dict[str, str]:
    """Display names of the stored scenarios; two files of the same name are shown by their paths instead."""
    names = {s: scenario_name(s) for s in sources}
    taken: dict[str, int] = {}
    for name in names.values():
        taken[name] = taken.get(name, 0) + 1
    return {s: (name if taken[name] == 1 else s) for s, name in names.items()}


def summarize(rows: list[dict[str, Any]], cases: Mapping[str, str] | None = None) -> list[dict[str, Any]]:
    """One record per cell -- (setting, config hash, system, scenario) -- with the JSON keys of
    ``pushr experiment tables --json``.  Trials of different settings or config hashes are never pooled
    (:mod:`experiments.settings`); the paper's values are given only for cells of the paper's settings.
    ``cases`` (config hash -> case name, a config's :attr:`~experiments.config.TrialSpec.case`): records of those
    hashes carry ``case`` (else ``""``) and their tables' captions name it.

    Records come block by block: the paper's settings first, then the others by description; within a block by
    the paper's system and scenario order."""
    if not rows:
        return []
    cells: dict[tuple[Setting, str, str, str], list[dict[str, Any]]] = {}
    for r in rows:
        cells.setdefault((setting_of(r), str(r["config_hash"]), r["system"], r["scenario"]), []).append(r)
    names = _scenario_names({str(r["scenario"]) for r in rows})
    paper_hash = paper_config_hash()
    order_sys = {s: i for i, s in enumerate(SYSTEMS)}
    order_sc = {s: i for i, s in enumerate(SCENARIOS)}

    papers = {k[0] for k in cells if k[1] == paper_hash}  # settings with trials of the paper's config hash

    def order(key: tuple[Setting, str, str, str]) -> tuple[Any, ...]:
        setting, config_hash, system, scenario = key
        return (
            setting not in papers,
            setting.describe(),
            setting,
            order_sys.get(system, 99),
            system,
            config_hash,
            order_sc.get(scenario, 99),
            names[scenario],
            scenario,
        )

    out = []
    for key in sorted(cells, key=order):
        setting, config_hash, system, scenario = key
        cell = pd.DataFrame(cells[key])
        ok = cell[cell["success"].astype(bool)]
        paper = config_hash == paper_hash
        paper_values = {  # only beside the paper's settings
            name: paper_value(table, system, scenario) if paper else None
            for name, table in (
                ("success", PAPER_SUCCESS),
                ("makespan", PAPER_MAKESPAN_PUSHR),
                ("min_distance", PAPER_MIN_DISTANCE_PUSHR),
            )
        }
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
                "paper_success_rate": paper_values["success"],
                "paper_makespan_s": paper_values["makespan"],
                "paper_min_distance_m": paper_values["min_distance"],
                "failures": _failures(cell),
                **_repairs(cells[key]),
                "n": int(len(cell)),
                "n_successful": int(len(ok)),
                "scenario_name": names[scenario],
                "config_hash": config_hash,
                "plant": setting.plant,
                "overrides": cells[key][0].get("overrides") or {},
                "setting": setting.describe(),
                "changes": setting.changes(),
                "paper_settings": paper,
                "case": (cases or {}).get(config_hash, ""),
            }
        )
    return out


def _repairs(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """A cell's repair figures (module docstring) from its rows' ``repairs`` lists (absent: none)."""
    counts = [len(r.get("repairs") or []) for r in rows]
    causes: dict[str, int] = {}
    for r in rows:
        for rep in r.get("repairs") or []:
            causes[str(rep["cause"])] = causes.get(str(rep["cause"]), 0) + 1
    return {
        "repairs_mean": float(sum(counts) / len(counts)),
        "repaired_trials": sum(1 for c in counts if c),
        "repair_causes": {k: causes[k] for k in sorted(causes, key=lambda k: (-causes[k], k))},
    }


REPAIR_KEYS = ("repairs_mean", "repaired_trials", "repair_causes")


def _any_repairs(records: list[dict[str, Any]]) -> bool:
    return any(r.get("repaired_trials") for r in records)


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
    """``mean ± std`` of a metric (``–`` without successful trials), the paper's value in parentheses, then n."""
    mean, std, paper = (record[f"{metric}_mean{unit}"], record[f"{metric}_std{unit}"], record[f"paper_{metric}{unit}"])
    text = "–" if mean is None else f"{_fmt(mean, 2)} ± {_fmt(std, 2)}"
    return text + (f" ({paper:.2f})" if paper is not None else "") + f" n={record['n_successful']}"


def blocks(records: list[dict[str, Any]]) -> list[list[dict[str, Any]]]:
    """The records of each setting, in the records' order (:func:`summarize`)."""
    out: dict[Setting, list[dict[str, Any]]] = {}
    for r in records:
        out.setdefault(setting_of(r), []).append(r)
    return list(out.values())


def row_labels(block: list[dict[str, Any]]) -> dict[tuple[str, str], str]:
    """(system, config hash) -> the row's name: the system's, with the hash's start where one system has trials
    of several config hashes in one setting (lab trials with different controller options)."""
    hashes: dict[str, set[str]] = {}
    for r in block:
        hashes.setdefault(r["system"], set()).add(r["config_hash"])
    return {
        (r["system"], r["config_hash"]): SYSTEM_NAMES.get(r["system"], r["system"])
        + (f" [{r['config_hash'][:8]}]" if len(hashes[r["system"]]) > 1 else "")
        for r in block
    }


def caption(block: list[dict[str, Any]]) -> str:
    """What a block's trials ran with: the setting and the config hash(es)."""
    hashes = sorted({r["config_hash"] for r in block})
    paper = " (the paper's settings)" if all(r["paper_settings"] for r in block) else ""
    names = sorted({r.get("case", "") for r in block} - {""})
    case = f"case {', '.join(names)}: " if names else ""
    return f"{case}{block[0]['setting']}{paper}; config {', '.join(hashes)}"


def _cells(block: list[dict[str, Any]]) -> dict[str, pd.DataFrame]:
    """The tables of one setting as DataFrames of formatted cells: rows systems, columns scenarios (by name)."""
    labels = row_labels(block)
    scenarios = list(dict.fromkeys(r["scenario_name"] for r in sorted(block, key=_scenario_order)))
    tables: dict[str, dict[str, dict[str, str]]] = {"success": {}, "makespan": {}, "min_distance": {}, "failures": {}}
    repaired = _any_repairs(block)  # the repairs table only where some trial was repaired
    if repaired:
        tables["repairs"] = {}
    for r in block:
        name, column = labels[(r["system"], r["config_hash"])], r["scenario_name"]
        paper_s = r["paper_success_rate"]
        tables["success"].setdefault(name, {})[column] = (
            _fmt(r["success_rate"], 2) + (f" ({paper_s:.2f})" if paper_s is not None else "") + f" n={r['n']}"
        )
        tables["makespan"].setdefault(name, {})[column] = _mean_std(r, "makespan", "_s")
        tables["min_distance"].setdefault(name, {})[column] = _mean_std(r, "min_distance", "_m")
        failures = r.get("failures") or {}
        tables["failures"].setdefault(name, {})[column] = ", ".join(f"{k} {n}" for k, n in failures.items())
        if repaired:
            tables["repairs"].setdefault(name, {})[column] = (
                f"{_fmt(r['repairs_mean'], 2)} ({r['repaired_trials']}/{r['n']})"
            )
    names = list(dict.fromkeys(labels.values()))
    return {
        k: pd.DataFrame.from_dict(v, orient="index")
        .reindex(index=names, columns=scenarios)
        .fillna("–")
        .replace("", "–")
        for k, v in tables.items()
    }


def _scenario_order(record: dict[str, Any]) -> tuple[int, str]:
    s = record["scenario"]
    return (SCENARIOS.index(s) if s in SCENARIOS else 99, record["scenario_name"])


TITLES = {
    "success": "Success rate (n: trials)",
    "makespan": "Makespan (s), mean ± std over successful trials (n: successful trials)",
    "min_distance": "Minimum distance between robots (m), mean ± std over successful trials (n: successful trials)",
    "failures": "Failed trials by reason",
    "repairs": "Repairs per trial, mean over every trial (trials with a repair / trials)",
}
PAPER_NOTE = {
    "success": "ours (paper)",
    "makespan": "ours (paper, PuSHR)",
    "min_distance": "ours (paper, PuSHR)",
    "failures": "ours (not in the paper)",
    "repairs": "ours (not in the paper)",
}
NOT_PAPER_NOTE = "ours (not the paper's settings: no paper values)"
JSON_COLUMNS = ("failures", "overrides", "changes", "repair_causes")


def title(key: str, block: list[dict[str, Any]]) -> str:
    """A table's caption: what it shows, whose values, and the setting its trials ran with."""
    paper = all(r["paper_settings"] for r in block)
    note = PAPER_NOTE[key] if paper or key in ("failures", "repairs") else NOT_PAPER_NOTE
    return f"{TITLES[key]} — {note} — {caption(block)}"


def render(records: list[dict[str, Any]], fmt: str) -> str:
    """The three tables (and the failure reasons) of each setting as markdown, LaTeX (booktabs) or CSV (long
    format: one line per cell, ``failures``, ``overrides``, ``changes`` and ``repair_causes`` as JSON; the repair
    columns only when some trial was repaired)."""
    if fmt not in FORMATS:
        raise FieldError("--format", f"unknown format {fmt!r}; choose from {', '.join(FORMATS)}")
    if fmt == "csv":
        frame = pd.DataFrame(records)
        if not _any_repairs(records):  # as before recovery: no repair columns
            frame = frame.drop(columns=[c for c in REPAIR_KEYS if c in frame])
        for column in JSON_COLUMNS:
            if column in frame:
                frame[column] = frame[column].map(lambda f: json.dumps(f, separators=(",", ":"), sort_keys=True))
        return frame.to_csv(index=False)
    if not records:
        return "(no trials in the database)\n"
    parts = []
    groups = blocks(records)
    if len(groups) > 1:
        note = (
            f"The trials are of {len(groups)} settings, never averaged together: one block of tables per setting "
            "(choose one with --where FIELD=VALUE or --config-hash HASH)."
        )
        parts.append(note + "\n" if fmt == "markdown" else f"% {note}\n")
    for k, block in enumerate(groups, start=1):
        if len(groups) > 1 and fmt == "markdown":
            parts.append(f"### Setting {k} of {len(groups)}: {caption(block)}\n")
        for key, table in _cells(block).items():
            header = ["system", *table.columns]
            lines = [[str(i), *map(str, row)] for i, row in zip(table.index, table.to_numpy(), strict=True)]
            if fmt == "markdown":
                md = [f"**{title(key, block)}**", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
                md += ["| " + " | ".join(cells) + " |" for cells in lines]
                parts.append("\n".join(md) + "\n")
            else:  # hand-written: pandas' to_latex needs jinja2, not a dependency
                tex = [f"% {title(key, block)}", r"\begin{tabular}{l" + "c" * len(table.columns) + "}", r"\toprule"]
                tex.append(" & ".join(_tex(h) for h in header) + r" \\")
                tex.append(r"\midrule")
                tex += [" & ".join(_tex(c) for c in cells) + r" \\" for cells in lines]
                tex += [r"\bottomrule", latex_caption(caption(block), len(header)), r"\end{tabular}"]
                parts.append("\n".join(tex) + "\n")
    return "\n".join(parts)


def latex_caption(text: str, columns: int) -> str:
    """A line under a tabular saying what its trials ran with (visible in the typeset table)."""
    return rf"\multicolumn{{{columns}}}{{l}}{{\footnotesize {_tex(text)}}} \\"


def _tex(text: str) -> str:
    return text.replace("_", r"\_").replace("±", r"$\pm$").replace("–", "--")


__all__ = [
    "FORMATS",
    "PAPER_SUCCESS",
    "blocks",
    "caption",
    "latex_caption",
    "render",
    "row_labels",
    "scenario_name",
    "summarize",
    "title",
]
