"""``pushr figures``: the paper's figures and tables from the results store (``paper_figures``)."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from pushr.cli.common import add_json_flag, add_selection_flags, print_json
from pushr.util import interrupt
from pushr.util.errors import FieldError

DEFAULT_OUT = "figures"
NAMES = (
    "architecture, scenarios, pushing, ta_quality, ta_simplify, tables, lab, ablation, recovery, robustness, solvers"
)


def register(groups: Any) -> None:
    p = groups.add_parser(
        "figures",
        help="regenerate the paper's figures and tables (PNG and PDF) from a results store",
        description=f"Write the paper's figures ({NAMES}) into DIR, each as PNG and PDF; the tables as Markdown and "
        "LaTeX with the best value per column in bold. tables, ablation and robustness need --db (pushr experiment "
        "run writes one), lab needs --lab-db, solvers --bench; without them those figures are skipped. tables and "
        "ablation draw trials of one setting (plant and overrides): a --db holding several is refused unless "
        "--where, --config-hash or --config chooses one. robustness draws a friction-mismatch study's trials (the "
        "config robustness, or --config), one figure per plant and actuation delay. "
        "ta_quality and ta_simplify plan all 24 assignments of S4.b (about 40 s on one core). "
        "Progress goes to stderr: a bar on a terminal, else a line every 10 s (PUSHR_PROGRESS_SECONDS). Ctrl-C or "
        "SIGTERM stops it at once; the figures written are kept and it prints the --only that finishes the rest.",
        epilog="Exit status: 0 when done, 2 for bad input, 130 after Ctrl-C, 143 after SIGTERM.",
    )
    p.add_argument("--db", metavar="RESULTS.sqlite", help="results store of the ablation (pushr experiment run)")
    p.add_argument("--lab-db", metavar="LAB.sqlite", help="results store of lab trials (hardware_io)")
    p.add_argument("--bench", metavar="BENCH.json", help="rows of pushr mpc bench --json, for the solvers figure")
    p.add_argument(
        "--config",
        metavar="CONFIG",
        help="only this experiment config's trials of --db (its cases, systems, scenarios, seeds); the study the "
        "robustness figure draws (default: the built-in robustness config)",
    )
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help=f"output directory (default {DEFAULT_OUT})")
    p.add_argument("--only", metavar="NAME,...", help="only these figures (then a missing database is an error)")
    p.add_argument("--mu", type=float, default=0.25, help="friction of the pushing figure (default 0.25)")
    p.add_argument("--dpi", type=int, default=150, help="resolution of the PNGs (default 150)")
    p.add_argument("--workers", type=int, metavar="N", help="processes planning S4.b's assignments (default all)")
    add_selection_flags(p)  # of --db's trials
    p.add_argument("--no-progress", action="store_true", help="no progress on stderr (bar or lines)")
    add_json_flag(p)
    p.set_defaults(handler=cmd_figures)


def cmd_figures(args: argparse.Namespace) -> int:
    import os

    from experiments.settings import Selection
    from paper_figures.build import FigureOutput, build, parse_only

    names = parse_only(args.only)
    selection = Selection.from_flags(args.config_hash, args.where)
    if selection and args.db is None:
        raise FieldError("--where" if args.where else "--config-hash", "chooses trials of --db: give --db FILE")
    config = None
    if args.config is not None:
        from experiments.config import load_config

        if args.db is None:
            raise FieldError("--config", "chooses trials of --db: give --db FILE")
        config = load_config(args.config)
    if not (math.isfinite(args.mu) and args.mu > 0.0):
        raise FieldError("--mu", f"must be a number > 0, got {args.mu}")
    if not 10 <= args.dpi <= 1200:
        raise FieldError("--dpi", f"must be within 10..1200, got {args.dpi}")
    if args.workers is not None and args.workers < 1:
        raise FieldError("--workers", f"must be >= 1, got {args.workers}")

    finished: list[str] = []

    def report(output: FigureOutput) -> None:
        finished.append(output.name)
        if args.json:
            return
        if output.skipped is not None:
            print(f"{output.name}: skipped: {output.skipped}", flush=True)
        else:
            print(f"{output.name}: {', '.join(output.files)}", flush=True)

    try:
        outputs = build(
            args.out,
            names,
            db=args.db,
            lab_db=args.lab_db,
            mu=args.mu,
            dpi=args.dpi,
            workers=args.workers or os.cpu_count() or 1,
            progress=not args.no_progress,
            explicit=args.only is not None,
            on_figure=report,
            selection=selection,
            bench=args.bench,
            config=config,
        )
    except KeyboardInterrupt as exc:
        # every file is written atomically: the figures finished so far are complete, the rest not begun
        rest = [n for n in names if n not in finished]
        done = f"the figures finished ({', '.join(finished)}) are in {args.out}" if finished else "no figure finished"
        print(
            f"pushr: interrupted; {done}; to finish, run the same command with --only {','.join(rest)}",
            file=sys.stderr,
        )
        return interrupt.exit_code(exc)
    if args.json:
        print_json({"out": args.out, "figures": [o.as_dict() for o in outputs]})
    return 0
