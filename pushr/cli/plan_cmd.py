"""``pushr plan``: CL-CBS global plans for car-like pushers, and ``pushr plan check`` (the independent checker)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from pushr.cli.common import add_json_flag, add_scenario_argument, finite_float, flags_for, print_json
from pushr.util.errors import FieldError


def register(groups: Any) -> None:
    p = groups.add_parser(
        "plan",
        help="plan collision-free pushing trajectories (CL-CBS); 'pushr plan check PLAN.json' checks a plan",
        description="Plan every robot's pushes with CL-CBS. Check a plan: pushr plan check PLAN.json [--json]",
    )
    add_scenario_argument(p)
    p.add_argument(
        "--assignment",
        choices=("ecbs-ta", "manual", "fixed"),
        default="ecbs-ta",
        help="ECBS-TA (default), the baselines' manual median assignment, or the scenario's fixed one",
    )
    push = p.add_mutually_exclusive_group()
    push.add_argument("--mu", type=finite_float, help="derive the pushing steering limit for this friction")
    push.add_argument(
        "--steer-push",
        type=finite_float,
        metavar="RAD",
        help="steering limit while pushing (default: the paper's 0.17 rad)",
    )
    p.add_argument(
        "--staging",
        choices=("joint", "two-stage"),
        default="joint",
        help="plan whole sequences jointly (default) or the paper's stages (approaches, then pushes)",
    )
    p.add_argument(
        "--no-approach-reverse",
        action="store_true",
        help="forbid reversing while approaching (upstream's profile; slower and longer plans)",
    )
    p.add_argument("--time-limit", type=finite_float, default=60.0, metavar="S", help="time limit (60 s)")
    p.add_argument(
        "--out",
        metavar="PLAN.json",
        help="the plan file to write (pushr-plan/1); required but for a CL-CBS instance",
    )
    p.add_argument("--schedule-yaml", metavar="OUT.yaml", help="also write the upstream CL-CBS schedule format")
    p.add_argument(
        "--clcbs-config",
        metavar="CONFIG.yaml",
        help="CL-CBS's car config, for a CL-CBS benchmark instance given as SCENARIO (navigation only: each agent "
        "from its start to its goal); see docs/navigation.md",
    )
    p.add_argument(
        "--mode",
        choices=("batched", "joint"),
        default="batched",
        help="CL-CBS instances: plan in batches with the earlier ones as moving obstacles and a joint repair "
        "where a batch fails (default), or every agent in one search",
    )
    p.add_argument(
        "--batch-size", type=int, default=10, metavar="N", help="CL-CBS instances: agents per batch (default 10)"
    )
    p.add_argument("--png", metavar="OUT.png", help="draw the plan")
    add_json_flag(p)
    p.set_defaults(handler=cmd_plan, flags={"method": "--assignment"})  # the assignment method is its --assignment

    c = groups.add_parser("plan-check", prog="pushr plan check", description="Check a plan file independently.")
    c.add_argument("plan", metavar="PLAN.json")
    add_json_flag(c)
    c.set_defaults(handler=cmd_check)
    # Reached as "pushr plan check": keep the internal name out of the group listing.
    groups._choices_actions = [a for a in groups._choices_actions if a.dest != "plan-check"]


def rewrite_argv(argv: list[str]) -> list[str]:
    """``pushr plan check ...`` is the ``plan-check`` command (``plan`` itself takes a scenario)."""
    if len(argv) >= 2 and argv[0] == "plan" and argv[1] == "check":
        return ["plan-check", *argv[2:]]
    return argv


def cmd_plan(args: argparse.Namespace) -> int:
    from pushr.models.clcbs_io import sniff_clcbs_instance

    if args.time_limit <= 0:
        raise FieldError("--time-limit", f"must be > 0 s, got {args.time_limit:g}")
    if sniff_clcbs_instance(args.scenario):
        return cmd_plan_clcbs(args)
    if args.clcbs_config is not None:
        raise FieldError("--clcbs-config", f"'{args.scenario}' is not a CL-CBS instance (it has no 'map' and 'agents')")
    if args.out is None:
        raise FieldError("--out", "required: the plan file to write (pushr-plan/1)")
    from pushr.api import load_scenario, plan

    scenario = load_scenario(args.scenario)
    with flags_for({"steer_push": "--steer-push"}):
        result = plan(
            scenario,
            args.assignment,
            mu=args.mu,
            steer_push=args.steer_push,
            staging=args.staging,
            approach_reverse=not args.no_approach_reverse,
            time_limit=args.time_limit,
        )
    with flags_for({"path": "--out"}):
        result.save(args.out)
    outputs = {"plan": str(Path(args.out))}
    if args.schedule_yaml:
        from pushr.util.atomic import write_text

        write_text(args.schedule_yaml, result.schedule_yaml(), field="--schedule-yaml")
        outputs["schedule_yaml"] = str(Path(args.schedule_yaml))
    if args.png:
        from pushr.viz.scene import save_figure

        save_figure(result.figure(), args.png)
        outputs["png"] = str(Path(args.png))
    stats = result.statistics
    assignment = result.assignment
    if args.json:
        print_json({**result.to_dict(), "outputs": outputs})
        return 0
    print(
        f"{scenario.name}: makespan {stats['makespan_s']:.1f} s, planned in {stats['runtime_s']:.3f} s "
        f"({args.assignment} assignment, {args.staging}; {stats['high_level_expanded']} high-level / "
        f"{stats['low_level_expanded']} low-level expansions)"
    )
    for robot, blocks in assignment.items():
        print(f"  {robot:<8} -> {', '.join(blocks) if blocks else '(idle)'}")
    print("wrote " + ", ".join(outputs.values()))
    return 0


def cmd_plan_clcbs(args: argparse.Namespace) -> int:
    """``pushr plan INSTANCE.yaml --clcbs-config CONFIG.yaml``: a CL-CBS benchmark instance, planned with CL-CBS's
    semantics; CL-CBS's statistics (its units), exit 1 with a one-line reason when no plan is found."""
    from pushr.models.clcbs_io import load_clcbs_instance, read_clcbs_config
    from pushr.planning.clcbs import PlanningFailed
    from pushr.planning.navigation import clcbs_statistics, plan_navigation, planner_config, schedule_yaml_text
    from pushr.planning.plan_file import plan_from_result
    from pushr.util.atomic import check_writable, write_text

    if args.clcbs_config is None:
        raise FieldError("--clcbs-config", f"required: '{args.scenario}' is a CL-CBS instance")
    for flag, value in (("--mu", args.mu), ("--steer-push", args.steer_push), ("--png", args.png)):
        if value is not None:
            raise FieldError(flag, "does not apply to a CL-CBS instance (navigation only)")
    if args.batch_size < 1:
        raise FieldError("--batch-size", f"must be >= 1, got {args.batch_size}")
    config = read_clcbs_config(args.clcbs_config)
    scenario = load_clcbs_instance(args.scenario, config)
    for flag, path in (("--out", args.out), ("--schedule-yaml", args.schedule_yaml)):
        if path is not None:
            check_writable(path, flag)  # before the search, not after it
    from pushr.planning.kernels import load_kernels

    kernel_load_s = load_kernels()  # the program starting, not planning (module docstring of kernels)
    started = time.perf_counter()
    try:
        result, guarantee, mode = plan_navigation(
            scenario, planner_config(config), args.time_limit, args.mode, args.batch_size
        )
    except PlanningFailed as exc:
        summary = {
            "instance": args.scenario,
            "agents": len(scenario.robots),
            "success": False,
            "reason": str(exc),
            "runtime_s": time.perf_counter() - started,  # the time limit holds: this is within 1 s of it
            "mode": args.mode,
            "kernel_load_s": kernel_load_s,
        }
        if args.json:
            print_json(summary)
        else:
            print(f"{scenario.name}: no plan: {exc}")
        return 1
    stats = clcbs_statistics(result, config)
    outputs = {}
    if args.out is not None:
        plan_from_result(result).save(args.out, field="--out")
        outputs["plan"] = str(Path(args.out))
    if args.schedule_yaml is not None:
        text = schedule_yaml_text(result, {**stats, "runtime": result.runtime_s})
        write_text(args.schedule_yaml, text, field="--schedule-yaml")
        outputs["schedule_yaml"] = str(Path(args.schedule_yaml))
    summary = {
        "instance": args.scenario,
        "agents": len(scenario.robots),
        "success": True,
        "runtime_s": result.runtime_s,
        **stats,
        "makespan_steps": result.makespan_steps,
        "mode": mode,
        "complete": guarantee.complete,
        "suboptimality_bound": guarantee.suboptimality,
        "high_level_expanded": result.high_level_expanded,
        "low_level_expanded": result.low_level_expanded,
        "refined": result.refined,
        "kernel_load_s": kernel_load_s,
        "outputs": outputs,
    }
    if args.json:
        print_json(summary)
    else:
        print(
            f"{scenario.name}: {len(scenario.robots)} agents, makespan {stats['makespan']:.2f}, flowtime "
            f"{stats['flowtime']:.2f}, cost {stats['cost']:.2f} (CL-CBS's units, m); planned in "
            f"{result.runtime_s:.3f} s ({mode})"
        )
        if outputs:
            print("wrote " + ", ".join(outputs.values()))
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    from pushr.api import check_plan

    checked = check_plan(args.plan)  # a broken format is reported as violations
    if args.json:
        print_json({"plan": args.plan, **checked.to_dict()})
    elif not checked.valid:
        print(f"{args.plan}: INVALID, {len(checked.violations)} violation(s)")
        print(checked.summary())
    else:
        robots = checked.document.get("robots", {})
        print(f"{args.plan}: valid ({len(robots)} robots, {len(next(iter(robots.values()))['states'])} states)")
    return 0 if checked.valid else 1
