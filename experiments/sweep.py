"""A study's table over the settings it sweeps (``pushr experiment tables --sweep``): one row per cell.

A cell is, as in :mod:`experiments.tables`, (setting, config hash, system, scenario): trials of different settings
are never pooled.  Its row names the values of the *swept fields* (:data:`experiments.settings.FIELDS`, e.g.
``plant``, ``delay_steps``, ``sim_mu``; every field in which the trials' settings differ is one, so no two rows
look alike) and gives, over the cell's trials:

- ``n``: trials; ``success_rate`` = successful / n, with its Wilson score interval at 95 %
  (``success_low``, ``success_high``; :func:`wilson`);
- ``block_error_mean_m``: the mean over the trials of each trial's *block error* -- the mean over its blocks of
  the final distance of the block's centre to its goal (m; the store's ``block_errors_m``: every trial has one,
  a failed one too, from where its blocks ended) -- and ``block_error_se_m``, its standard error (sample
  standard deviation / sqrt(n); 0 for one trial); ``block_error_n``: the trials it is over (those with blocks);
- ``failures``: the failed trials per failure reason.

Rows are ordered by the swept fields but the last, then scenario and system (the paper's order), then the last
field: the last one varies fastest, so each (scenario, system) reads as a series over it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

from experiments.settings import FIELDS, Setting, differing_fields, format_value, setting_of
from experiments.tables import FORMATS, SCENARIOS, SYSTEM_NAMES, SYSTEMS, latex_caption, scenario_name
from pushr.util.errors import FieldError

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile: two-sided 95 % intervals


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a success rate (``successes`` of ``n`` trials), at ``z`` (default 95 %)."""
    if n <= 0:
        raise ValueError(f"an interval needs at least one trial, got n = {n}")
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # The interval holds p; at p = 0 (p = 1) its end is 0 (1) exactly, which rounding misses (centre - half was
    # 1.4e-17 at 0 of 14), and a figure's error bar below the point would be negative.
    return min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half))


def block_error_m(row: Mapping[str, Any]) -> float | None:
    """A trial's block error: the mean of its blocks' final distances to their goals (m); None without blocks."""
    errors = [float(v) for v in (row.get("block_errors_m") or {}).values() if v is not None]
    return sum(errors) / len(errors) if errors else None


def sweep_fields(rows: Sequence[Mapping[str, Any]], first: Sequence[str] = ()) -> list[str]:
    """The swept fields of ``rows``: ``first`` (checked names of :data:`~experiments.settings.FIELDS`, in that
    order), then every other field in which the rows' settings differ (in the order of ``FIELDS``)."""
    for name in first:
        if name not in FIELDS:
            raise FieldError("--sweep", f"unknown field {name!r}; choose from {', '.join(FIELDS)}")
    differ = differing_fields({setting_of(r) for r in rows})
    return list(dict.fromkeys([*first, *(f for f in FIELDS if f in differ)]))


def _rank(value: Any) -> tuple[int, Any]:
    """Sort key of a field's value: the default first, then numbers by value, then text."""
    if value is None:
        return (0, 0.0)
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (1, float(value))
    return (2, str(value))


