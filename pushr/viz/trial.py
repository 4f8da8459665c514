"""Pictures of a trial (:class:`pushr.trial.run.TrialResult`): a summary figure and a GIF animation.

- :func:`trial_figure`: the (perturbed) scenario with its starts faded, each robot's planned path thin and
  dashed and its executed path solid in the robot's colour, its final footprint outlined; each block's trace in
  the block's colour and its final position as a square, its goal a circle of the same colour.  The title names
  the system, scenario, seed and plant, and the outcome (success and makespan, or the failure reason).  A trial
  with repairs (:mod:`pushr.control.supervisor`) also shows each plan a repair gave a robot, dash-dotted in a
  darker shade of the robot's colour from the repair's time until the robot's next repair replaced it, and each
  repair's moment: a marker at the robot's position then (a circle; a cross where no plan was found) labelled
  ``R1 block_lost`` (:mod:`pushr.viz.repairs`).
- :func:`trial_animation`: the trial replayed as a GIF (matplotlib, blitted; Pillow writes the GIF): the cars as their
  footprints (``[-rear_overhang, front] x [-width/2, width/2]`` in the rear-axle frame), the blocks as squares
  (outlined in the robot's colour while a bumper pushes them), the executed paths growing, the sim time.  One
  frame per ``1/fps`` s of sim time, so the GIF plays in real time.  Its size in pixels is ``size`` (width,
  height; default :data:`DEFAULT_GIF_HEIGHT` px tall, as wide as the arena's aspect needs); the fonts scale with
  the height so the title, ticks and clock stay legible.  A repaired plan appears from its repair's time
  (dash-dotted, whole while in force, then the part that was), and each repair's marker and label from its time
  on, flashing (a larger marker, bold label) for :data:`REPAIR_FLASH_S`.

Trials without repairs are drawn exactly as before recovery.

Every block is drawn at its own size.

Import this module only where a picture is made: it loads matplotlib (Agg).
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib
import numpy as np
from matplotlib.colors import to_rgb
from numpy.typing import NDArray

from pushr.models.car import CarParams
from pushr.models.footprint import Footprint
from pushr.util.atomic import atomic_path
from pushr.util.errors import FieldError
from pushr.viz.repairs import repair_marks, repaired_legs
from pushr.viz.scene import block_colors, robot_legend, scenario_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from pushr.trial.run import TrialResult

START_ALPHA = 0.3  # the robots and blocks at their starts, faded under what happened
GIF_DPI = 100  # dots per inch the GIF is rendered at (only the pixel size matters)
DEFAULT_GIF_HEIGHT = 640  # px: the GIF's default height
GIF_FONT_HEIGHT = 640  # px: the height at which the GIF's fonts have their nominal sizes (below)
GIF_FONTS = {"title": 11.0, "label": 10.0, "ticks": 9.0, "clock": 11.0}  # pt at GIF_FONT_HEIGHT
MIN_GIF_FONT = 6.0  # pt: no GIF text is smaller
MIN_GIF_SIZE = 100  # px: the smallest width or height a GIF may have
MAX_GIF_SIZE = 4000  # px: the largest (every frame is held in memory until the GIF is written)
REPAIR_STYLE = "-."  # a repaired plan's line (the first plan's is dashed)
REPAIR_SHADE = 0.55  # a repaired plan's colour: the robot's, darkened to this fraction (visible over its path)
REPAIR_FLASH_S = 1.0  # s of sim time a repair's marker is enlarged in the GIF after it happens


def robot_colors(n: int) -> list[Any]:
    """``n`` robot colours (Dark2, as in the plan figure)."""
    cmap = matplotlib.colormaps["Dark2"]
    return [cmap(i % cmap.N) for i in range(n)]


def trial_title(result: TrialResult) -> str:
    """``pushr on S4.a, seed 0 (kinematic): success, makespan 21.3 s`` or ``...: failed (collision)``."""
    return ": ".join(_title_parts(result))


def _title_parts(result: TrialResult) -> tuple[str, str]:
    """The title's two halves: what ran (system, scenario, seed, plant) and how it went."""
    head = f"{result.system} on {result.scenario}, seed {result.seed} ({result.sim})"
    if result.success:
        makespan = f", makespan {result.makespan_s:.1f} s" if result.makespan_s is not None else ""
        return head, f"success{makespan}"
    return head, f"failed ({result.failure_reason})"


def _block_squares(result: TrialResult) -> list[Footprint]:
    """Each block's square, at its own size."""
    return [Footprint.square(b.size) for b in result.perturbed.blocks]


