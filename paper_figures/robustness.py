"""The robustness study's figures: success rate and block error against the simulated friction, per system.

Drawn from the records of :func:`experiments.sweep.sweep` (one per cell: system, scenario and the swept fields'
values), whose trials may differ only in ``plant``, ``delay_steps`` and ``sim_mu`` (``experiments/configs/
robustness.yaml``'s grid).  One figure per (plant, actuation delay); in each, one column per scenario and two
rows:

- success rate against the simulated bumper-block friction mu, with its Wilson 95 % interval;
- block error (the mean over a trial's blocks of the final distance to the goal, m) against it, mean over every
  trial with ±1.96 standard errors (a normal 95 % interval); the success tolerance (0.1 m) dotted.

One colour per system (points of one mu set slightly apart so that the intervals do not hide each other); the mu
the planner and controllers assume (the trials' ``planner_mu``) is the dashed vertical line, and the top axis
gives the mismatch, simulated - assumed mu.  n (trials per point) is in the title where every point has the
same, else beside each point.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

from matplotlib.figure import Figure

from experiments.settings import format_value, setting_of
from experiments.sweep import Z95, fixed
from experiments.tables import SCENARIOS, SYSTEM_NAMES, SYSTEMS
from pushr.metrics.trial import GOAL_TOLERANCE
from pushr.trial.run import SIM_DEFAULT_MU
from pushr.util.errors import FieldError

AXES = ("plant", "delay_steps", "sim_mu")  # what the study's trials may differ in
PERIOD_MS = 20.0  # one control period at the trials' 50 Hz


def simulated_mu(record: Mapping[str, Any]) -> float:
    """The simulator's bumper-block friction of a record's trials: ``sim_mu``, else the plant's default."""
    mu = (record.get("overrides") or {}).get("sim_mu")
    return float(mu) if mu is not None else SIM_DEFAULT_MU[str(record["plant"])]


def assumed_mu(records: Sequence[Mapping[str, Any]]) -> float | None:
    """The friction the planner (and so the controllers) assumed: the trials' ``planner_mu`` (None: the paper's
    fixed pushing limit, no mu)."""
    values = {setting_of(r).fields()["planner_mu"] for r in records}
    return None if len(values) != 1 else next(iter(values))


def groups(records: Sequence[Mapping[str, Any]], option: str = "--config") -> dict[tuple[str, int], list[Any]]:
    """The records of each (plant, delay steps), in that order; trials that differ in anything else are a
    one-line error on ``option`` naming the field."""
    if not records:
        raise FieldError(option, "no trials to draw")
    extra = [f for f in records[0]["sweep"] if f not in AXES]
    if extra:
        values = sorted({format_value(r["sweep"][extra[0]]) for r in records})
        raise FieldError(
            option,
            f"the robustness figure draws trials that differ only in {', '.join(AXES)}; these differ in "
            f"{', '.join(extra)} too ({extra[0]}: {', '.join(values)}): choose with --where {extra[0]}=VALUE",
        )
    out: dict[tuple[str, int], list[Any]] = {}
    for r in records:
        delay = int(setting_of(r).fields()["delay_steps"])
        out.setdefault((str(r["plant"]), delay), []).append(r)
    return {k: out[k] for k in sorted(out)}


def file_stem(plant: str, delay: int) -> str:
    """A figure's file name (without extension): ``robustness_kinematic_delay1``."""
    return f"robustness_{plant}_delay{delay}"


