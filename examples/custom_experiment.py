"""A custom experiment: does recovery save PuSHR when the blocks are more slippery than it planned for?

    python examples/custom_experiment.py [OUT_DIR]

PuSHR on S2.a and S2.b, two seeds each, the simulator's bumper-block friction 0.2 (the planner assumes the
paper's limit), run twice: open loop (the paper's system) and with the supervisor repairing the plan (two
cases of one config: each its own setting in the store).  The config is the YAML of ``pushr experiment run``
written as a dict.  The run is resumable: running the script again on the same OUT_DIR finds every trial in the
store and runs none.  Writes into OUT_DIR (default: a new temporary folder) ``results.sqlite`` (the store),
``tables.md`` (success, makespan and minimum distance per case and scenario) and ``trials.csv`` (the store read
back, a row per trial).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Any

import pushr

CONFIG: dict[str, Any] = {
    "format": "pushr-experiment/1",
    "name": "slippery-blocks",
    "description": "PuSHR with the blocks more slippery than planned for, open loop and with recovery",
    "systems": ["pushr"],
    "scenarios": ["S2.a", "S2.b"],
    "plant": "kinematic",
    "trials": 2,  # seeds 0 and 1 per (system, scenario)
    "overrides": {"sim_mu": 0.2},
    "cases": [
        {"name": "open-loop", "overrides": {"recovery": False}},
        {"name": "recovery", "overrides": {"recovery": True}},
    ],
}


def run(out: Path) -> Path:
    """Run the experiment into ``out/results.sqlite`` (the trials not yet there) and return the store's path."""
    db = out / "results.sqlite"
    summary = pushr.run_experiment(CONFIG, db, workers=1)
    print(f"{summary.ran} trials run now ({summary.failures} failed), {summary.already_done} already in {db}")
    return db


if __name__ == "__main__":
    out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="pushr-experiment-"))
    out.mkdir(parents=True, exist_ok=True)
    db = run(out)

    tables = pushr.experiment_tables(db, config=CONFIG)  # exactly this config's trials, a block per case
    (out / "tables.md").write_text(tables.render("markdown"))
    for record in tables.records:
        print(f"{record['case']:>9} {record['scenario']}: success {record['success_rate']:.0%} of {record['n']}")

    trials = pushr.read_results(db, config=CONFIG)  # a DataFrame, one row per trial
    trials[["config_hash", "scenario", "seed", "success", "failure_reason", "makespan_s"]].to_csv(
        out / "trials.csv", index=False
    )
    for recovery in (False, True):  # the trials of one case: chosen by the setting they ran with
        chosen = pushr.read_results(db, config=CONFIG, where={"recovery": recovery})
        print(f"recovery {recovery}: {chosen['success'].mean():.0%} of {len(chosen)} trials successful")
    print(f"wrote {out}")
