"""``pushr experiment run`` (trials of a config into the results store) and ``pushr experiment tables``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from pushr.cli.common import add_json_flag, add_selection_flags, flags_for, print_json
from pushr.util import interrupt

DEFAULT_DB = "results.sqlite"


def _built_in_configs() -> str:
    import experiments  # the package only: its configs folder (the wheel carries it)

    return ", ".join(sorted(p.stem for p in (Path(experiments.__file__).parent / "configs").glob("*.yaml")))


_BUILT_IN = _built_in_configs()


def register(groups: Any) -> None:
    group = groups.add_parser("experiment", help="run experiments (many trials) into a results store; print tables")
    commands = group.add_subparsers(title="commands", metavar="COMMAND", parser_class=type(group))
    commands.required = True

    p = commands.add_parser(
        "run",
        help="run every trial of an experiment config not yet in the database (resumable)",
        description=f"Run the trials of CONFIG (a file, or a built-in config: {_BUILT_IN}) on a "
        "process pool or a Ray cluster, storing each as it finishes. Re-running the same command resumes and "
        "never stores a trial twice; Ctrl-C, SIGTERM or a kill loses only the trials in flight (the workers stop with "
        "the run). Progress goes to stderr: a bar on a terminal, else a line every 10 s (PUSHR_PROGRESS_SECONDS).",
        epilog="Exit status: 0 when the trials ran (failed trials are results), 2 for bad input, 130 after Ctrl-C, "
        "143 after SIGTERM.",
    )
    p.add_argument("config", metavar="CONFIG", help=f"experiment config YAML, or: {_BUILT_IN}")
    p.add_argument("--trials", type=int, metavar="N", help="trials per (system, scenario) instead of the config's")
    p.add_argument("--systems", metavar="A,B", help="only these of the config's systems (same trials, same store)")
    p.add_argument("--scenarios", metavar="A,B", help="only these of the config's scenarios (same trials, same store)")
    p.add_argument("--workers", type=int, metavar="N", help="processes (local) or CPUs (local Ray); default all")
    p.add_argument("--backend", default="local", choices=("local", "ray"), help="local process pool (default) or Ray")
    p.add_argument("--ray-address", metavar="ADDR", help="an existing Ray cluster (default: start a local one)")
    p.add_argument("--db", default=DEFAULT_DB, metavar="RESULTS.sqlite", help=f"results store (default {DEFAULT_DB})")
    p.add_argument("--no-progress", action="store_true", help="no progress on stderr (bar or lines)")
    add_json_flag(p)
    p.set_defaults(handler=cmd_run)

    t = commands.add_parser(
        "tables",
        help="the paper's three tables (success, makespan, minimum distance) with the paper's values beside",
        description="The three tables, n per cell. Trials of different settings (plant, overrides: the config "
        "hash) are never averaged together: each setting gets its own block of tables, its setting in the "
        "captions; the paper's values stand only beside cells run with the paper's settings (the built-in "
        "ablation configs). --config, --config-hash and --where choose trials (all must hold).",
    )
    t.add_argument("--db", default=DEFAULT_DB, metavar="RESULTS.sqlite", help=f"results store (default {DEFAULT_DB})")
    t.add_argument("--format", default="markdown", choices=("markdown", "latex", "csv"), help="(default markdown)")
    t.add_argument("--config", metavar="CONFIG", help="only this config's trials (systems, scenarios, seeds)")
    t.add_argument(
        "--sweep",
        nargs="?",
        const="",
        metavar="FIELD,...",
        help="instead of the per-setting tables, one table of a study's cells: a row per (swept fields' values, "
        "scenario, system) with n, the success rate and its Wilson 95%% interval, the mean block error (m) and its "
        "standard error. The swept fields: these first (e.g. plant,delay_steps,sim_mu; default: --config's grid "
        "keys), then every other field the trials' settings differ in",
    )
    add_selection_flags(t)
    add_json_flag(t)
    t.set_defaults(handler=cmd_tables)


def _names(text: str | None) -> list[str] | None:
    """A comma-separated list flag (None: not given)."""
    return None if text is None else [n.strip() for n in text.split(",") if n.strip()]


# What pushr.api.run_experiment names by its keywords, as this command's flags.
RUN_FLAGS = {
    "systems": "--systems",
    "scenarios": "--scenarios",
    "workers": "--workers",
    "backend": "--backend",
    "trials": "--trials",
    "ray_address": "--ray-address",
    "db": "--db",
}
# ... and pushr.api.experiment_tables (a config's own fields, ConfigError, are left as they are).
TABLES_FLAGS = {"db": "--db", "where": "--where", "config_hash": "--config-hash", "sweep": "--sweep"}


def cmd_run(args: argparse.Namespace) -> int:
    from pushr.api import load_config, run_experiment

    config = load_config(args.config)  # before the flags: its own fields are named as in the file
    try:
        with flags_for(RUN_FLAGS):
            summary = run_experiment(
                config,
                args.db,
                trials=args.trials,
                systems=_names(args.systems),
                scenarios=_names(args.scenarios),
                workers=args.workers,
                backend=args.backend,
                ray_address=args.ray_address,
                progress=not args.no_progress,
            )
    except KeyboardInterrupt as exc:
        print(
            f"pushr: interrupted; the finished trials are in {args.db}: run the same command to resume", file=sys.stderr
        )
        return interrupt.exit_code(exc)
    if args.json:
        print_json(summary.as_dict())
        return 0
    print(
        f"{summary.config}: {summary.ran} trials run now ({summary.failures} failed), {summary.already_done} "
        f"already in {summary.db}, {summary.total} in the config; {summary.wall_s:.1f} s on {summary.workers} "
        f"{'workers' if summary.backend == 'local' else 'Ray CPUs'}"
    )
    return 0


def cmd_tables(args: argparse.Namespace) -> int:
    from experiments.config import ConfigError
    from pushr.api import experiment_tables

    sweep: bool | list[str] = False if args.sweep is None else (_names(args.sweep) or True)
    with flags_for(TABLES_FLAGS, skip=(ConfigError,)):
        tables = experiment_tables(
            args.db, config=args.config or None, config_hash=args.config_hash, where=args.where, sweep=sweep
        )
    if args.json:
        print_json(tables.records)
        return 0
    sys.stdout.write(tables.render(args.format))
    return 0
