"""``pushr demo``: the README's main job: the full system on the built-in scenario S4.a (or ``--scenario``).

Runs system ``pushr`` (ECBS-TA, CL-CBS, the sampling MPC) on S4.a in the kinematic plant with seed 0 -- the
same trial as ``pushr run S4.a --png ... --gif ...`` -- prints its metrics, and writes into ``--out``: the
scenario, the trial's picture (planned and executed paths, block traces, final positions) and its animation.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pushr.cli.common import add_json_flag, flags_for, print_json

DEMO_SCENARIO = "S4.a"
DEMO_SYSTEM = "pushr"
DEMO_SEED = 0


def register(groups: Any) -> None:
    p = groups.add_parser(
        "demo",
        help=f"run the system on the built-in scenario {DEMO_SCENARIO} (or --scenario) and write pictures",
        description=f"Run system '{DEMO_SYSTEM}' on {DEMO_SCENARIO} (or --scenario) in the kinematic plant (seed "
        f"{DEMO_SEED}), print the trial's metrics and write the scenario, the trial's picture and its animation "
        "into DIR.",
    )
    p.add_argument("--out", default="pushr-demo", metavar="DIR", help="folder for the outputs (default: ./pushr-demo)")
    p.add_argument(
        "--scenario",
        default=DEMO_SCENARIO,
        metavar="SCENARIO",
        help=f"the scenario: a built-in name or a scenario file (default {DEMO_SCENARIO})",
    )
    p.add_argument(
        "--assignment",
        choices=("ecbs-ta", "manual", "fixed"),
        help="replace the system's task assignment (fixed: the scenario's own, for large instances)",
    )
    p.add_argument(
        "--no-recovery",
        action="store_true",
        help="run the plan open-loop (no supervisor repairing it; default: recovery on, docs/recovery.md)",
    )
    add_json_flag(p)
    p.set_defaults(handler=cmd_demo)


def cmd_demo(args: argparse.Namespace) -> int:
    from pushr.api import draw_scenario, load_scenario, trial_setup
    from pushr.cli.run_cmd import metrics_table, write_outputs
    from pushr.util.atomic import check_writable

    scenario = load_scenario(args.scenario)
    setup = trial_setup(
        scenario,
        DEMO_SYSTEM,
        sim="kinematic",
        seed=DEMO_SEED,
        assignment=args.assignment,
        recovery=not args.no_recovery,
    )
    out = Path(args.out)
    files = {
        "scenario_png": out / f"{scenario.name}-scenario.png",
        "trial_png": out / f"{scenario.name}-trial.png",
        "trial_gif": out / f"{scenario.name}-trial.gif",
    }
    for path in files.values():
        check_writable(path, "--out")
    run = setup.run()
    with flags_for({"path": "--out"}):
        draw_scenario(scenario, files["scenario_png"])
    written = write_outputs(run, png=str(files["trial_png"]), gif=str(files["trial_gif"]))
    outputs = {
        "scenario_png": str(files["scenario_png"]),
        "trial_png": written["png"],
        "trial_gif": written["gif"],
    }
    if args.json:
        print_json({**run.metrics, "outputs": outputs})
        return 0
    print(metrics_table(run.metrics))
    print(f"outputs in {out}/:")
    notes = {
        "scenario_png": "the scenario: cars at their starts, blocks as squares, goals as circles",
        "trial_png": "the trial: planned paths dashed, executed solid, block traces, final positions",
        "trial_gif": "the trial as an animation, in real time",
    }
    for key, path in files.items():
        print(f"  {path.name:<20} {notes[key]}")
    return 0
