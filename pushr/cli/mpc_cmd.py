"""``pushr mpc compare`` (controllers closed loop on a scenario's plan), ``pushr mpc compare-push`` (whole trials,
the clip against the pushing NMPC) -- both experiments of :mod:`experiments.studies`, stored in the results store
and resumed from it -- and ``pushr mpc bench`` (solve times)."""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from typing import Any

from pushr.cli.common import add_json_flag, add_scenario_argument, finite_float, print_json
from pushr.control.params import NLP_SOLVERS
from pushr.util import interrupt
from pushr.util.errors import FieldError
from pushr.util.progress import Progress

DEFAULT_COMPARE = "sampling,nmpc,ltv,gp,nhttc"
DEFAULT_BENCH = "sampling,gp,nmpc,ltv,ltv-cvxpy,nhttc"
PUSH_COMPARE = "sampling,pushing-nmpc"  # experiments.studies.push_compare.PUSH_CONTROLLERS (not imported: fast --help)
# The compare commands' store: apart from pushr experiment run's results.sqlite, so a comparison does not add
# settings to the ablation's figures; the same format (experiments/store.py).
STUDY_DB = "studies.sqlite"
DEFAULT_D_SAFE = 0.4  # m: compare-push's NMPC distance between body centres (docs/mpc.md: 0.6 fails S4.b)


