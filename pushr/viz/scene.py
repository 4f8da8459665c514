"""Pictures of scenarios and plans with matplotlib (trials: :mod:`pushr.viz.trial`).

Drawn as in the paper's scenario figure: cars as their footprints at the
start poses with a heading arrow, blocks as squares, goals as circles of the
block's colour.  The arena is dashed, the bounds solid, obstacles dark grey.
Import this module only where a picture is made: it loads matplotlib (Agg).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import Any

import matplotlib
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon, Rectangle

from pushr.models.car import CarParams
from pushr.models.footprint import Footprint, box_corners
from pushr.models.scenario import Scenario
from pushr.util.atomic import atomic_path
from pushr.util.errors import FieldError

ROBOT_FACE = "#d9d9d9"
ROBOT_EDGE = "#303030"


def block_colors(n: int) -> list[Any]:
    """``n`` distinct colours, one per block (tab10, then tab20)."""
    cmap = matplotlib.colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n)]


def draw_scenario(
    ax: Axes,
    scenario: Scenario,
    car: CarParams | None = None,
    labels: bool = True,
    robots: bool = True,
    start_alpha: float = 1.0,
) -> None:
    """Draw a scenario's workspace, robots at their starts, blocks and goals on ``ax``.

    ``robots=False`` leaves the robots out; ``start_alpha`` < 1 fades the robots and blocks at their starts (for
    pictures that draw where they went on top)."""
    car = car or CarParams()
    ws = scenario.workspace
    a, b = ws.arena, ws.bounds
    ax.add_patch(Rectangle((a.xmin, a.ymin), a.width, a.height, fill=False, ls="--", lw=0.8, ec="0.55", label="arena"))
    ax.add_patch(Rectangle((b.xmin, b.ymin), b.width, b.height, fill=False, lw=1.0, ec="0.2", label="bounds"))
    for obstacle in ws.obstacles:
        ax.add_patch(Polygon(box_corners(obstacle.placed())[0], closed=True, fc="0.35", ec="0.15"))

    colors = block_colors(len(scenario.blocks))
    for color, block in zip(colors, scenario.blocks, strict=False):
        s = block.size
        (sx, sy), (gx, gy) = block.start, block.goal
        ax.plot([sx, gx], [sy, gy], ls=":", lw=0.8, color=color, alpha=0.6)
        ax.add_patch(Circle((gx, gy), 0.6 * s, fc=color, ec="k", lw=0.6, alpha=0.75, zorder=3))
        ax.add_patch(Rectangle((sx - s / 2, sy - s / 2), s, s, fc=color, ec="k", lw=0.6, zorder=4, alpha=start_alpha))
        if labels:
            ax.annotate(block.id, (sx, sy), xytext=(4, 4), textcoords="offset points", fontsize=6, zorder=5)

    footprint = Footprint.car(car)
    arrow = 0.8 * car.front
    for robot in scenario.robots if robots else ():
        corners = footprint.corners(robot.start.as_array())[0]
        ax.add_patch(Polygon(corners, closed=True, fc=ROBOT_FACE, ec=ROBOT_EDGE, lw=0.8, zorder=2, alpha=start_alpha))
        x, y, yaw = robot.start.as_tuple()
        ax.annotate(
            "",
            xy=robot.start.forward(arrow).position,
            xytext=(x, y),
            arrowprops={
                "arrowstyle": "-|>",
                "lw": 0.8,
                "color": ROBOT_EDGE,
                "shrinkA": 0,
                "shrinkB": 0,
                "alpha": start_alpha,
            },
            zorder=3,
        )
        if labels:
            ax.annotate(robot.id, (x, y), xytext=(-4, -9), textcoords="offset points", fontsize=6, zorder=5)

    pad = 0.1
    ax.set_xlim(a.xmin - pad, a.xmax + pad)
    ax.set_ylim(a.ymin - pad, a.ymax + pad)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)


def scenario_figure(scenario: Scenario, car: CarParams | None = None, height: float = 5.5, **draw: Any) -> Figure:
    """A one-panel figure of the scenario, sized to the arena's aspect ratio (``height`` in inches); ``draw``
    goes to :func:`draw_scenario`."""
    arena = scenario.workspace.arena
    width = max(2.5, min(10.0, height * arena.width / arena.height + 0.6))
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)  # its own raster canvas (the GIF blits on it): no pyplot, no global backend
    ax = fig.subplots()
    draw_scenario(ax, scenario, car, **draw)
    ax.set_title(f"{scenario.name}: {len(scenario.robots)} robots, {len(scenario.blocks)} blocks", fontsize=9)
    ax.set_xlabel("x (m)", fontsize=7)
    ax.set_ylabel("y (m)", fontsize=7)
    return fig


LEGEND_COLUMNS = 8  # robots per legend row: a team of 16 in one row is wider than the figure, and the layout
# engine then shrinks the axes to nothing


def robot_legend(ax: Axes, names: Iterable[str]) -> None:
    """A legend below the axes with the entries labelled by these robot ids (the rest left out), in rows of at most
    ``LEGEND_COLUMNS``."""
    wanted = set(names)
    handles, labels = ax.get_legend_handles_labels()
    keep = [(h, label) for h, label in zip(handles, labels, strict=True) if label in wanted]
    if keep:
        ax.legend(
            *zip(*keep, strict=True),
            fontsize=6,
            loc="upper center",
            ncol=min(len(keep), LEGEND_COLUMNS),
            frameon=False,
            bbox_to_anchor=(0.5, -0.06),
        )


def save_figure(fig: Figure, path: str | os.PathLike[str], field: str = "--png", dpi: int = 150) -> None:
    """Write a figure atomically; the format follows the suffix (PNG when none)."""
    fmt = os.path.splitext(os.fspath(path))[1][1:].lower() or "png"
    if fmt not in fig.canvas.get_supported_filetypes():
        raise FieldError(field, f"unsupported picture format '.{fmt}' (use .png, .pdf or .svg)")
    with atomic_path(path, field) as tmp:
        fig.savefig(tmp, dpi=dpi, format=fmt)


def plan_figure(scenario: Scenario, trajectories: dict[str, Any], car: CarParams | None = None) -> Figure:
    """The scenario with each robot's planned path in its own colour: pushes solid, approaches dashed,
    backing off dotted; each robot's final pose outlined."""
    fig = scenario_figure(scenario, car)
    ax = fig.axes[0]
    draw_plan(ax, trajectories, car)
    ax.set_title(ax.get_title() + " — plan (push solid, approach dashed, backoff dotted)", fontsize=8)
    return fig


