"""Recovery: success with and without the supervisor, worst block errors, and repair planning times.

Runs the pushr system (or another controller) on scenarios x seeds in a simulator, with recovery on and (with
``--both``) off, optionally under injected faults, and reports per scenario: trials, successes, the worst block
error among the successes, repairs per trial, and the repairs' planning times (median, max) against the first
plan's, measured in the same trials (the reference: the ratio is repair / first plan).  ``--out F.jsonl`` keeps
one line per trial and resumes from it.

    python benchmarks/bench_recovery.py --sim pybullet --seeds 0-19 --both --out pybullet.jsonl
    python benchmarks/bench_recovery.py --mu 0.2 --scenarios S3.c,S4.a,S4.b --seeds 0-19 --both
    python benchmarks/bench_recovery.py --fault nudge --seeds 0-19 --both
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path
from typing import Any

from common import arguments, report

SCENARIOS = "S2.a,S2.b,S3.a,S3.b,S3.c,S4.a,S4.b,S4.c"


def _seeds(text: str) -> list[int]:
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def _trial(scenario: str, seed: int, recovery: bool, args: Any) -> dict[str, Any]:
    from pushr.models.scenario_io import load_scenario
    from pushr.sim.blocks import BlockPhysics
    from pushr.sim.faults import parse_fault
    from pushr.trial.run import TrialConfig, run_trial
    from pushr.trial.systems import get_system

    config = TrialConfig(
        sim=args.sim,
        seed=seed,
        recovery=recovery,
        block_physics=BlockPhysics(mu=args.mu) if args.mu else None,
        faults=tuple(parse_fault(f) for f in args.fault),
    )
    result = run_trial(load_scenario(scenario), get_system(args.system, args.controller), config).summary()
    keep = ("scenario", "seed", "success", "failure_reason", "block_errors_m", "planning_s", "repairs", "faults")
    return {"recovery": recovery, **{k: result[k] for k in keep}}


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in rows if r["success"]]
    repairs = [x for r in rows for x in r["repairs"]]
    times = [x["planning_s"] for x in repairs]
    first = statistics.median(r["planning_s"] for r in rows)
    return {
        "trials": len(rows),
        "successes": len(ok),
        "worst_error_m": max((max(r["block_errors_m"].values()) for r in ok), default=None),
        "repairs_per_trial": len(repairs) / len(rows),
        "repair_ok": sum(x["ok"] for x in repairs),
        "repair_median_s": statistics.median(times) if times else None,
        "repair_max_s": max(times) if times else None,
        "first_plan_median_s": first,
        "failures": sorted({r["failure_reason"] for r in rows if not r["success"]}),
    }


def main() -> None:
    parser = arguments(__doc__, 1)
    parser.add_argument("--sim", default="kinematic", help="kinematic (default) or pybullet")
    parser.add_argument("--scenarios", default=SCENARIOS, help=f"comma-separated (default {SCENARIOS})")
    parser.add_argument("--seeds", default="0-4", help="first-last (default 0-4)")
    parser.add_argument("--system", default="pushr")
    parser.add_argument("--controller", default=None, help="the system's controller swapped for this one")
    parser.add_argument("--mu", type=float, default=None, help="the simulator's bumper-block friction")
    parser.add_argument("--fault", action="append", default=[], help="a fault to inject (pushr run --fault syntax)")
    parser.add_argument("--both", action="store_true", help="also run every trial without recovery")
    parser.add_argument("--out", type=Path, help="one JSON line per trial; resumes from it")
    args = parser.parse_args()
    rows: list[dict[str, Any]] = []
    if args.out and args.out.exists():
        rows = [json.loads(line) for line in args.out.read_text().splitlines() if line.strip()]
    done = {(r["scenario"], r["seed"], r["recovery"]) for r in rows}
    modes = (True, False) if args.both else (True,)
    scenarios = args.scenarios.split(",")
    for scenario in scenarios:
        for seed in _seeds(args.seeds):
            for recovery in modes:
                if (scenario, seed, recovery) in done:
                    continue
                row = _trial(scenario, seed, recovery, args)
                rows.append(row)
                if args.out:
                    with args.out.open("a") as f:
                        f.write(json.dumps(row) + "\n")
                print(
                    f"{scenario} seed {seed} recovery {'on' if recovery else 'off'}: "
                    f"{'ok' if row['success'] else row['failure_reason']}, {len(row['repairs'])} repairs",
                    file=sys.stderr,
                    flush=True,
                )
    table = []
    for scenario in scenarios:
        for recovery in modes:
            mine = [r for r in rows if r["scenario"] == scenario and r["recovery"] == recovery]
            if mine:
                table.append({"scenario": scenario, "recovery": recovery, **_summary(mine)})

    def fmt(v: float | None, digits: int = 3) -> str:
        return "-" if v is None else f"{v:.{digits}f}"

    def line(r: dict[str, Any]) -> str:
        ratio = r["repair_max_s"] / r["first_plan_median_s"] if r["repair_max_s"] is not None else None
        return (
            f"| {r['scenario']} | {'on' if r['recovery'] else 'off'} | {r['successes']}/{r['trials']} | "
            f"{fmt(r['worst_error_m'])} | {r['repairs_per_trial']:.1f} | {fmt(r['repair_median_s'])} | "
            f"{fmt(r['repair_max_s'])} | {fmt(r['first_plan_median_s'])} | {fmt(ratio, 2)} | "
            f"{', '.join(r['failures']) or '-'} |"
        )

    header = [
        f"sim {args.sim}, mu {args.mu or 'default'}, faults {args.fault or 'none'}, seeds {args.seeds}",
        "| scenario | recovery | success | worst error (m) | repairs/trial | repair median (s) | repair max (s) | "
        "first plan median (s) | max/first | failures |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    report(args.json, table, header, table, line)


if __name__ == "__main__":
    main()
