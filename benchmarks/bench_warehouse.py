"""Planning the generated warehouse instances: 16 robots, 16-32 blocks, shelf rows, 16 m x 16 m.

    python benchmarks/bench_warehouse.py [--blocks 16] [--seeds 0-19] [--time-limit 30] [--ecbs-ta] [--execute]
        [--json]

Each seed's instance (``experiments.generated.warehouse_scenario``) is planned with CL-CBS and the clearance
fallback (``plan_with_clearance``) under its fixed assignment, the robots matched to the blocks by distance, or
with ``--ecbs-ta`` under ECBS-TA's assignment (its time counted in).  Every plan is checked with ``pushr plan
check``'s checker.  Prints per seed: planned or not, the wall time (s), the makespan (s) and the checker's
violations, then the number planned within the limit and the median time.  ``--execute`` also runs each
instance as a trial in the kinematic plant (the ``pushr`` system under the fixed assignment, recovery on, the
trial seed the instance's): success, failure reason, worst block error (m), repairs.
"""

from __future__ import annotations

import statistics
import sys
import time
from dataclasses import replace
from typing import Any

from common import arguments, report  # benchmarks/common.py

from experiments.generated import warehouse_scenario
from pushr.assignment.solve import AssignmentError, AssignmentTimeout, assign
from pushr.models.scenario import Scenario
from pushr.planning.check import check_plan
from pushr.planning.clcbs import PlanningFailed
from pushr.planning.model import PlannerConfig
from pushr.planning.pipeline import plan_with_clearance
from pushr.planning.plan_file import plan_to_dict
from pushr.trial.run import TrialConfig, run_trial
from pushr.trial.systems import get_system


def _execute(scenario: Scenario, seed: int) -> dict[str, Any]:
    """The instance as a kinematic trial: the ``pushr`` system, but under the instance's fixed assignment."""
    system = replace(get_system("pushr", None), name="pushr-fixed", assignment="fixed")
    summary = run_trial(scenario, system, TrialConfig(seed=seed)).summary()
    return {
        "success": summary["success"],
        "failure_reason": summary["failure_reason"],
        "worst_m": max(summary["block_errors_m"].values()),
        "repairs": len(summary["repairs"]),
    }


def main() -> int:
    parser = arguments(__doc__, 1)
    parser.add_argument("--blocks", type=int, default=16)
    parser.add_argument("--robots", type=int, default=16)
    parser.add_argument("--seeds", default="0-19")
    parser.add_argument("--time-limit", type=float, default=30.0)
    parser.add_argument("--ecbs-ta", action="store_true", help="assign with ECBS-TA instead of the fixed assignment")
    parser.add_argument("--execute", action="store_true", help="also run each instance in the kinematic plant")
    args = parser.parse_args()
    first, _, last = args.seeds.partition("-")
    rows = []
    for seed in range(int(first), int(last or first) + 1):
        scenario = warehouse_scenario(args.robots, args.blocks, seed=seed)
        started = time.perf_counter()
        row = {"seed": seed, "planned": False, "makespan_s": float("nan"), "violations": -1, "reason": ""}
        try:
            if args.ecbs_ta:
                assignment = assign(scenario, time_limit=args.time_limit).assignment
            else:
                assignment = {r: list(b) for r, b in (scenario.assignment or {}).items()}
            left = max(args.time_limit - (time.perf_counter() - started), 1e-3)
            result = plan_with_clearance(scenario, assignment, PlannerConfig(), time_limit=left)
            row |= {
                "planned": True,
                "makespan_s": result.makespan_s,
                "violations": len(check_plan(plan_to_dict(result))),
            }
        except (PlanningFailed, AssignmentError, AssignmentTimeout) as exc:  # no plan within the limit: recorded
            row["reason"] = str(exc)[:100]
        row["wall_s"] = time.perf_counter() - started
        if args.execute:
            row |= _execute(scenario, seed)
        rows.append(row)
        print(
            f"seed {seed}: {'planned' if row['planned'] else 'unsolved'} in {row['wall_s']:.2f} s",
            file=sys.stderr,
            flush=True,
        )
    planned = [r for r in rows if r["planned"]]
    header = [
        f"{sum(r['planned'] for r in rows)}/{len(rows)} planned within {args.time_limit:g} s, median "
        f"{statistics.median(r['wall_s'] for r in rows):.2f} s; checker violations in the plans: "
        f"{sum(r['violations'] for r in planned)}",
        "| seed | planned | wall (s) | makespan (s) | violations | trial | worst block (m) | repairs |",
        "|---|---|---|---|---|---|---|---|",
    ]
    if args.execute:
        header.insert(1, f"executed in the kinematic plant: {sum(r['success'] for r in rows)}/{len(rows)} succeed")
    report(
        args.json,
        rows,
        header,
        rows,
        lambda r: (
            f"| {r['seed']} | {r['planned']} | {r['wall_s']:.2f} | {r['makespan_s']:.1f} | {r['violations']} | "
            + (
                f"{'ok' if r['success'] else r['failure_reason']} | {r['worst_m']:.3f} | {r['repairs']} |"
                if args.execute
                else "- | - | - |"
            )
        ),
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
