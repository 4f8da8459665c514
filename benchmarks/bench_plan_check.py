"""The independent plan checker's time against the planner's, measured in the same run.

    python benchmarks/bench_plan_check.py [--repeat 5] [--json]

Per built-in scenario: the plan of ``pushr plan SCENARIO`` (ECBS-TA, CL-CBS with clearance), the median
wall time of ``check_plan`` on its ``pushr-plan/1`` document over ``--repeat`` calls (after one warm-up
call that builds OMPL's state spaces), the planning time, and their ratio.  The checker should stay a small
fraction of planning so that ``pushr plan`` can always check what it writes.
"""

from __future__ import annotations

import statistics
import time

from common import arguments, report  # benchmarks/common.py

from pushr.models.scenario_io import builtin_names, load_scenario
from pushr.planning.check import check_plan
from pushr.planning.model import PlannerConfig
from pushr.planning.pipeline import assignment_for, plan_with_clearance
from pushr.planning.plan_file import plan_to_dict


def main() -> None:
    args = arguments(__doc__, repeat=5).parse_args()
    rows = []
    for name in builtin_names():
        scenario = load_scenario(name)
        t0 = time.perf_counter()
        assignment, _ = assignment_for(scenario, "ecbs-ta")
        result = plan_with_clearance(scenario, assignment, PlannerConfig())
        planning_s = time.perf_counter() - t0
        document = plan_to_dict(result)
        violations = check_plan(document)  # warm-up: OMPL state spaces, imports
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            check_plan(document)
            times.append(time.perf_counter() - t0)
        check_s = statistics.median(times)
        rows.append(
            {
                "scenario": name,
                "violations": len(violations),
                "check_s": check_s,
                "planning_s": planning_s,
                "check_to_planning": check_s / planning_s,
            }
        )
    report(
        args.json,
        rows,
        [f"{'scenario':8s} {'check [s]':>10s} {'planning [s]':>13s} {'ratio':>7s} violations"],
        rows,
        lambda r: (
            f"{r['scenario']:8s} {r['check_s']:10.3f} {r['planning_s']:13.3f} {r['check_to_planning']:7.2f} "
            f"{r['violations']}"
        ),
    )


if __name__ == "__main__":
    main()