def _add_run_flags(parser: argparse.ArgumentParser) -> None:
    """What the two comparisons share at the end of their flags: the store, progress and ``--json``."""
    _add_store_flags(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress on stderr (bar or lines)")
    add_json_flag(parser)


def _add_store_flags(p: argparse.ArgumentParser) -> None:
    """--db and the runner's --workers, --backend, --ray-address (as ``pushr experiment run``'s)."""
    p.add_argument(
        "--db",
        default=STUDY_DB,
        metavar="RESULTS.sqlite",
        help=f"results store the runs go to and are reused from (default {STUDY_DB}; pushr experiment tables reads it)",
    )
    p.add_argument("--workers", type=int, default=1, metavar="N", help="processes (local) or CPUs (local Ray) (1)")
    p.add_argument("--backend", default="local", choices=("local", "ray"), help="local process pool (default) or Ray")
    p.add_argument("--ray-address", metavar="ADDR", help="an existing Ray cluster (default: start a local one)")


def register(groups: Any) -> None:
    group = groups.add_parser("mpc", help="compare controllers closed loop; benchmark their solve times")
    commands = group.add_subparsers(title="commands", metavar="COMMAND", parser_class=type(group))
    commands.required = True

    p = commands.add_parser(
        "compare",
        help="run controllers closed loop on a scenario's plan (kinematic plant, noise, 1-step delay)",
        description="Plan SCENARIO (ECBS-TA + CL-CBS, or take --plan), then run each controller on every robot "
        "against a seeded kinematic plant and report tracking, timing, distance and solve-time figures. Each run "
        "is stored in --db as it finishes and reused from there (an experiment: pushr experiment tables reads it; "
        "delete the store or choose another --db to measure again). Ctrl-C, SIGTERM or a kill stops it at once; "
        "it prints the controllers that finished (and writes their --csv rows), and the same command resumes.",
        epilog="Exit status: 0 when done, 2 for bad input, 130 after Ctrl-C, 143 after SIGTERM.",
    )
    add_scenario_argument(p)
    p.add_argument(
        "--controllers",
        default=DEFAULT_COMPARE,
        metavar="LIST",
        help=f"comma-separated: sampling, gp, nmpc, pushing-nmpc, ltv, ltv-cvxpy, nhttc (default {DEFAULT_COMPARE})",
    )
    p.add_argument("--seeds", type=int, default=5, metavar="N", help="plant seeds 0..N-1 per controller (5)")
    p.add_argument("--csv", metavar="OUT.csv", help="also write one row per controller and seed")
    p.add_argument("--plan", metavar="PLAN.json", help="use this plan (pushr plan --out) instead of planning")
    p.add_argument("--settle", type=finite_float, default=3.0, metavar="S", help="run past the makespan (3 s)")
    p.add_argument("--no-noise", action="store_true", help="a noise-free plant (the delay stays)")
    p.add_argument("--delay-steps", type=int, default=1, metavar="K", help="actuation delay in periods (1)")
    p.add_argument(
        "--hold",
        action="append",
        default=[],
        metavar="ROBOT:S",
        help="hold ROBOT stopped for S seconds at the start, unknown to its controller (repeatable): it runs late",
    )
    _add_solver_flag(p)
    _add_run_flags(p)
    p.set_defaults(handler=cmd_compare)

    c = commands.add_parser(
        "compare-push",
        help="the paper's clipped sampling MPC against the pushing-aware NMPC on whole trials, with model mismatch",
        description="Run SCENARIO with the PuSHR pipeline (ECBS-TA, CL-CBS) once per seed and controller, the "
        "blocks' friction in the simulator set to --sim-mu while the pushing NMPC assumes --assumed-mu; report per "
        "controller and simulator friction: success, block final error (mean/max), block slip along the bumper "
        "(max), lost blocks, makespan and solve time per call. Seeds share one plan across controllers. Each "
        "trial is stored in --db as it finishes and reused from there (an experiment: pushr experiment tables reads "
        "it), so the same command resumes after Ctrl-C, SIGTERM or a kill.",
        epilog="Exit status: 0 when the trials ran (failed trials are results), 2 for bad input, 130 after Ctrl-C, "
        "143 after SIGTERM (the same command resumes).",
    )
    add_scenario_argument(c)
    c.add_argument(
        "--controllers",
        default=PUSH_COMPARE,
        metavar="LIST",
        help=f"comma-separated controller names (default {PUSH_COMPARE}; nmpc or gp may be added)",
    )
    c.add_argument(
        "--sim-mu",
        default="0.25",
        metavar="MU[,MU...]",
        help="the simulator's bumper-block friction; a comma-separated list runs each (model mismatch: lower than "
        "--assumed-mu) (default 0.25)",
    )
    c.add_argument(
        "--assumed-mu", type=finite_float, default=0.25, metavar="MU", help="the friction the NMPC assumes (0.25)"
    )
    c.add_argument("--seeds", type=int, default=10, metavar="N", help="seeds 0..N-1 (default 10)")
    c.add_argument("--sim", default="kinematic", help="kinematic (default: quasistatic blocks) or pybullet")
    c.add_argument(
        "--clip",
        type=finite_float,
        metavar="RAD",
        help="the sampling MPC's pushing steering clip (default: the plan's push limit, the paper's 0.17 rad)",
    )
    c.add_argument(
        "--plan-steer",
        type=finite_float,
        metavar="RAD",
        help="the planner's push steering limit: how tight the planned push turns are (default 0.17 rad)",
    )
    c.add_argument(
        "--trust-plan",
        action="store_true",
        help="run the NMPCs without their collision constraints: they trust the plan's separation, as the "
        "sampling MPC with the paper's weights does",
    )
    c.add_argument(
        "--d-safe",
        type=finite_float,
        metavar="M",
        help=f"the NMPCs' distance kept between body centres (default {DEFAULT_D_SAFE:g} m, which the plans' "
        "side-by-side passes leave; the controllers' own 0.6 m makes pushing-nmpc swerve off S4.b's plan: 1/10)",
    )
    _add_solver_flag(c)
    c.add_argument(
        "--runs",
        metavar="RUNS.jsonl",
        help="also append one JSON record per trial run to this file (the trials are stored, and reused, in --db)",
    )
    _add_run_flags(c)
    c.set_defaults(handler=cmd_compare_push)

    b = commands.add_parser(
        "bench",
        help="per-call solve time of each controller on a fixed 4-robot situation (3 neighbours each)",
    )
    b.add_argument("--controllers", default=DEFAULT_BENCH, metavar="LIST", help=f"(default {DEFAULT_BENCH})")
    b.add_argument("--duration", type=finite_float, default=4.0, metavar="S", help="seconds of calls at 50 Hz (4)")
    b.add_argument(
        "--solvers",
        metavar="LIST",
        help="comma-separated NLP solvers for the NMPCs (ipopt, sqp, sqp-rti): one row each, with the command's "
        "difference from IPOPT's on the same calls (default: each controller's own solver, IPOPT)",
    )
    add_json_flag(b)
    b.set_defaults(handler=cmd_bench)


def _plan(args: argparse.Namespace) -> dict[str, Any]:
    from pushr.models.scenario_io import load_scenario

    scenario = load_scenario(args.scenario)
    if args.plan:
        from pushr.planning.check import check_plan
        from pushr.planning.plan import read_document

        plan = read_document(args.plan)
        problems = check_plan(plan)
        if problems:
            raise FieldError("--plan", f"{args.plan} is not a valid plan: {problems[0].message}")
        if plan["scenario"]["name"] != scenario.name:
            raise FieldError("--plan", f"the plan is for scenario '{plan['scenario']['name']}', not '{scenario.name}'")
        return plan
    from pushr.planning.pipeline import plan_document

    return plan_document(scenario)


def _holds(items: list[str], plan: dict[str, Any]) -> dict[str, float]:
    """``--hold ROBOT:S`` values, checked against the plan's robots."""
    out: dict[str, float] = {}
    for item in items:
        robot, sep, seconds = item.rpartition(":")
        if not sep or not robot:
            raise FieldError("--hold", f"expected ROBOT:SECONDS, got {item!r}")
        if robot not in plan["robots"]:
            raise FieldError("--hold", f"no robot {robot!r} in the plan (robots: {', '.join(plan['robots'])})")
        try:
            value = float(seconds)
        except ValueError:
            raise FieldError("--hold", f"expected a number of seconds after ':', got {seconds!r}") from None
        if not (math.isfinite(value) and value >= 0.0):
            raise FieldError("--hold", f"seconds must be >= 0, got {seconds!r}")
        out[robot] = value
    return out


def _write_csv(path: str, rows: list[dict[str, Any]], keys: tuple[str, ...]) -> None:
    from pushr.util.atomic import write_text

    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=["scenario", *keys], extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    write_text(path, buffer.getvalue(), field="--csv")


def _add_solver_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--solver",
        metavar="NAME",
        help=f"the NLP solver of the NMPCs (nmpc, pushing-nmpc): {', '.join(NLP_SOLVERS)} (docs/mpc.md); "
        "default: theirs",
    )


