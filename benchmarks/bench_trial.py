"""Wall time of whole trials (perturb, assign, plan, execute at 50 Hz, measure), per scenario and simulator.

    python benchmarks/bench_trial.py [--scenarios S4.a] [--sims kinematic,pybullet] [--system pushr]
                                     [--seeds 5] [--json]

Each (scenario, simulator) runs seeds 0..N-1 one after another in this process (the first also pays for one-off
set-up such as the MPC's library; its whole time is ``first_s``).  Reported: the median and max wall time over
the seeds, planning included, and the median simulated time (the trial's end), so ``realtime_x`` = simulated /
wall.  Targets (issue 7): S4.a ``pushr`` kinematic < 3 s, pybullet < 20 s.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from pushr.models.scenario_io import load_scenario
from pushr.trial.run import TrialConfig, run_trial
from pushr.trial.systems import get_system

TARGETS_S = {("S4.a", "kinematic"): 3.0, ("S4.a", "pybullet"): 20.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenarios", default="S4.a")
    parser.add_argument("--sims", default="kinematic,pybullet")
    parser.add_argument("--system", default="pushr")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    system = get_system(args.system)
    rows = []
    for name in args.scenarios.split(","):
        scenario = load_scenario(name)
        for sim in args.sims.split(","):
            walls, plans, simulated, successes = [], [], [], 0
            first = time.perf_counter()
            for seed in range(args.seeds):
                result = run_trial(scenario, system, TrialConfig(sim=sim, seed=seed))
                if seed == 0:
                    first = time.perf_counter() - first
                walls.append(result.wall_s)
                plans.append(result.planning_s)
                simulated.append(result.log.end_time if result.log is not None else 0.0)
                successes += result.success
            wall = float(np.median(walls))
            rows.append(
                {
                    "scenario": name,
                    "sim": sim,
                    "system": args.system,
                    "seeds": args.seeds,
                    "successes": successes,
                    "wall_s_median": wall,
                    "wall_s_max": float(max(walls)),
                    "planning_s_median": float(np.median(plans)),
                    "simulated_s_median": float(np.median(simulated)),
                    "realtime_x": float(np.median(simulated)) / wall,
                    "first_s": first,
                    "target_s": TARGETS_S.get((name, sim)),
                }
            )
    if args.json:
        print(json.dumps({"machine": platform.processor() or platform.machine(), "rows": rows}, indent=2))
        return
    print(
        f"{'scenario':<8} {'sim':<10} {'ok':>5} {'wall med':>9} {'wall max':>9} {'plan':>6} {'sim time':>9} {'x RT':>6}"
    )
    for r in rows:
        target = f"  (target < {r['target_s']:g} s)" if r["target_s"] else ""
        print(
            f"{r['scenario']:<8} {r['sim']:<10} {r['successes']:>2}/{r['seeds']:<2} {r['wall_s_median']:8.2f}s "
            f"{r['wall_s_max']:8.2f}s {r['planning_s_median']:5.2f}s {r['simulated_s_median']:8.1f}s "
            f"{r['realtime_x']:5.1f}x{target}"
        )


if __name__ == "__main__":
    main()