def parse_gif_size(text: str, field: str = "--gif-size") -> tuple[int, int]:
    """``"WxH"`` (pixels, e.g. ``960x720``) as ``(width, height)``; a one-line :class:`FieldError` otherwise."""
    parts = text.lower().replace("×", "x").split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise FieldError(field, f"expected WIDTHxHEIGHT in pixels (e.g. 960x720), got {text!r}")
    width, height = (int(p) for p in parts)
    for name, value in (("width", width), ("height", height)):
        if not MIN_GIF_SIZE <= value <= MAX_GIF_SIZE:
            raise FieldError(field, f"{name} must be {MIN_GIF_SIZE}..{MAX_GIF_SIZE} px, got {value}")
    return width, height


def trial_figure(result: TrialResult, car: CarParams | None = None) -> Figure:
    """The summary picture of a trial (see the module docstring)."""
    from matplotlib.patches import Polygon

    car = car or CarParams()
    scenario = result.perturbed
    fig = scenario_figure(scenario, car, start_alpha=START_ALPHA)
    ax = fig.axes[0]
    colors = robot_colors(len(scenario.robots))
    planned_style = "--" if result.plan is not None else ":"  # without a global plan: the goal poses, joined
    for color, plan in zip(colors, result.robot_plans, strict=False):  # on top of the executed path, thin
        ax.plot(plan.poses[:, 0], plan.poses[:, 1], planned_style, color="k", lw=0.6, alpha=0.7, zorder=7)
        if result.plan is None:
            ax.plot(plan.poses[:, 0], plan.poses[:, 1], "x", color=color, ms=3, zorder=7)
    log = result.log
    if log is not None and len(log.robots):
        poses = log.all_poses
        footprint = Footprint.car(car)
        for i, (color, robot) in enumerate(zip(colors, log.robots, strict=False)):
            ax.plot(poses[:, i, 0], poses[:, i, 1], "-", color=color, lw=2.0, alpha=0.8, zorder=6, label=robot)
            corners = footprint.corners(poses[-1, i])[0]
            ax.add_patch(Polygon(corners, closed=True, fill=False, ec=color, lw=1.0, zorder=6))
        blocks = log.all_block_poses
        if blocks.shape[1]:
            squares = _block_squares(result)
            for j, (color, square) in enumerate(zip(block_colors(blocks.shape[1]), squares, strict=True)):
                ax.plot(blocks[:, j, 0], blocks[:, j, 1], "-", color=color, lw=0.9, alpha=0.8, zorder=5)
                corners = square.corners(blocks[-1, j])[0]
                ax.add_patch(Polygon(corners, closed=True, fc=color, ec="k", lw=1.0, zorder=7))
        robot_legend(ax, log.robots)
    repaired = _draw_repairs(ax, result, colors)
    lines = [trial_title(result), "planned: dashed, executed: solid; blocks at the end: squares, goals: circles"]
    if repaired:
        lines.append("repaired plans: dash-dot; repairs: o R<n> cause at the robot (x: no plan found)")
    # wrapped to the figure's width (a narrow arena's figure would cut the lines off at its edges)
    chars = max(30, int(fig.get_figwidth() * 72.0 / (8.0 * 0.62)))  # 8 pt characters, ~0.62 em wide
    ax.set_title("\n".join(textwrap.fill(line, chars) for line in lines), fontsize=8)
    return fig


def _shade(color: Any, factor: float = REPAIR_SHADE) -> tuple[float, float, float]:
    """``color`` darkened towards black (``factor`` of its RGB kept): a repaired plan against the executed path."""
    r, g, b = to_rgb(color)
    return (r * factor, g * factor, b * factor)


def _draw_repairs(ax: Any, result: TrialResult, colors: list[Any]) -> bool:
    """The repaired legs (the parts in force) and each repair's marker and label on the summary figure; whether
    there were any."""
    legs, marks = repaired_legs(result), repair_marks(result)
    for leg in legs:
        poses = leg.in_force
        ax.plot(poses[:, 0], poses[:, 1], REPAIR_STYLE, color=_shade(colors[leg.robot]), lw=1.0, alpha=0.95, zorder=8)
    for mark in marks:
        x, y = mark.xy
        marker = "o" if mark.ok else "X"
        ax.plot([x], [y], marker, ms=5, mfc=colors[mark.robot], mec="k", mew=0.6, zorder=9)
        ax.annotate(mark.label, (x, y), xytext=(4, 3), textcoords="offset points", fontsize=5, zorder=9)
    return bool(legs or marks)


