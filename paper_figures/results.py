"""Figures and tables from results stores: the three tables with the best value per column in bold, the ablation
overview (seaborn), and the lab trials' makespans and minimum distances.

The numbers are those of ``pushr experiment tables`` (:func:`experiments.tables.summarize`: success rate;
makespan and minimum distance, mean ± sample standard deviation over the successful trials), with n per cell.
The tables and the ablation figure take the records of one setting (plant and overrides; ``pushr figures``
refuses a database of several unless one is chosen), named in their captions; the lab figure draws one series
per system and setting.  "Best" per scenario column, as in the paper: the highest success rate, the shortest
mean makespan, the largest mean minimum distance (ties all bold).
"""

from __future__ import annotations

import math
from typing import Any

import pandas as pd
import seaborn as sns
from matplotlib.figure import Figure

from experiments.tables import (
    SCENARIOS,
    SYSTEM_NAMES,
    SYSTEMS,
    blocks,
    caption,
    latex_caption,
    row_labels,
)

TABLES = {  # key -> (title, value column, std column or None, digits, best = max or min, n column)
    "success": ("Success rate (n: trials)", "success_rate", None, 2, max, "n"),
    "makespan": (
        "Makespan (s), mean ± std over successful trials (n: successful trials)",
        "makespan_mean_s",
        "makespan_std_s",
        2,
        min,
        "n_successful",
    ),
    "min_distance": (
        "Minimum distance between robots (m), mean ± std over successful trials (n: successful trials)",
        "min_distance_mean_m",
        "min_distance_std_m",
        2,
        max,
        "n_successful",
    ),
}


def _ordered(records: list[dict[str, Any]]) -> tuple[list[str], list[str]]:
    systems = sorted({r["system"] for r in records}, key=lambda s: (SYSTEMS.index(s) if s in SYSTEMS else 99, s))
    scenarios = sorted(
        {r["scenario"] for r in records},
        key=lambda s: (SCENARIOS.index(s) if s in SCENARIOS else 99, _names(records).get(s, s), s),
    )
    return systems, scenarios


def _names(records: list[dict[str, Any]]) -> dict[str, str]:
    """Stored scenario -> its column's name (a scenario file's name, not its path)."""
    return {r["scenario"]: r.get("scenario_name", r["scenario"]) for r in records}


def best_cells(records: list[dict[str, Any]], key: str) -> set[tuple[str, str]]:
    """(system, scenario) cells holding the best value of their scenario column in table ``key`` (ties all)."""
    _, column, _, digits, best, _n = TABLES[key]
    out: set[tuple[str, str]] = set()
    for scenario in {r["scenario"] for r in records}:
        cells = [
            (r["system"], None if r[column] is None else round(r[column], digits))
            for r in records
            if r["scenario"] == scenario
        ]
        values = [v for _, v in cells if v is not None and not math.isnan(v)]
        if values:
            target = best(values)
            out |= {(system, scenario) for system, v in cells if v == target}
    return out


def _cell(record: dict[str, Any] | None, key: str) -> tuple[str, str]:
    """A cell's value (``–`` without one) and its `` n=K`` (empty without a record)."""
    _, column, std, digits, _, n = TABLES[key]
    if record is None:
        return "–", ""
    count = f" n={record[n]}" if n in record else ""
    if record[column] is None:
        return "–", count
    text = f"{record[column]:.{digits}f}"
    return text + (f" ± {record[std]:.{digits}f}" if std is not None else ""), count


def _caption(records: list[dict[str, Any]]) -> str | None:
    """What the trials ran with (from :func:`experiments.tables.summarize`'s records; None without)."""
    return caption(records) if records and "setting" in records[0] else None


def _layout(
    records: list[dict[str, Any]],
) -> tuple[list[str], list[str], dict[str, str], dict[tuple[str, str], dict[str, Any]], str | None]:
    """What both table formats lay out: the systems (rows) and scenarios (columns) in order, the columns' names,
    each cell's record by (system, scenario), and the setting's caption."""
    systems, scenarios = _ordered(records)
    return systems, scenarios, _names(records), {(r["system"], r["scenario"]): r for r in records}, _caption(records)