def _check_solver(name: str | None, flag: str = "--solver") -> None:
    if name is not None and name not in NLP_SOLVERS:
        raise FieldError(flag, f"unknown solver {name!r}; choose from {', '.join(NLP_SOLVERS)}")


def cmd_compare(args: argparse.Namespace) -> int:
    from pushr.control.factory import parse_controller_list

    names = parse_controller_list(args.controllers)
    _check_solver(args.solver)
    if args.seeds < 1:
        raise FieldError("--seeds", f"must be >= 1, got {args.seeds}")
    if args.settle < 0:
        raise FieldError("--settle", f"must be >= 0 s, got {args.settle:g}")
    if args.delay_steps < 0:
        raise FieldError("--delay-steps", f"must be >= 0, got {args.delay_steps}")
    from experiments.studies.tracking import compare_controllers, summarize
    from experiments.studies.tracking_trial import RUN_KEYS, plan_sha

    plan = _plan(args)
    hold = _holds(args.hold, plan)
    scenario = plan["scenario"]["name"]
    steps = int(round((max(s["t"] for r in plan["robots"].values() for s in r["states"]) + args.settle) * 50))
    runs_total = len(names) * args.seeds
    bar = Progress(steps * runs_total, "step", "mpc compare", not args.no_progress, note=f"0/{runs_total} runs done")
    sha = plan_sha(plan)
    finished: list[Any] = []

    def on_run(result: Any, reused: bool) -> None:
        finished.append(result)
        again = " (reused)" if reused else ""
        bar.set_note(f"{len(finished)}/{runs_total} runs done, last {result.controller} seed {result.seed}{again}")
        bar.update(steps)

    def run_rows(runs: list[Any]) -> list[dict[str, Any]]:
        ordered = sorted(runs, key=lambda r: (names.index(r.controller), r.seed))
        return [{"scenario": scenario, **r.row(sha)} for r in ordered]

    try:
        with bar:
            rows, runs = compare_controllers(
                args.scenario,
                plan,
                names,
                args.seeds,
                args.db,
                given=bool(args.plan),
                settle_s=args.settle,
                noise_scale=0.0 if args.no_noise else 1.0,
                delay_steps=args.delay_steps,
                hold=hold,
                on_run=on_run,
                workers=args.workers,
                backend=args.backend,
                ray_address=args.ray_address,
                solver=args.solver,
            )
    except KeyboardInterrupt as exc:
        # keep what finished: the rows of the controllers whose every seed ran, and every finished run's CSV row
        complete = [n for n in names if sum(r.controller == n for r in finished) == args.seeds]
        rest = [n for n in names if n not in complete]
        if args.csv and finished:
            _write_csv(args.csv, run_rows(finished), RUN_KEYS)
        if complete:
            partial = [summarize([r for r in finished if r.controller == n]) | {"scenario": scenario} for n in complete]
            if args.json:
                print_json(partial)
            else:
                _print_compare(partial, plan, scenario, args.seeds)
        kept = f"{len(finished)}/{runs_total} runs finished"
        if args.csv and finished:
            kept += f" (their rows are in {args.csv})"
        print(
            f"pushr: interrupted; {kept}; to finish, run the same command with --controllers {','.join(rest)}"
            + (" and another --csv" if args.csv and finished else "")
            + f" (the finished runs are stored in {args.db}: the same command resumes)",
            file=sys.stderr,
        )
        return interrupt.exit_code(exc)
    if args.csv:
        _write_csv(args.csv, run_rows(runs), RUN_KEYS)
    for row in rows:
        row["scenario"] = scenario
    if args.json:
        print_json(rows)
        return 0
    _print_compare(rows, plan, scenario, args.seeds)
    if args.csv:
        print(f"wrote {args.csv}")
    return 0


