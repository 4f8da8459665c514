"""The eight evaluation scenarios in one row, drawn as in the paper (cars at their starts, blocks, goals)."""

from __future__ import annotations

from collections.abc import Sequence

from matplotlib.figure import Figure

from pushr.models.scenario_io import load_scenario
from pushr.viz.scene import draw_scenario

PAPER_SCENARIOS = ("S2.a", "S2.b", "S3.a", "S3.b", "S3.c", "S4.a", "S4.b", "S4.c")


def scenarios_figure(names: Sequence[str] = PAPER_SCENARIOS) -> Figure:
    """One panel per scenario (built-in names or files), left to right: the arena dashed, the bounds solid,
    cars as footprints at their starts, blocks as squares and their goals as circles of the same colour."""
    scenarios = [load_scenario(name) for name in names]
    fig = Figure(figsize=(1.75 * len(scenarios), 2.9), layout="constrained")
    axes = fig.subplots(1, len(scenarios))
    for ax, scenario in zip(list(getattr(axes, "flat", [axes])), scenarios, strict=True):
        draw_scenario(ax, scenario, labels=False)
        ax.set_title(f"{scenario.name}\n{len(scenario.robots)} robots, {len(scenario.blocks)} blocks", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    return fig