class _RepairArtists:
    """The GIF's repair artists (none for a trial without repairs): each repaired plan, whole while in force and
    then the part that was, from its repair's time; each repair's marker and label from its time on, flashing
    for :data:`REPAIR_FLASH_S`."""

    def __init__(self, ax: Any, result: TrialResult, colors: list[Any], fontsize: float) -> None:
        self.repaired = repaired_legs(result)
        self.marked = repair_marks(result)
        self.legs = [
            ax.plot([], [], REPAIR_STYLE, color=_shade(colors[leg.robot]), lw=1.0, alpha=0.9, animated=True)[0]
            for leg in self.repaired
        ]
        self.points = [
            ax.plot([m.xy[0]], [m.xy[1]], "o" if m.ok else "X", mfc=colors[m.robot], mec="k", mew=0.6, animated=True)[0]
            for m in self.marked
        ]
        self.labels = [
            ax.annotate(
                m.label, m.xy, xytext=(4, 3), textcoords="offset points", fontsize=0.7 * fontsize, animated=True
            )
            for m in self.marked
        ]
        self.marks: list[Any] = [*self.points, *self.labels]

    def show(self, t: float) -> None:
        """The artists as at sim time ``t`` (s)."""
        for line, leg in zip(self.legs, self.repaired, strict=True):
            line.set_visible(t >= leg.start)
            poses = leg.poses if t < leg.end else leg.in_force
            line.set_data(poses[:, 0], poses[:, 1])
        for point, label, mark in zip(self.points, self.labels, self.marked, strict=True):
            shown, flash = t >= mark.time, mark.time <= t < mark.time + REPAIR_FLASH_S
            point.set_visible(shown)
            label.set_visible(shown)
            point.set_markersize(9.0 if flash else 5.0)
            label.set_fontweight("bold" if flash else "normal")


def _frame_indices(times: NDArray[np.float64], fps: float) -> NDArray[np.int64]:
    """Indices into ``times`` one ``1/fps`` s of sim time apart, always including the last."""
    if len(times) < 2:
        return np.zeros(len(times), dtype=np.int64)
    dt = float(times[1] - times[0])
    step = max(1, int(round(1.0 / (fps * dt))))
    idx = np.arange(0, len(times), step)
    if idx[-1] != len(times) - 1:
        idx = np.append(idx, len(times) - 1)
    return idx.astype(np.int64)


class _BlitPillowWriter:
    """The frames of a blitted animation to a GIF: matplotlib's :class:`~matplotlib.animation.PillowWriter` would
    re-render the whole figure (ticks, text, the scenario) for every frame; this takes each frame from the canvas
    as drawn, after only the moving artists were drawn over a cached background.  Frames are kept palettized
    (one byte per pixel), with one palette for all (from the first frame, which has every colour): quantizing
    each frame on its own is slower and makes the static parts flicker."""

    def __init__(self, fps: float) -> None:
        self.fps = fps
        self.frames: list[Any] = []

    def grab_frame(self, canvas: Any) -> None:
        from PIL import Image

        rgba = np.asarray(canvas.buffer_rgba())
        frame = Image.fromarray(np.ascontiguousarray(rgba[..., :3]))
        if self.frames:
            self.frames.append(frame.quantize(palette=self.frames[0], dither=Image.Dither.NONE))
        else:
            self.frames.append(frame.quantize(colors=255))

    def finish(self, path: Path) -> None:
        self.frames[0].save(
            path,
            format="GIF",
            save_all=True,
            append_images=self.frames[1:],
            duration=int(round(1000 / self.fps)),
            loop=0,
        )