def _print_compare(rows: list[dict[str, Any]], plan: dict[str, Any], scenario: str, seeds: int) -> None:
    makespan = plan["statistics"].get("makespan_s", float("nan"))
    print(f"{scenario}: {len(plan['robots'])} robots, makespan {makespan:.1f} s, {seeds} seed(s) per controller")
    header = (
        f"{'controller':<10} {'cte mean':>9} {'cte max':>8} {'time err':>9} {'min dist':>9} "
        f"{'solve med':>10} {'p95':>7} {'max':>7} {'contact':>8} {'warm-up':>8}"
    )
    print(header)
    for r in rows:
        print(
            f"{r['controller']:<10} {100 * r['cte_mean_m']:7.2f}cm {100 * r['cte_max_m']:6.1f}cm "
            f"{r['time_err_mean_s']:8.2f}s {_m(r['min_dist_m'])} {r['solve_ms_median']:8.2f}ms "
            f"{r['solve_ms_p95']:5.1f}ms {r['solve_ms_max']:5.0f}ms "
            f"{r['contacts_reached']:>4}/{r['contacts_total']:<3} {r['warmup_ms_max']:6.0f}ms"
        )


def _mu_list(text: str) -> list[float]:
    values = []
    for part in text.split(","):
        try:
            value = float(part)
        except ValueError:
            raise FieldError("--sim-mu", f"expected numbers separated by commas, got {part.strip()!r}") from None
        if not (math.isfinite(value) and value > 0.0):
            raise FieldError("--sim-mu", f"a friction must be > 0, got {part.strip()!r}")
        values.append(value)
    return list(dict.fromkeys(values))


