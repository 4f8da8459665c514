"""Figures and tables from results stores: the three tables with the best value per column in bold, the ablation
overview (seaborn), and the lab trials' makespans and minimum distances.

The numbers are those of ``pushr experiment tables`` (:func:`experiments.tables.summarize`: success rate;
makespan and minimum distance, mean ± sample standard deviation over the successful trials).  "Best" per
scenario column, as in the paper: the highest success rate, the shortest mean makespan, the largest mean
minimum distance (ties all bold).
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from experiments.tables import SCENARIOS, SYSTEM_NAMES, SYSTEMS  # noqa: E402

TABLES = {  # key -> (title, value column, std column or None, digits, best = max or min)
    "success": ("Success rate", "success_rate", None, 2, max),
    "makespan": ("Makespan (s), mean ± std over successful trials", "makespan_mean_s", "makespan_std_s", 2, min),
    "min_distance": (
        "Minimum distance between robots (m), mean ± std over successful trials",
        "min_distance_mean_m",
        "min_distance_std_m",
        2,
        max,
    ),
}


def _ordered(records: list[dict[str, Any]]) -> tuple[list[str], list[str]]:
    systems = sorted({r["system"] for r in records}, key=lambda s: (SYSTEMS.index(s) if s in SYSTEMS else 99, s))
    scenarios = sorted(
        {r["scenario"] for r in records}, key=lambda s: (SCENARIOS.index(s) if s in SCENARIOS else 99, s)
    )
    return systems, scenarios


def best_cells(records: list[dict[str, Any]], key: str) -> set[tuple[str, str]]:
    """(system, scenario) cells holding the best value of their scenario column in table ``key`` (ties all)."""
    _, column, _, digits, best = TABLES[key]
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


def _cell(record: dict[str, Any] | None, key: str) -> str:
    _, column, std, digits, _ = TABLES[key]
    if record is None or record[column] is None:
        return "–"
    text = f"{record[column]:.{digits}f}"
    return text + (f" ± {record[std]:.{digits}f}" if std is not None else "")


def tables_markdown(records: list[dict[str, Any]]) -> str:
    """The three tables in Markdown, the best value of each scenario column in bold."""
    systems, scenarios = _ordered(records)
    index = {(r["system"], r["scenario"]): r for r in records}
    parts = []
    for key, (title, *_rest) in TABLES.items():
        best = best_cells(records, key)
        lines = [f"**{title}**", "", "| system | " + " | ".join(scenarios) + " |", "|" + "---|" * (len(scenarios) + 1)]
        for system in systems:
            cells = []
            for scenario in scenarios:
                text = _cell(index.get((system, scenario)), key)
                cells.append(f"**{text}**" if (system, scenario) in best else text)
            lines.append(f"| {SYSTEM_NAMES.get(system, system)} | " + " | ".join(cells) + " |")
        parts.append("\n".join(lines) + "\n")
    return "\n".join(parts)


def tables_latex(records: list[dict[str, Any]]) -> str:
    """The three tables as LaTeX (booktabs) tabulars, the best value of each scenario column in bold."""
    systems, scenarios = _ordered(records)
    index = {(r["system"], r["scenario"]): r for r in records}
    parts = []
    for key, (title, *_rest) in TABLES.items():
        best = best_cells(records, key)
        tex = [f"% {title}", r"\begin{tabular}{l" + "c" * len(scenarios) + "}", r"\toprule"]
        tex.append(" & ".join(["System", *scenarios]) + r" \\")
        tex.append(r"\midrule")
        for system in systems:
            cells = []
            for scenario in scenarios:
                text = _cell(index.get((system, scenario)), key).replace("±", r"$\pm$").replace("–", "--")
                cells.append(rf"\textbf{{{text}}}" if (system, scenario) in best else text)
            tex.append(" & ".join([SYSTEM_NAMES.get(system, system), *cells]) + r" \\")
        tex += [r"\bottomrule", r"\end{tabular}"]
        parts.append("\n".join(tex) + "\n")
    return "\n".join(parts)


def ablation_figure(records: list[dict[str, Any]]) -> Figure:
    """Success rate (heatmap, systems x scenarios) and makespan (bars with standard deviations) of the ablation."""
    systems, scenarios = _ordered(records)
    frame = pd.DataFrame(records)
    frame["System"] = frame["system"].map(lambda s: SYSTEM_NAMES.get(s, s))
    names = [SYSTEM_NAMES.get(s, s) for s in systems]
    fig, (left, right) = plt.subplots(
        1, 2, figsize=(13, 3.9), layout="constrained", gridspec_kw={"width_ratios": [1.0, 1.6]}
    )
    success = frame.pivot(index="System", columns="scenario", values="success_rate").reindex(
        index=names, columns=scenarios
    )
    sns.heatmap(success, ax=left, vmin=0.0, vmax=1.0, cmap="RdYlGn", annot=True, fmt=".2f", cbar=False)
    left.set_title("Success rate", fontsize=10)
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
    right.set_xlabel("")
    right.set_ylabel("makespan (s)")
    right.legend(fontsize=7, ncol=len(names), frameon=False, loc="upper left")
    return fig


def lab_figure(records: list[dict[str, Any]], plants: list[str] | None = None) -> Figure:
    """Makespan and minimum distance (mean ± std over successful trials) per scenario and system, from lab trials
    (``plants``: where they ran, for the title: ``lab``, ``fake-lab``)."""
    systems, scenarios = _ordered(records)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), layout="constrained")
    width = 0.8 / max(len(systems), 1)
    index = {(r["system"], r["scenario"]): r for r in records}
    panels = (
        ("makespan_mean_s", "makespan_std_s", "makespan (s)"),
        ("min_distance_mean_m", "min_distance_std_m", "minimum distance (m)"),
    )
    for ax, (mean, std, label) in zip(axes, panels, strict=True):
        for k, system in enumerate(systems):
            xs, ys, es = [], [], []
            for i, scenario in enumerate(scenarios):
                r = index.get((system, scenario))
                if r is not None and r[mean] is not None:
                    xs.append(i + (k - (len(systems) - 1) / 2) * width)
                    ys.append(r[mean])
                    es.append(r[std] or 0.0)
            ax.bar(xs, ys, width, yerr=es, capsize=3, label=SYSTEM_NAMES.get(system, system))
        ax.set_xticks(range(len(scenarios)), scenarios)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    trials = ", ".join(f"{r['scenario']} {r['trials']}" for r in records)
    where = ", ".join(plants) if plants else "lab"
    fig.suptitle(f"Lab trials ({where}; successful ones; trials per scenario: {trials})", fontsize=9)
    axes[0].legend(fontsize=7, frameon=False)
    return fig
