"""``pushr run``: one trial (scenario, system, simulator, seed) with its metrics, log and pictures."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pushr.cli.common import add_json_flag, add_scenario_argument, finite_float, flags_for, parse_options, print_json
from pushr.util.errors import FieldError

if TYPE_CHECKING:
    from pushr.api import TrialRun

SYSTEM_NAMES = "lc, ta-lc, gp, gp-ca, pushr, pushr-nmpc"  # pushr.trial.systems.SYSTEMS (not imported: fast --help)
CONTROLLER_NAMES = "sampling, gp, nmpc, pushing-nmpc, ltv, ltv-cvxpy, nhttc"  # pushr.control.factory.CONTROLLERS
PICTURE_SUFFIXES = (".png", ".pdf", ".svg")

EXIT_STATUS = (
    "Exit status: 0 when the trial ran, whether it succeeded or not (a failed trial is a result: see 'success' "
    "and 'failure_reason'); 2 for bad input (scenario, system, simulator, controller, an output's extension or an "
    "unwritable path), checked before the trial runs, with nothing written."
)


def register(groups: Any) -> None:
    p = groups.add_parser(
        "run",
        help="run one trial: assign, plan, execute in a simulator, measure; write a log and pictures",
        description="Run SCENARIO once with a system (task assignment, global planning, per-robot controllers) in "
        "a simulator: the robots' starts are perturbed by the seed, the plan is executed at 50 Hz until the work is "
        "done, a collision, or the time limit. Prints success (or the failure reason), makespan, minimum distance, "
        "per-block final errors, per-robot tracking errors and timings.",
        epilog=EXIT_STATUS,
    )
    add_scenario_argument(p)
    p.add_argument("--system", default="pushr", help=f"the system: {SYSTEM_NAMES} (default pushr)")
    p.add_argument(
        "--assignment",
        choices=("ecbs-ta", "manual", "fixed"),
        help="replace the system's task assignment: ECBS-TA, the manual median, or the scenario's fixed one (for "
        "large instances, e.g. a generated warehouse, whose ECBS-TA does not finish)",
    )
    p.add_argument("--sim", default="kinematic", help="the simulator: kinematic (default) or pybullet")
    p.add_argument("--seed", type=int, default=0, help="start perturbation and plant noise seed (default 0)")
    p.add_argument(
        "--controller", metavar="NAME", help=f"replace the system's controller: {CONTROLLER_NAMES} (default: its own)"
    )
    p.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a controller option (repeatable), e.g. d_safe=0.4 or mu=0.3 for nmpc / pushing-nmpc, push_steer=0.17 "
        "for sampling, weights.position=30 for nmpc / ltv, max_ttc=2 for nhttc (the fields of the controller's "
        "options in pushr.control.params)",
    )
    p.add_argument(
        "--time-limit",
        type=finite_float,
        metavar="S",
        help="stop the execution after S seconds (default: 2x the makespan + 20 s)",
    )
    p.add_argument(
        "--mu",
        type=finite_float,
        metavar="M",
        help="the simulator's bumper-block friction (default 0.25 kinematic, 0.3 pybullet; the planner keeps its own "
        "steering limit)",
    )
    p.add_argument(
        "--no-recovery",
        action="store_true",
        help="run the plan open-loop, as the paper's system did: no supervisor repairing it when a block slips, is "
        "lost or missed, or a robot falls behind (default: recovery on for the systems that plan; docs/recovery.md)",
    )
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="KIND[:KEY=VALUE,...]",
        help="inject a fault (repeatable; docs/simulation.md, Faults): friction[:mu=0.2], "
        "nudge[:distance=D,block=ID,after=S], stop[:robot=ID,at=S,duration=S], dropout[:at=S,duration=0.3], "
        "delay[:steps=3]; unset values are drawn from the seed",
    )
    p.add_argument("--log", metavar="OUT.parquet|OUT.csv", help="write the trial log, one row per time and entity")
    p.add_argument(
        "--mcap",
        metavar="OUT.mcap",
        help="write the trial as MCAP with Foxglove's schemas: the scene, plans, poses, commands, solve times, "
        "repairs (opens in Foxglove as it is; docs/foxglove.md)",
    )
    p.add_argument("--png", metavar="OUT.png", help="draw the trial: planned and executed paths, block traces")
    p.add_argument("--gif", metavar="OUT.gif", help="write the trial as an animation (real time, 10 frames/s)")
    p.add_argument(
        "--gif-size",
        metavar="WxH",
        help="the animation's size in pixels, e.g. 1280x960 (default 640 px tall, as wide as the arena needs; "
        "the fonts scale with the height)",
    )
    p.add_argument("--gui", action="store_true", help="show the pybullet GUI (--sim pybullet)")
    p.add_argument("--video", metavar="OUT.mp4", help="record the pybullet view (--sim pybullet)")
    add_json_flag(p)
    p.set_defaults(handler=cmd_run)


def _suffix(path: str, allowed: tuple[str, ...], field: str) -> None:
    suffix = Path(path).suffix.lower()
    if suffix not in allowed:
        raise FieldError(field, f"expected a {' or '.join(allowed)} file, got '{Path(path).name}'")


def _check_outputs(args: argparse.Namespace) -> None:
    """Every output's extension and writability, before the trial runs (nothing is written here)."""
    from pushr.metrics.trial_log import log_format
    from pushr.util.atomic import check_writable

    if args.log:
        log_format(args.log, "--log")
    if args.mcap:
        from pushr.metrics.mcap_log import check_mcap_path

        check_mcap_path(args.mcap, "--mcap")
    if args.png:
        _suffix(args.png, PICTURE_SUFFIXES, "--png")
    if args.gif:
        _suffix(args.gif, (".gif",), "--gif")
    if args.gif_size is not None:
        if not args.gif:
            raise FieldError("--gif-size", "sizes the animation: give --gif OUT.gif too")
        from pushr.viz.trial import parse_gif_size

        args.gif_size = parse_gif_size(args.gif_size)
    if args.video:
        _suffix(args.video, (".mp4",), "--video")
    outputs = (("--log", args.log), ("--mcap", args.mcap), ("--png", args.png), ("--gif", args.gif))
    for field, path in (*outputs, ("--video", args.video)):
        if path:
            check_writable(path, field)