def robustness_figure(records: Sequence[Mapping[str, Any]], plant: str, delay: int) -> Figure:
    """The figure of one (plant, delay): see the module docstring; ``records`` those of :func:`groups`."""
    systems = sorted({r["system"] for r in records}, key=lambda s: (SYSTEMS.index(s) if s in SYSTEMS else 99, s))
    scenarios = sorted(
        {r["scenario"] for r in records}, key=lambda s: (SCENARIOS.index(s) if s in SCENARIOS else 99, s)
    )
    names = {r["scenario"]: r["scenario_name"] for r in records}
    counts = {r["n"] for r in records}
    mus = sorted({simulated_mu(r) for r in records})
    spread = max(mus) - min(mus) if len(mus) > 1 else 0.2
    step = 0.012 * spread  # how far apart one mu's systems are drawn
    pad = 0.08 * spread
    assumed = assumed_mu(records)
    colours = {s: f"C{i}" for i, s in enumerate(systems)}
    fig = Figure(figsize=(3.6 * len(scenarios) + 0.6, 6.0), layout="constrained")
    axes = fig.subplots(2, len(scenarios), squeeze=False, sharex=True)
    for j, scenario in enumerate(scenarios):
        top, bottom = axes[0, j], axes[1, j]
        for k, system in enumerate(systems):
            cells = sorted(
                (r for r in records if r["scenario"] == scenario and r["system"] == system), key=simulated_mu
            )
            if not cells:
                continue
            xs = [simulated_mu(r) + (k - (len(systems) - 1) / 2) * step for r in cells]
            rates = [r["success_rate"] for r in cells]
            low = [r["success_rate"] - r["success_low"] for r in cells]
            high = [r["success_high"] - r["success_rate"] for r in cells]
            label = SYSTEM_NAMES.get(system, system)
            top.errorbar(xs, rates, yerr=[low, high], color=colours[system], marker="o", ms=4, capsize=2, label=label)
            shown = [(x, r) for x, r in zip(xs, cells, strict=True) if r["block_error_mean_m"] is not None]
            bottom.errorbar(
                [x for x, _ in shown],
                [r["block_error_mean_m"] for _, r in shown],
                yerr=[Z95 * r["block_error_se_m"] for _, r in shown],
                color=colours[system],
                marker="o",
                ms=4,
                capsize=2,
                label=label,
            )
            if len(counts) > 1:  # n differs between points: each says its own
                for x, r in zip(xs, cells, strict=True):
                    where = (x, r["success_rate"])
                    top.annotate(f"{r['n']}", where, fontsize=6, xytext=(2, 3), textcoords="offset points")
        top.set_title(names[scenario], fontsize=10)
        top.set_ylim(-0.05, 1.05)
        bottom.axhline(GOAL_TOLERANCE, color="0.5", ls=":", lw=1.0)
        bottom.set_ylim(bottom=0.0)
        bottom.set_xlabel("simulated μ")
        bottom.set_xticks(mus, [f"{m:g}" for m in mus])
        bottom.set_xlim(min(mus) - pad, max(mus) + pad)
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
            if assumed is not None:
                ax.axvline(assumed, color="0.3", ls="--", lw=1.0)
        if assumed is not None:
            a = float(assumed)
            mismatch = top.secondary_xaxis("top", functions=(lambda x, a=a: x - a, lambda x, a=a: x + a))
            mismatch.set_xlabel("simulated − assumed μ", fontsize=8)
            mismatch.tick_params(labelsize=7)
    axes[0, 0].set_ylabel("success rate")
    axes[1, 0].set_ylabel("block error (m)")
    legend: dict[str, Any] = {}  # label -> handle, over every panel (a system may miss a scenario)
    for ax in axes[0]:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(label, handle)
    fig.legend(
        list(legend.values()), list(legend), loc="outside lower center", ncol=len(legend), fontsize=8, frameon=False
    )
    n = next(iter(counts))
    n_text = f"n = {n} trial{'s' if n != 1 else ''} per point" if len(counts) == 1 else "n trials beside each point"
    assumed_text = f"assumed μ {assumed:g} (dashed)" if assumed is not None else "no assumed μ (the paper's clip)"
    lines = [
        f"Friction mismatch — {plant} plant, actuation delay {delay} period{'s' if delay != 1 else ''} "
        f"({delay * PERIOD_MS:g} ms); {assumed_text}",
        f"{n_text}; bars: Wilson 95 % (success rate), mean ± 1.96 standard errors (block error); success: every "
        f"block within {GOAL_TOLERANCE:g} m of its goal (dotted)",
        fixed(records),
    ]
    width = int(14 * fig.get_figwidth())  # characters that fit the figure at 8 pt
    fig.suptitle("\n".join(part for line in lines for part in textwrap.wrap(line, width)), fontsize=8)
    return fig


def robustness_csv(records: Sequence[Mapping[str, Any]]) -> str:
    """The numbers behind the figures: one line per point (plant, delay, scenario, system, simulated mu, n,
    success rate and interval, block error mean and standard error)."""
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        [
            "plant",
            "delay_steps",
            "scenario",
            "system",
            "sim_mu",
            "n",
            "success_rate",
            "success_low",
            "success_high",
            "block_error_mean_m",
            "block_error_se_m",
        ]
    )
    for (plant, delay), cells in groups(records).items():
        for r in cells:
            writer.writerow(
                [
                    plant,
                    delay,
                    r["scenario_name"],
                    r["system"],
                    f"{simulated_mu(r):g}",
                    r["n"],
                    r["success_rate"],
                    r["success_low"],
                    r["success_high"],
                    "" if r["block_error_mean_m"] is None else r["block_error_mean_m"],
                    "" if r["block_error_se_m"] is None else r["block_error_se_m"],
                ]
            )
    return buffer.getvalue()


__all__ = ["AXES", "assumed_mu", "file_stem", "groups", "robustness_csv", "robustness_figure", "simulated_mu"]
