"""Two MPCs on one scenario: the paper's sampling MPC against the pushing-aware NMPC, with a slippery block.

    python examples/compare_mpcs.py [OUT_DIR]

Runs PuSHR on S2.b with each controller for two seeds, the simulator's bumper-block friction lowered to 0.2 (the
planner and the NMPC assume 0.25: model mismatch), and compares success, makespan, how far the blocks ended from
their goals, how well the cars tracked the plan and the solve time per call (from each trial's log).  Writes
``comparison.csv`` (a row per trial) and each trial's log ``<controller>-seed<k>.parquet`` into OUT_DIR
(default: a new temporary folder).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import pandas as pd

import pushr

SCENARIO = "S2.b"
CONTROLLERS = ("sampling", "pushing-nmpc")
SEEDS = (0, 1)
SIM_MU = 0.2  # the simulator's friction, below the 0.25 the NMPC assumes

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="pushr-mpcs-"))
out.mkdir(parents=True, exist_ok=True)

rows = []
for controller in CONTROLLERS:
    for seed in SEEDS:
        trial = pushr.run_trial(SCENARIO, "pushr", controller=controller, seed=seed, mu=SIM_MU)
        trial.write_log(out / f"{controller}-seed{seed}.parquet")
        robots = trial.log[trial.log["entity"] == "robot"]  # one row per control period and robot
        m = trial.metrics
        rows.append(
            {
                "controller": controller,
                "seed": seed,
                "success": m["success"],
                "failure_reason": m["failure_reason"],
                "makespan_s": m["makespan_s"],
                "block_error_max_m": max(m["block_errors_m"].values()),
                "tracking_error_mean_m": sum(m["tracking_error_m"].values()) / len(m["tracking_error_m"]),
                "solve_ms_median": robots["solve_ms"].median(),
            }
        )

table = pd.DataFrame(rows)
table.to_csv(out / "comparison.csv", index=False)
print(table.to_string(index=False))
print(table.groupby("controller")[["success", "block_error_max_m", "solve_ms_median"]].mean())
print(f"wrote {out}")