# What pushr.api.trial_setup names by its keywords, as this command's flags (sim, video, ... : main.FLAGS).
RUN_FLAGS = {
    "seed": "--seed",
    "time_limit": "--time-limit",
    "mu": "--mu",
    "options": "--option",
    "faults": "--fault",
    "gui": "--gui",
}


def cmd_run(args: argparse.Namespace) -> int:
    from pushr.api import load_scenario, trial_setup

    scenario = load_scenario(args.scenario)
    options = parse_options(args.option)
    with flags_for(RUN_FLAGS):  # every argument checked, nothing run
        setup = trial_setup(
            scenario,
            args.system,
            sim=args.sim,
            seed=args.seed,
            controller=args.controller,
            options=options,
            assignment=args.assignment,
            time_limit=args.time_limit,
            mu=args.mu,
            faults=args.fault,
            recovery=not args.no_recovery,
            gui=args.gui,
            video=args.video,  # the pybullet plant writes it atomically
        )
    _check_outputs(args)
    run = setup.run()
    outputs: dict[str, str] = {}
    if args.video and Path(args.video).is_file():  # not when planning failed: the plant never ran
        outputs["video"] = args.video
    outputs.update(write_outputs(run, log=args.log, png=args.png, gif=args.gif, gif_size=args.gif_size, mcap=args.mcap))
    if args.json:
        print_json({**run.metrics, "outputs": outputs})
        return 0
    print(metrics_table(run.metrics))
    if outputs:
        print("wrote " + ", ".join(outputs.values()))
    return 0


