"""Global planning (CL-CBS) time and plan quality.

    python benchmarks/bench_planning.py [--repeat 3] [--seeds 5] [--json]

1. Per scenario, in-process planning time (``statistics.runtime_s``: task assignment
   included where the scenario needs it, as in the C++ reference runs: the
   upstream files' fixed assignment where they give one, ECBS-TA otherwise) and its
   ratio to the C++ planner (clcbs_ros on CL-CBS, -O3, on this machine); also with
   ECBS-TA everywhere, with upstream's forward-only approach profile, and in the
   paper's two stages.
2. The whole ``pushr plan S4.a`` process (imports included), median of 5.
3. Growth with team size: generated n-robot, n-block instances in 8 m x 8 m.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import arguments  # benchmarks/common.py

from experiments.generated import generated_scenario
from pushr.assignment.solve import assign
from pushr.models.scenario_io import builtin_names, load_scenario
from pushr.planning.clcbs import PlanningFailed
from pushr.planning.model import PlannerConfig
from pushr.planning.pipeline import plan_with_clearance

CPP_SECONDS = {
    "S2.a": 0.047,
    "S2.b": 0.161,
    "S3.a": 0.027,
    "S3.b": 0.484,
    "S3.c": 0.055,
    "S4.a": 0.041,
    "S4.b": 0.919,
    "S4.c": 0.023,
}
CPP_MAKESPAN_S = {
    "S2.a": 24.0,
    "S2.b": 30.25,
    "S3.a": 37.5,
    "S3.b": 33.5,
    "S4.a": 38.5,
    "S4.c": 22.5,
    "S4.b": 25.5,
    "S3.c": 46.0,
}


def run(scenario, method: str, config: PlannerConfig, staging: str, repeat: int) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """(median seconds, makespan s) of assignment + planning."""
    times, makespan = [], 0.0
    for _ in range(repeat):
        t0 = time.perf_counter()
        if method == "fixed" and scenario.assignment is not None:
            a = {k: list(v) for k, v in scenario.assignment.items()}
        else:
            a = assign(scenario).assignment
        result = plan_with_clearance(scenario, a, config, staging)  # as `pushr plan` and the systems plan
        times.append(time.perf_counter() - t0)
        makespan = result.makespan_s
    return statistics.median(times), makespan


def main() -> None:
    parser = arguments(__doc__, repeat=3)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    run(load_scenario("S2.a"), "ecbs-ta", PlannerConfig(), "joint", 1)  # warm imports and caches

    rows = []
    for name in builtin_names():
        s = load_scenario(name)
        row = {"scenario": name, "cpp_s": CPP_SECONDS[name], "cpp_makespan_s": CPP_MAKESPAN_S[name]}
        for key, method, config, staging in (
            ("reference", "fixed", PlannerConfig(), "joint"),
            ("ecbs_ta", "ecbs-ta", PlannerConfig(), "joint"),
            ("forward_only", "fixed", PlannerConfig(approach_reverse=False), "joint"),
            ("two_stage", "ecbs-ta", PlannerConfig(), "two-stage"),
        ):
            seconds, makespan = run(s, method, config, staging, args.repeat)
            row[f"{key}_s"], row[f"{key}_makespan_s"] = seconds, makespan
        row["ratio_to_cpp"] = row["reference_s"] / CPP_SECONDS[name]
        rows.append(row)

    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(Path(sys.executable).with_name("pushr")), "plan", "S4.a", "--out", str(Path(tmp) / "p.json")]
        process = []
        for _ in range(5):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            process.append(time.perf_counter() - t0)
    process_s = statistics.median(process)

    growth = []
    for n in (2, 4, 6, 8):
        times, solved = [], 0
        for seed in range(args.seeds):
            s = generated_scenario(n, n, size=8.0, seed=seed)
            t0 = time.perf_counter()
            try:
                plan_with_clearance(s, assign(s).assignment, PlannerConfig(), time_limit=30.0)
                solved += 1
            except PlanningFailed:
                solved += 0  # unsolved within the limit: counted in the time, not in "solved"
            times.append(time.perf_counter() - t0)
        growth.append(
            {
                "robots": n,
                "median_s": statistics.median(times),
                "max_s": max(times),
                "solved": solved,
                "instances": args.seeds,
            }
        )

    if args.json:
        print(json.dumps({"scenarios": rows, "process_s": process_s, "growth": growth}, indent=2))
        return
    print(
        f"{'scen':<5} {'ref s':>7} {'C++ s':>6} {'ratio':>6} {'makespan':>9} {'C++':>6} | {'ECBS-TA s':>9} {'mksp':>5}"
        f" | {'fwd-only s':>10} {'mksp':>5} | {'2-stage s':>9} {'mksp':>5}"
    )
    for r in rows:
        print(
            f"{r['scenario']:<5} {r['reference_s']:>7.3f} {r['cpp_s']:>6.3f} {r['ratio_to_cpp']:>6.2f} "
            f"{r['reference_makespan_s']:>8.1f}s {r['cpp_makespan_s']:>5.1f}s | {r['ecbs_ta_s']:>9.3f} "
            f"{r['ecbs_ta_makespan_s']:>5.1f} | {r['forward_only_s']:>10.3f} {r['forward_only_makespan_s']:>5.1f} | "
            f"{r['two_stage_s']:>9.3f} {r['two_stage_makespan_s']:>5.1f}"
        )
    total = sum(r["reference_s"] for r in rows)
    print(
        f"sum over the eight: {total:.3f} s (C++ {sum(CPP_SECONDS.values()):.3f} s); "
        f"ECBS-TA everywhere {sum(r['ecbs_ta_s'] for r in rows):.3f} s"
    )
    print(f"whole 'pushr plan S4.a' process: {process_s:.2f} s")
    for g in growth:
        print(
            f"{g['robots']} robots x {g['robots']} blocks, 8 m: median {g['median_s']:.3f} s, max {g['max_s']:.3f} s, "
            f"solved {g['solved']}/{g['instances']}"
        )


if __name__ == "__main__":
    main()