def tables_markdown(records: list[dict[str, Any]]) -> str:
    """The three tables (records of one setting) in Markdown, the best value of each scenario column in bold,
    n per cell, the setting in each caption."""
    systems, scenarios, names, index, about = _layout(records)
    parts = []
    for key, (title, *_rest) in TABLES.items():
        best = best_cells(records, key)
        head = [f"| system | {' | '.join(names[s] for s in scenarios)} |", "|" + "---|" * (len(scenarios) + 1)]
        lines = [f"**{title}**" + (f" — {about}" if about else ""), "", *head]
        for system in systems:
            cells = []
            for scenario in scenarios:
                text, count = _cell(index.get((system, scenario)), key)
                cells.append((f"**{text}**" if (system, scenario) in best else text) + count)
            lines.append(f"| {SYSTEM_NAMES.get(system, system)} | " + " | ".join(cells) + " |")
        parts.append("\n".join(lines) + "\n")
    return "\n".join(parts)


def tables_latex(records: list[dict[str, Any]]) -> str:
    """The three tables (records of one setting) as LaTeX (booktabs) tabulars, the best value of each scenario
    column in bold, n per cell, the setting in a line under each."""
    systems, scenarios, names, index, about = _layout(records)
    parts = []
    for key, (title, *_rest) in TABLES.items():
        best = best_cells(records, key)
        tex = [f"% {title}" + (f" — {about}" if about else ""), r"\begin{tabular}{l" + "c" * len(scenarios) + "}"]
        tex.append(r"\toprule")
        tex.append(" & ".join(["System", *(_tex(names[s]) for s in scenarios)]) + r" \\")
        tex.append(r"\midrule")
        for system in systems:
            cells = []
            for scenario in scenarios:
                text, count = (_tex(t) for t in _cell(index.get((system, scenario)), key))
                cells.append((rf"\textbf{{{text}}}" if (system, scenario) in best else text) + count)
            tex.append(" & ".join([SYSTEM_NAMES.get(system, system), *cells]) + r" \\")
        tex.append(r"\bottomrule")
        if about:
            tex.append(latex_caption(about, len(scenarios) + 1))
        tex.append(r"\end{tabular}")
        parts.append("\n".join(tex) + "\n")
    return "\n".join(parts)


def _tex(text: str) -> str:
    return text.replace("_", r"\_").replace("±", r"$\pm$").replace("–", "--")


def ablation_figure(records: list[dict[str, Any]]) -> Figure:
    """Success rate (heatmap, systems x scenarios) and makespan (bars with standard deviations) of the ablation."""
    systems, scenarios = _ordered(records)
    frame = pd.DataFrame(records)
    frame["System"] = frame["system"].map(lambda s: SYSTEM_NAMES.get(s, s))
    names = [SYSTEM_NAMES.get(s, s) for s in systems]
    fig = Figure(figsize=(13, 3.9), layout="constrained")
    left, right = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.0, 1.6]})
    success = frame.pivot(index="System", columns="scenario", values="success_rate").reindex(
        index=names, columns=scenarios
    )
    if "n" in frame:  # each cell: the rate over its n trials
        counts = frame.pivot(index="System", columns="scenario", values="n").reindex(index=names, columns=scenarios)
        annot = [
            [_rate_label(rate, n) for rate, n in zip(rates, ns, strict=True)]
            for rates, ns in zip(success.to_numpy(), counts.to_numpy(), strict=True)
        ]
    else:
        annot = [["" if pd.isna(v) else f"{v:.2f}" for v in rates] for rates in success.to_numpy()]
    sns.heatmap(success, ax=left, vmin=0.0, vmax=1.0, cmap="RdYlGn", annot=annot, fmt="", cbar=False)
    left.set_title("Success rate (n: trials)", fontsize=10)
    left.set_xticklabels([_names(records)[s] for s in scenarios])
    left.set_xlabel("")
    left.set_ylabel("")
    done = frame.dropna(subset=["makespan_mean_s"])
    shown = [n for n in names if n in set(done["System"])]
    sns.barplot(
        data=done,
        x="scenario",
        y="makespan_mean_s",
        hue="System",
        order=scenarios,
        hue_order=shown,
        ax=right,
        palette="deep",
    )
    # seaborn's own error bars need the raw trials; the records carry mean and std: draw them by hand, finding
    # each bar's scenario from its position (categories sit at 0, 1, ...; a system's container holds only the
    # scenarios it has a makespan for).
    for container, name in zip(right.containers, shown, strict=False):
        for bar in container:
            x = bar.get_x() + bar.get_width() / 2
            scenario = scenarios[int(round(x))]
            row = done[(done["System"] == name) & (done["scenario"] == scenario)]
            if len(row) and not math.isnan(bar.get_height()):
                right.errorbar(x, bar.get_height(), yerr=float(row["makespan_std_s"].iloc[0]), color="0.2", lw=0.8)
    right.set_title("Makespan over successful trials (mean ± std)", fontsize=10)
    right.set_xticks(range(len(scenarios)), [_names(records)[s] for s in scenarios])
    right.set_xlabel("")
    right.set_ylabel("makespan (s)")
    right.legend(fontsize=7, ncol=len(names), frameon=False, loc="upper left")
    about = _caption(records)
    if about:
        fig.suptitle(about, fontsize=9)
    return fig


