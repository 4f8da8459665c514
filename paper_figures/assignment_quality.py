"""Assignment quality against path quality (the paper's Figs. 7 and 8), from the assignment solver and the planner.

For a scenario (S4.b in the paper) every assignment of blocks to robots is ranked by the cost ECBS-TA orders
its roots by (:func:`pushr.assignment.solve.assign` with ``method="manual"`` returns that ranking), and each is
planned with CL-CBS (:func:`pushr.planning.pipeline.plan_with_clearance`, the planner every system uses).
``ta_quality`` plots the planned makespan against the assignment cost, the optimum highlighted; ``ta_simplify``
draws the plans of the median ("manual") assignment and of ECBS-TA's beside each other.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from matplotlib.figure import Figure

from pushr.assignment.solve import assign
from pushr.models.scenario import Scenario
from pushr.planning.clcbs import PlanResult
from pushr.planning.model import PlannerConfig
from pushr.planning.pipeline import plan_with_clearance
from pushr.util.pool import worker_pool
from pushr.util.progress import Progress
from pushr.viz.scene import draw_plan, draw_scenario

PLAN_TIME_LIMIT = 60.0  # s per plan, the trials' planning limit


@dataclass(frozen=True)
class AssignmentPoint:
    """One assignment: robot -> blocks, its ECBS-TA cost (grid moves), the planned makespan (s; None if no plan
    was found in the time limit), and whether it is the cheapest (``optimal``: every assignment of the lowest
    cost), ECBS-TA's pick (``ecbs_ta``) or the median one the baselines use (``median``)."""

    assignment: dict[str, list[str]]
    ta_cost: float
    makespan_s: float | None
    optimal: bool
    ecbs_ta: bool
    median: bool

    def label(self) -> str:
        return " ".join(f"{robot}:{'+'.join(blocks)}" for robot, blocks in self.assignment.items())


@dataclass(frozen=True)
class AssignmentStudy:
    """The points (in the order of increasing cost) and the plans, keyed by :meth:`AssignmentPoint.label`."""

    scenario: Scenario
    points: list[AssignmentPoint]
    plans: dict[str, PlanResult]

    def plan_of(self, which: str) -> PlanResult | None:
        """The plan of the ``ecbs_ta`` or the ``median`` assignment (None if it was not found)."""
        point = next(p for p in self.points if getattr(p, which))
        return self.plans.get(point.label())


def _plan(scenario: Scenario, assignment: dict[str, list[str]], time_limit: float) -> PlanResult | None:
    from pushr.planning.clcbs import PlanningFailed

    try:
        return plan_with_clearance(scenario, assignment, PlannerConfig(), "joint", time_limit)
    except PlanningFailed:
        return None


def _plans(
    scenario: Scenario, assignments: list[dict[str, list[str]]], time_limit: float, workers: int
) -> Iterator[PlanResult | None]:
    """The plans in order, on ``workers`` processes (that stop with this one: :mod:`pushr.util.pool`) or in this one."""
    if workers <= 1:
        for a in assignments:
            yield _plan(scenario, a, time_limit)
        return
    with worker_pool(workers) as pool:
        yield from pool.map(_plan, [scenario] * len(assignments), assignments, [time_limit] * len(assignments))


def assignment_study(
    scenario: Scenario, time_limit: float = PLAN_TIME_LIMIT, workers: int = 1, progress: bool = False
) -> AssignmentStudy:
    """Rank every assignment of ``scenario`` by its ECBS-TA cost and plan each (see the module docstring)."""
    manual = assign(scenario, method="manual")
    chosen = assign(scenario, method="ecbs-ta").assignment
    ranking = list(manual.ranking or ())
    lowest = min(r.cost for r in ranking)
    assignments = [r.assignment for r in ranking]
    bar = Progress(len(assignments), "plan", f"planning {scenario.name}'s assignments", progress)
    results = bar.wrap(_plans(scenario, assignments, time_limit, workers))
    points, plans = [], {}
    for ranked, plan in zip(ranking, results, strict=True):
        point = AssignmentPoint(
            assignment=ranked.assignment,
            ta_cost=float(ranked.cost),
            makespan_s=None if plan is None else float(plan.makespan_s),
            optimal=ranked.cost == lowest,
            ecbs_ta=ranked.assignment == chosen,
            median=ranked.assignment == manual.assignment,
        )
        points.append(point)
        if plan is not None:
            plans[point.label()] = plan
    return AssignmentStudy(scenario, points, plans)


def ta_quality_figure(study: AssignmentStudy) -> Figure:
    """Planned makespan (s) against the ECBS-TA cost of every assignment; ECBS-TA's (optimal) pick and the median
    assignment marked.  Assignments without a plan are drawn at the top as crosses."""
    fig = Figure(figsize=(5.2, 3.6), layout="constrained")
    ax = fig.subplots()
    found = [(p.ta_cost, p.makespan_s) for p in study.points if p.makespan_s is not None]
    top = max((m for _, m in found), default=1.0) * 1.08
    ax.scatter([c for c, _ in found], [m for _, m in found], s=22, color="0.45", label="assignment")
    missing = [p for p in study.points if p.makespan_s is None]
    if missing:
        ax.scatter([p.ta_cost for p in missing], [top] * len(missing), marker="x", color="0.3", label="no plan")
    styles: dict[str, Any] = {
        "ecbs_ta": {"color": "tab:green", "marker": "*", "s": 160, "label": "ECBS-TA (optimal)"},
        "median": {"color": "tab:red", "marker": "D", "s": 50, "label": "median (manual)"},
    }
    for which, style in styles.items():
        point = next(p for p in study.points if getattr(p, which))
        ax.scatter([point.ta_cost], [point.makespan_s if point.makespan_s is not None else top], zorder=5, **style)
    ax.set_xlabel("ECBS-TA assignment cost (grid moves)")
    ax.set_ylabel("CL-CBS makespan (s)")
    ax.set_title(f"{study.scenario.name}: {len(study.points)} assignments, assignment vs path quality", fontsize=9)
    ax.legend(fontsize=7, frameon=False)
    ax.grid(alpha=0.3)
    return fig


def ta_simplify_figure(study: AssignmentStudy) -> Figure:
    """The plans of the median (manual) assignment and of ECBS-TA's assignment side by side."""
    fig = Figure(figsize=(7.2, 5.6), layout="constrained")
    axes = fig.subplots(1, 2)
    fig.suptitle(
        f"{study.scenario.name}: CL-CBS plans under two assignments (push solid, approach dashed, backoff dotted)",
        fontsize=9,
    )
    panels = (("median", "manual (median)"), ("ecbs_ta", "ECBS-TA"))
    for ax, (which, title) in zip(axes, panels, strict=True):
        point = next(p for p in study.points if getattr(p, which))
        draw_scenario(ax, study.scenario, labels=False)
        ax.set_xticks([])
        ax.set_yticks([])
        plan = study.plans.get(point.label())
        if plan is None:
            ax.set_title(f"{title}: no plan", fontsize=8)
            continue
        draw_plan(ax, plan.trajectories, legend=False)
        ax.set_title(f"{title}: cost {point.ta_cost:g}, makespan {plan.makespan_s:.1f} s", fontsize=8)
    robots = {r.id for r in study.scenario.robots}
    handles = {label: h for h, label in zip(*axes[0].get_legend_handles_labels(), strict=True) if label in robots}
    if handles:
        fig.legend(handles.values(), handles.keys(), loc="outside lower center", ncol=len(handles), fontsize=7)
    return fig
