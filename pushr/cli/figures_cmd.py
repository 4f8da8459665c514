"""``pushr figures``: the paper's figures and tables from the results store (``paper_figures``)."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from pushr.cli.common import add_json_flag, add_selection_flags, flags_for, print_json
from pushr.util import interrupt

if TYPE_CHECKING:
    from paper_figures.build import FigureOutput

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


# What pushr.api.figures names by its keywords, as this command's flags (a config's own fields, ConfigError, are
# left as they are).
FIGURES_FLAGS = {
    "only": "--only",
    "where": "--where",
    "config_hash": "--config-hash",
    "config": "--config",
    "mu": "--mu",
    "dpi": "--dpi",
    "workers": "--workers",
    "db": "--db",
    "lab_db": "--lab-db",
    "bench": "--bench",
    "out": "--out",
}


def cmd_figures(args: argparse.Namespace) -> int:
    from experiments.config import ConfigError
    from pushr.api import FIGURE_NAMES, figures

    only = None if args.only is None else [n.strip() for n in args.only.split(",") if n.strip()]
    names = [n for n in FIGURE_NAMES if only is None or n in only]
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
        with flags_for(FIGURES_FLAGS, skip=(ConfigError,)):
            outputs = figures(
                args.out,
                only,
                db=args.db,
                lab_db=args.lab_db,
                bench=args.bench,
                config=args.config,
                config_hash=args.config_hash,
                where=args.where,
                mu=args.mu,
                dpi=args.dpi,
                workers=args.workers,
                progress=not args.no_progress,
                on_figure=report,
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