def _rate_label(rate: float, n: float) -> str:
    return "" if pd.isna(rate) else f"{rate:.2f}\nn={int(n)}"


def lab_figure(records: list[dict[str, Any]], plants: list[str] | None = None) -> Figure:
    """Makespan and minimum distance (mean ± std over successful trials, n over each bar) per scenario and
    series, from lab trials: a series is a system's trials of one config hash, named by the system and, when the
    records hold several settings, by the setting (``plants``: where they ran, for the title: ``lab``,
    ``fake-lab``)."""
    _, scenarios = _ordered(records)
    names = _names(records)
    series = _series(records)
    fig = Figure(figsize=(9, 3.4), layout="constrained")
    axes = fig.subplots(1, 2)
    width = 0.8 / max(len(series), 1)
    index = {(r["system"], r.get("config_hash", ""), r["scenario"]): r for r in records}
    panels = (
        ("makespan_mean_s", "makespan_std_s", "makespan (s)"),
        ("min_distance_mean_m", "min_distance_std_m", "minimum distance (m)"),
    )
    for ax, (mean, std, label) in zip(axes, panels, strict=True):
        for k, (key, name) in enumerate(series.items()):
            xs, ys, es, ns = [], [], [], []
            for i, scenario in enumerate(scenarios):
                r = index.get((*key, scenario))
                if r is not None and r[mean] is not None:
                    xs.append(i + (k - (len(series) - 1) / 2) * width)
                    ys.append(r[mean])
                    es.append(r[std] or 0.0)
                    ns.append(f"n={r['n_successful']}" if "n_successful" in r else "")
            bars = ax.bar(xs, ys, width, yerr=es, capsize=3, label=name)
            ax.bar_label(bars, labels=ns, fontsize=6, padding=2)
        ax.set_xticks(range(len(scenarios)), [names[s] for s in scenarios])
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    where = ", ".join(plants) if plants else "lab"
    fig.suptitle(f"Lab trials ({where}; means over the successful ones, n: successful trials)", fontsize=9)
    axes[0].legend(fontsize=7, frameon=False)
    return fig


def _series(records: list[dict[str, Any]]) -> dict[tuple[str, str], str]:
    """(system, config hash) -> legend name, in the records' order: the system, the config hash's start where one
    system has several in a setting, the setting (its plant, or its description) where there are several."""
    if not records or "plant" not in records[0]:
        return {(r["system"], r.get("config_hash", "")): SYSTEM_NAMES.get(r["system"], r["system"]) for r in records}
    groups = blocks(records)
    out: dict[tuple[str, str], str] = {}
    for block in groups:
        where = block[0]["plant"] if not block[0]["changes"] else block[0]["setting"]
        for key, name in row_labels(block).items():
            out[key] = name + (f" ({where})" if len(groups) > 1 else "")
    return out