def write_outputs(
    run: TrialRun,
    log: str | None = None,
    png: str | None = None,
    gif: str | None = None,
    gif_size: tuple[int, int] | None = None,
    mcap: str | None = None,
) -> dict[str, str]:
    """Write a trial's log (``.parquet``/``.csv``), MCAP file (``.mcap``, for Foxglove), picture and animation
    (``gif_size``: (width, height) px, default :data:`pushr.viz.trial.DEFAULT_GIF_HEIGHT` tall) where asked;
    ``{kind: path}``."""
    outputs: dict[str, str] = {}
    for kind, path, write, flag in (
        ("log", log, run.write_log, "--log"),
        ("mcap", mcap, run.write_mcap, "--mcap"),
        ("png", png, run.write_picture, "--png"),
        ("gif", gif, lambda p: run.write_animation(p, size=gif_size), "--gif"),
    ):
        if path:
            with flags_for({"path": flag}):
                write(path)
            outputs[kind] = str(path)
    return outputs


def _m(value: float | None, digits: int = 3) -> str:
    return f"{value:.{digits}f} m" if value is not None and math.isfinite(value) else "-"


def metrics_table(summary: dict[str, Any]) -> str:
    """The human-readable metrics of a trial from its :meth:`~pushr.trial.run.TrialResult.summary` record."""
    from pushr.metrics.trial import GOAL_TOLERANCE

    lines = [f"{summary['scenario']}: system {summary['system']}, {summary['sim']} plant, seed {summary['seed']}"]

    def row(label: str, value: str) -> None:
        lines.append(f"  {label:<16} {value}")

    if summary["success"]:
        row("result", "success")
    else:
        row("result", f"FAILED: {summary['failure_reason']}")
        if summary.get("failure_detail"):
            row("detail", summary["failure_detail"])
    makespan = summary["makespan_s"]
    row("makespan", f"{makespan:.2f} s" if makespan is not None else "-")
    row("min distance", _m(summary["min_distance_m"]) + "  (between rear axles)")
    row("planning time", f"{summary['planning_s']:.3f} s")
    row("wall time", f"{summary['wall_s']:.2f} s")
    fell_back = {robot: n for robot, n in (summary.get("fallbacks") or {}).items() if n}
    for fault in summary.get("faults") or []:
        who = ", ".join(x for x in (fault.get("robot"), fault.get("block")) if x)
        row("fault", f"{fault['kind']} at {fault['t']:.2f} s" + (f" ({who})" if who else "") + f": {fault['detail']}")
    if fell_back:
        row("fallbacks", ", ".join(f"{robot} {n}" for robot, n in fell_back.items()) + "  (calls a solver failed)")
    if summary.get("warmup_ms"):
        row("warm-up", f"{sum(summary['warmup_ms'].values()):.0f} ms  (controllers, before t = 0; in the wall time)")
    lines.append(f"  {'block':<16} final error (goal tolerance {GOAL_TOLERANCE:g} m)")
    for block, error in summary["block_errors_m"].items():
        mark = "" if error <= GOAL_TOLERANCE else "  off its goal"
        lines.append(f"    {block:<14} {_m(error)}{mark}")
    repairs = summary.get("repairs") or []
    if repairs:
        ok = [r for r in repairs if r["ok"]]
        causes = sorted({r["cause"] for r in ok})
        row(
            "repairs",
            f"{len(ok)} ({', '.join(causes)})"
            + (f", {len(repairs) - len(ok)} found no plan" if len(ok) < len(repairs) else ""),
        )
    tracking = summary.get("tracking_error_m") or {}
    if tracking:
        lines.append(f"  {'robot':<16} tracking error (mean cross-track from the plan)")
        for robot, error in tracking.items():
            lines.append(f"    {robot:<14} {_m(error) if error is not None else '-  (no global plan)'}")
    return "\n".join(lines)