def trial_animation(
    result: TrialResult,
    path: str | os.PathLike[str],
    fps: float = 10.0,
    car: CarParams | None = None,
    size: tuple[int, int] | None = None,
    field: str = "--gif",
) -> Path:
    """Write the trial replayed as a GIF to ``path`` (atomically); returns the path.

    One frame per ``1/fps`` s of sim time (every 5th control period at 50 Hz and 10 fps), shown for ``1/fps`` s:
    the GIF plays in real time.  ``size``: (width, height) in pixels, exactly (default
    :data:`DEFAULT_GIF_HEIGHT` px tall, the width from the arena's aspect ratio).  A trial that never ran
    (``planning_failed``) gives a single frame of the scenario.
    """
    from matplotlib.patches import Polygon

    if Path(path).suffix.lower() != ".gif":
        raise FieldError(field, f"an animation is written as .gif, got '{Path(path).name}'")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps!r}")
    car = car or CarParams()
    scenario = result.perturbed
    fig = scenario_figure(
        scenario, car, height=DEFAULT_GIF_HEIGHT / GIF_DPI, labels=False, robots=False, start_alpha=START_ALPHA
    )
    fig.set_dpi(GIF_DPI)
    if size is None:
        w_in, h_in = fig.get_size_inches()
        size = (int(round(w_in * GIF_DPI)), int(round(h_in * GIF_DPI)))
    width_px, height_px = size
    # Agg truncates the canvas to whole pixels: half a pixel more makes it exactly the size asked for.
    fig.set_size_inches((width_px + 0.5) / GIF_DPI, (height_px + 0.5) / GIF_DPI)
    fonts = {k: max(MIN_GIF_FONT, v * height_px / GIF_FONT_HEIGHT) for k, v in GIF_FONTS.items()}
    ax = fig.axes[0]
    ax.set_title("\n".join(_title_parts(result)), fontsize=fonts["title"])  # two lines: fits narrow arenas
    ax.xaxis.label.set_fontsize(fonts["label"])
    ax.yaxis.label.set_fontsize(fonts["label"])
    ax.tick_params(labelsize=fonts["ticks"])
    colors = robot_colors(len(scenario.robots))
    for color, plan in zip(colors, result.robot_plans, strict=False):
        ax.plot(plan.poses[:, 0], plan.poses[:, 1], "--", color=color, lw=0.5, alpha=0.7, zorder=5)
    log = result.log
    if log is not None and len(log.times):
        times = log.all_times
        poses = log.all_poses
        blocks = log.all_block_poses
        contact = log.all_block_contact
    else:
        times = np.zeros(1)
        poses = scenario.robot_starts()[None]
        blocks = np.array([[*b.start, b.task.push_heading] for b in scenario.blocks], dtype=float)
        blocks = blocks.reshape(1, -1, 3)
        contact = np.full(blocks.shape[:2], -1, dtype=np.int64)
    car_corners = Footprint.car(car).corners(poses)[:, :, 0]  # (K+1, n, 4, 2)
    squares_at = _block_squares(result)
    block_corners = np.zeros((len(blocks), blocks.shape[1], 4, 2))  # (K+1, m, 4, 2), each at its own size
    for j, square in enumerate(squares_at):
        block_corners[:, j] = square.corners(blocks[:, j])[:, 0]
    n, m = poses.shape[1], blocks.shape[1]
    paths = [ax.plot([], [], "-", color=c, lw=1.0, animated=True)[0] for c in colors[:n]]
    cars = [
        Polygon(car_corners[0, i], closed=True, fc=c, ec="k", lw=0.6, alpha=0.85, animated=True)
        for i, c in enumerate(colors[:n])
    ]
    squares = [
        Polygon(block_corners[0, j], closed=True, fc=c, ec="k", lw=0.6, animated=True)
        for j, c in enumerate(block_colors(m))
    ]
    for patch in (*cars, *squares):
        ax.add_patch(patch)
    clock = ax.text(0.02, 0.98, "", transform=ax.transAxes, ha="left", va="top", fontsize=fonts["clock"], animated=True)
    marks = _RepairArtists(ax, result, colors, fonts["clock"])
    moving = [*marks.legs, *paths, *cars, *squares, *marks.marks, clock]  # drawn in this order, over the background

    def draw(k: int) -> None:
        marks.show(float(times[k]))
        for i in range(n):
            cars[i].set_xy(car_corners[k, i])
            paths[i].set_data(poses[: k + 1, i, 0], poses[: k + 1, i, 1])
        for j in range(m):
            squares[j].set_xy(block_corners[k, j])
            pusher = int(contact[k, j])
            squares[j].set_edgecolor(colors[pusher] if pusher >= 0 else "k")
            squares[j].set_linewidth(1.6 if pusher >= 0 else 0.6)
        clock.set_text(f"t = {times[k]:5.1f} s")

    canvas = fig.canvas
    canvas.draw()  # everything but the animated artists, laid out once
    fig.set_layout_engine("none")
    background = canvas.copy_from_bbox(fig.bbox)  # type: ignore[attr-defined]
    writer = _BlitPillowWriter(fps)
    for k in _frame_indices(times, fps):
        canvas.restore_region(background)  # type: ignore[attr-defined]
        draw(int(k))
        for artist in moving:
            ax.draw_artist(artist)
        writer.grab_frame(canvas)
    with atomic_path(path, field) as tmp:
        writer.finish(tmp)
    return Path(path)