def sweep(
    rows: Sequence[Mapping[str, Any]], fields: Sequence[str] | None = None, cases: Mapping[str, str] | None = None
) -> list[dict[str, Any]]:
    """One record per cell (module docstring); ``fields``: the swept fields shown first (default: those that
    differ); ``cases``: config hash -> case name (``case`` in the records, else ``""``)."""
    names = sweep_fields(rows, fields or ())
    cells: dict[tuple[Setting, str, str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        cells.setdefault((setting_of(r), str(r["config_hash"]), str(r["system"]), str(r["scenario"])), []).append(r)
    out = []
    for (setting, config_hash, system, scenario), trials in cells.items():
        values = setting.fields()
        n = len(trials)
        ok = sum(1 for r in trials if r["success"])
        low, high = wilson(ok, n)
        errors = [e for e in (block_error_m(r) for r in trials) if e is not None]
        failures: dict[str, int] = {}
        for r in trials:
            if not r["success"]:
                reason = str(r.get("failure_reason") or "unknown")
                failures[reason] = failures.get(reason, 0) + 1
        out.append(
            {
                "system": system,
                "scenario": scenario,
                "scenario_name": scenario_name(scenario),
                "sweep": {name: values[name] for name in names},
                "n": n,
                "n_successful": ok,
                "success_rate": ok / n,
                "success_low": low,
                "success_high": high,
                "block_error_mean_m": sum(errors) / len(errors) if errors else None,
                "block_error_se_m": _standard_error(errors),
                "block_error_n": len(errors),
                "failures": dict(sorted(failures.items(), key=lambda kv: (-kv[1], kv[0]))),
                "config_hash": config_hash,
                "plant": setting.plant,
                "overrides": dict(trials[0].get("overrides") or {}),
                "setting": setting.describe(),
                "case": (cases or {}).get(config_hash, ""),
            }
        )
    order_sys = {s: i for i, s in enumerate(SYSTEMS)}
    order_sc = {s: i for i, s in enumerate(SCENARIOS)}

    def key(r: dict[str, Any]) -> tuple[Any, ...]:
        values = [_rank(r["sweep"][f]) for f in names]
        head, last = values[:-1], values[-1:]
        system, scenario = r["system"], r["scenario"]
        return (*head, order_sc.get(scenario, 99), r["scenario_name"], order_sys.get(system, 99), system, *last)

    return sorted(out, key=key)


def _standard_error(values: Sequence[float]) -> float | None:
    if not values:
        return None
    if len(values) == 1:
        return 0.0
    mean = sum(values) / len(values)
    var = sum((v - mean) ** 2 for v in values) / (len(values) - 1)
    return math.sqrt(var / len(values))


def fixed(records: Sequence[Mapping[str, Any]]) -> str:
    """What every record's trials share beyond the swept fields: the overrides that differ from the defaults."""
    if not records:
        return ""
    swept = set(records[0]["sweep"])
    changes = setting_of(records[0]).changes()
    kept = {k: v for k, v in changes.items() if k not in swept}
    plant = "" if "plant" in swept else f"{records[0]['plant']} plant, "
    what = ", ".join(f"{k}={format_value(v)}" for k, v in kept.items()) or "none"
    return f"{plant}other overrides: {what}; config {', '.join(sorted({r['config_hash'] for r in records}))}"


HEADER = ("scenario", "system", "n", "success", "95 % interval", "block error (m)", "failures")
TITLE = (
    "Sweep: success rate with its Wilson 95 % interval; block error (the mean over a trial's blocks of the final "
    "distance to the goal), mean ± standard error over every trial, m"
)


def _cells(r: Mapping[str, Any]) -> list[str]:
    error = r["block_error_mean_m"]
    return [
        *(format_value(r["sweep"][f]) for f in r["sweep"]),
        str(r["scenario_name"]),
        SYSTEM_NAMES.get(r["system"], r["system"]),
        str(r["n"]),
        f"{r['success_rate']:.2f}",
        f"[{r['success_low']:.2f}, {r['success_high']:.2f}]",
        "–" if error is None else f"{error:.3f} ± {r['block_error_se_m']:.3f}",
        ", ".join(f"{k} {v}" for k, v in r["failures"].items()) or "–",
    ]


def render_sweep(records: Sequence[Mapping[str, Any]], fmt: str) -> str:
    """The sweep table as markdown, LaTeX (booktabs) or CSV (one line per record, the swept fields as columns,
    ``failures`` and ``overrides`` as JSON)."""
    if fmt not in FORMATS:
        raise FieldError("--format", f"unknown format {fmt!r}; choose from {', '.join(FORMATS)}")
    if not records:
        return "(no trials in the database)\n"
    fields = list(records[0]["sweep"])
    if fmt == "csv":
        import csv
        import io

        buffer = io.StringIO()
        flat = [{**{f: r["sweep"][f] for f in fields}, **{k: v for k, v in r.items() if k != "sweep"}} for r in records]
        writer = csv.DictWriter(buffer, fieldnames=list(flat[0]), lineterminator="\n")
        writer.writeheader()
        for r in flat:
            writer.writerow({k: _csv_value(v) for k, v in r.items()})
        return buffer.getvalue()
    header = [*fields, *HEADER]
    lines = [_cells(r) for r in records]
    about = fixed(records)
    if fmt == "markdown":
        md = [f"**{TITLE} — {about}**", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        md += ["| " + " | ".join(cells) + " |" for cells in lines]
        return "\n".join(md) + "\n"
    tex = [f"% {TITLE}", r"\begin{tabular}{" + "l" * (len(fields) + 2) + "c" * (len(HEADER) - 2) + "}", r"\toprule"]
    tex.append(" & ".join(_tex(h) for h in header) + r" \\")
    tex.append(r"\midrule")
    tex += [" & ".join(_tex(c) for c in cells) + r" \\" for cells in lines]
    tex += [r"\bottomrule", latex_caption(about, len(header)), r"\end{tabular}"]
    return "\n".join(tex) + "\n"


def _csv_value(value: Any) -> Any:
    if isinstance(value, dict):
        return json.dumps(value, separators=(",", ":"), sort_keys=True)
    return "" if value is None else value


def _tex(text: str) -> str:
    return text.replace("_", r"\_").replace("±", r"$\pm$").replace("–", "--").replace("%", r"\%")


__all__ = ["Z95", "block_error_m", "fixed", "render_sweep", "sweep", "sweep_fields", "wilson"]
