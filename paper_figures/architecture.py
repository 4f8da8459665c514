"""The system diagram: task assignment -> global planning -> decentralized MPC -> robots (the paper's Fig. 2)."""

from __future__ import annotations

from matplotlib.figure import Figure
from matplotlib.patches import FancyBboxPatch

# (x centre, title, detail) of the pipeline's stages, left to right, in data units (0..12 x 0..4).
STAGES = (
    (0.9, "Scenario", "robots' starts,\nblocks, goals"),
    (3.4, "Task assignment", "ECBS-TA\nw = 1.3"),
    (5.9, "Global planning", "CL-CBS: hybrid A*\nper robot, body CBS"),
    (8.4, "Decentralized MPC", "one per robot,\n50 Hz, sampling"),
    (10.9, "Robots", "MuSHR cars\n(or a simulator)"),
)
WIDTH, HEIGHT, ROW = 1.7, 1.2, 2.2


def architecture_figure() -> Figure:
    """The pipeline as boxes and arrows: offline (assignment, planning) and online (MPC, robots) groups, the
    plans handed over once, the robots' poses fed back to every MPC."""
    fig = Figure(figsize=(11, 3.2), layout="constrained")
    ax = fig.subplots()
    ax.set_xlim(-0.1, 11.9)
    ax.set_ylim(0.0, 4.0)
    ax.axis("off")
    for x0, x1, label, color in ((2.4, 6.9, "offline, centralized", "#e8eef7"), (7.4, 11.85, "online", "#eef6e8")):
        ax.add_patch(FancyBboxPatch((x0, 1.2), x1 - x0, 2.25, boxstyle="round,pad=0.02", fc=color, ec="0.6", lw=0.8))
        ax.text((x0 + x1) / 2, 3.3, label, ha="center", va="center", fontsize=9, color="0.3", style="italic")
    for x, title, detail in STAGES:
        ax.add_patch(
            FancyBboxPatch(
                (x - WIDTH / 2, ROW - HEIGHT / 2), WIDTH, HEIGHT, boxstyle="round,pad=0.03", fc="white", ec="0.2"
            )
        )
        ax.text(x, ROW + 0.28, title, ha="center", va="center", fontsize=9.5, weight="bold")
        ax.text(x, ROW - 0.18, detail, ha="center", va="center", fontsize=7.5)
    labels = ("", "robot ->\nblocks", "trajectories\n(once)", "(v, steer)\nper robot")
    for (x0, _, _), (x1, _, _), label in zip(STAGES[:-1], STAGES[1:], labels, strict=True):
        ax.annotate(
            "", xy=(x1 - WIDTH / 2, ROW), xytext=(x0 + WIDTH / 2, ROW), arrowprops={"arrowstyle": "-|>", "lw": 1.2}
        )
        ax.text((x0 + x1) / 2, ROW + 0.08, label, ha="center", va="bottom", fontsize=6.5, color="0.25")
    # Feedback: every robot's measured pose (motion capture) to every MPC.
    x_mpc, x_robot = STAGES[3][0], STAGES[4][0]
    ax.annotate(
        "",
        xy=(x_mpc, ROW - HEIGHT / 2),
        xytext=(x_robot, ROW - HEIGHT / 2),
        arrowprops={"arrowstyle": "-|>", "lw": 1.0, "connectionstyle": "arc3,rad=-0.45", "color": "0.3"},
    )
    ax.text((x_mpc + x_robot) / 2, 0.55, "poses of all robots (motion capture)", ha="center", fontsize=7, color="0.25")
    return fig