def cmd_compare_push(args: argparse.Namespace) -> int:
    from pathlib import Path

    from experiments.studies import push_compare
    from pushr.control.factory import parse_controller_list
    from pushr.models.scenario_io import load_scenario
    from pushr.trial.run import SIMS

    names = parse_controller_list(args.controllers)
    push_compare.check_controllers(names)
    _check_solver(args.solver)
    sim_mus = _mu_list(args.sim_mu)
    if not (math.isfinite(args.assumed_mu) and args.assumed_mu > 0.0):
        raise FieldError("--assumed-mu", f"must be > 0, got {args.assumed_mu:g}")
    if args.seeds < 1:
        raise FieldError("--seeds", f"must be >= 1, got {args.seeds}")
    if args.sim not in SIMS:
        raise FieldError("--sim", f"unknown simulator {args.sim!r}; choose from {', '.join(SIMS)}")
    from pushr.models.car import CarParams

    steer_max = CarParams().steer_max
    for flag, value in (("--clip", args.clip), ("--plan-steer", args.plan_steer)):
        if value is not None and not (0.0 < value <= steer_max):
            raise FieldError(flag, f"must be in (0, {steer_max:g}] rad, got {value:g}")
    if args.d_safe is not None and not args.d_safe > 0.0:
        raise FieldError("--d-safe", f"must be > 0 m, got {args.d_safe:g}")
    if args.d_safe is not None and args.trust_plan:
        raise FieldError("--d-safe", "has no effect with --trust-plan (no collision constraints)")
    scenario = load_scenario(args.scenario)
    runs_path = Path(args.runs) if args.runs else None
    if runs_path is not None and runs_path.is_dir():
        raise FieldError("--runs", f"{runs_path} is a directory")

    d_safe = None if args.trust_plan else (args.d_safe if args.d_safe is not None else DEFAULT_D_SAFE)
    total = args.seeds * len(sim_mus) * len(names)
    bar = Progress(total, "trial", "mpc compare-push", not args.no_progress, count_failures=True)

    def on_trial(run: Any, reused: bool) -> None:
        note = f"{run.controller} mu {run.sim_mu:g} seed {run.seed}{' (reused)' if reused else ''}"
        bar.update(1, failed=not run.success, note=note)

    try:
        with bar:
            rows, _ = push_compare.compare_push(
                args.scenario,
                names,
                sim_mus,
                args.assumed_mu,
                args.seeds,
                args.db,
                args.sim,
                args.clip,
                args.plan_steer,
                runs_path,
                on_trial,
                avoidance=not args.trust_plan,
                d_safe=d_safe,
                workers=args.workers,
                backend=args.backend,
                ray_address=args.ray_address,
                solver=args.solver,
            )
    except KeyboardInterrupt as exc:
        also = f" (and their records in {runs_path})" if runs_path is not None else ""
        how = f"the {bar.done} finished trials are in {args.db}{also}: run the same command to resume"
        print(f"pushr: interrupted; {how}", file=sys.stderr)
        return interrupt.exit_code(exc)
    if args.json:
        print_json(rows)
        return 0
    first = rows[0]
    clip = f"{args.clip:g} rad" if args.clip is not None else f"the plan's {first['plan_steer_rad']:g} rad"
    print(
        f"{scenario.name}, {args.sim} simulator, {args.seeds} seed(s): the NMPC assumes mu {args.assumed_mu:g}, "
        f"the sampling MPC clips at {clip}"
        + ("; the NMPCs trust the plan (no collision constraints)" if args.trust_plan else "")
        + (f"; the NMPCs keep {d_safe:g} m between body centres" if d_safe is not None else "")
    )
    print(
        f"{'controller':<13} {'sim mu':>6} {'success':>8} {'err mean':>9} {'err max':>8} {'slip max':>9} "
        f"{'lost':>5} {'makespan':>9} {'solve med':>10} {'p95':>7} {'push med':>9}"
    )
    for r in rows:
        print(
            f"{r['controller']:<13} {r['sim_mu']:6.2f} {r['successes']:>4}/{r['seeds']:<3} "
            f"{_cm(r['block_error_mean_m']):>9} {_cm(r['block_error_max_m']):>8} {_cm(r['slip_max_m']):>9} "
            f"{r['blocks_lost']:>5} {_s(r['makespan_mean_s']):>9} {_ms(r['solve_ms_median']):>10} "
            f"{_ms(r['solve_ms_p95']):>7} {_ms(r['solve_ms_push_median']):>9}"
        )
        if r["failures"]:
            print(f"{'':<13} failures: " + ", ".join(f"{k} {v}" for k, v in sorted(r["failures"].items())))
    print(f"trials in {args.db}" + (f" and {runs_path}" if runs_path is not None else ""))
    return 0


def _cm(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.1f}cm"


def _s(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}s"


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}ms"


def _m(value: float | None) -> str:
    return f"{value:8.2f}m" if value is not None and math.isfinite(value) else f"{'-':>9}"


def cmd_bench(args: argparse.Namespace) -> int:
    from experiments.studies.bench import bench_controllers
    from pushr.control.factory import parse_controller_list

    names = parse_controller_list(args.controllers)
    if args.duration <= 0:
        raise FieldError("--duration", f"must be > 0 s, got {args.duration:g}")
    solvers = [x.strip() for x in args.solvers.split(",")] if args.solvers else []
    for solver in solvers:
        _check_solver(solver, "--solvers")
    rows = bench_controllers(names, args.duration, solvers=solvers)
    if args.json:
        print_json(rows)
        return 0
    print(f"solve time per call, 4 robots with 3 neighbours each, {args.duration:g} s at 50 Hz")
    extra = f" {'dv med':>8} {'dv p95':>8} {'dsteer med':>10} {'p95':>8}" if solvers else ""
    print(f"{'controller':<22} {'median':>9} {'p95':>9} {'max':>9} {'warm-up':>9}{extra}")
    for r in rows:
        label = r["controller"] + (f" ({r['solver']})" if "solver" in r else "")
        accuracy = ""
        if "solver" in r:
            accuracy = f" {r['dv_median']:8.4f} {r['dv_p95']:8.4f} {r['dsteer_median']:10.4f} {r['dsteer_p95']:8.4f}"
        print(
            f"{label:<22} {r['solve_ms_median']:7.3f}ms {r['solve_ms_p95']:7.3f}ms {r['solve_ms_max']:7.2f}ms"
            f" {r['warmup_ms']:7.0f}ms{accuracy}"
        )
    if solvers:
        print("dv (m/s), dsteer (rad): |command - IPOPT's command| on the same observation, per call")
    return 0