def draw_plan(ax: Axes, trajectories: dict[str, Any], car: CarParams | None = None, legend: bool = True) -> None:
    """Each robot's planned path (``trajectories``: robot id -> an object with ``poses`` ``(K, 3)`` and
    ``phases``) on ``ax``, over a scenario drawn by :func:`draw_scenario`: pushes solid, approaches dashed,
    backing off dotted, in one colour per robot; each robot's final pose outlined."""
    cmap = matplotlib.colormaps["Dark2"]
    styles = {"push": "-", "approach": "--", "backoff": ":"}
    footprint = Footprint.car(car or CarParams())
    for i, (robot, traj) in enumerate(trajectories.items()):
        color = cmap(i % cmap.N)
        poses = traj.poses
        phases = traj.phases
        start = 0
        for k in range(1, len(phases) + 1):  # draw runs of equal phase
            if k == len(phases) or phases[k] != phases[start]:
                style = styles.get(phases[start])
                if style is not None and k > start:
                    seg = poses[start : min(k, len(poses) - 1) + 1]
                    ax.plot(
                        seg[:, 0],
                        seg[:, 1],
                        style,
                        color=color,
                        lw=1.4,
                        zorder=6,
                        label=robot
                        if start == 0
                        or phases[start] == "approach"
                        and not any(line.get_label() == robot for line in ax.get_lines())
                        else None,
                    )
                start = k
        corners = footprint.corners(poses[-1])[0]
        ax.add_patch(Polygon(corners, closed=True, fill=False, ec=color, lw=1.0, zorder=6))
    if legend:
        robot_legend(ax, trajectories)
