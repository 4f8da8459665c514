"""pushr against the C++ CL-CBS on CL-CBS's own benchmark, instance by instance, every plan checked independently.

    python benchmarks/bench_clcbs.py --maps BENCHMARK_DIR --config CONFIG.yaml [--cpp PATH/CL-CBS] \\
        [--size 100] [--agents 10,20,30,40,50] [--kinds empty,obstacle] [--examples 0-9] [--batch N|all] \\
        [--time-limit 60] [--out RESULTS.jsonl] [--json]

Per instance, interleaved (so both planners see the same machine load): the C++ planner (with ``--cpp``; its
default batches of 10, or ``--batch``) and then ``pushr plan INSTANCE --clcbs-config CONFIG --json`` as a user
runs it (its own process; ``runtime_s`` is the planning time it reports, as the C++'s ``statistics.runtime``
is).  Each plan is checked by benchmarks/clcbs_check.py (shapely and OMPL, sharing no code with either planner);
pushr's is also checked by ``pushr plan check``.  A plan counts as collision-free only without any violation (a
C++ plan from a start that is not free, which it does not test, is not); pushr refuses such an instance up
front (exit 2, recorded as ``refused``).

One JSON line per instance goes to ``--out`` as it finishes; a rerun skips the instances already there (Ctrl-C
or SIGTERM keeps what finished).  The summary, per agent count: C++ solved / collision-free, pushr solved /
valid, and on the instances both solve collision-free the median runtime ratio pushr / C++ and the median
makespan and flowtime ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path
from typing import Any

import yaml
from clcbs_check import check, read_car  # benchmarks/clcbs_check.py
from clcbs_reference import instance_arguments, missing_input, run_one, selected  # benchmarks/clcbs_reference.py


def run_pushr(instance: Path, config: Path, car: Any, time_limit: float) -> dict[str, Any]:
    """``pushr plan`` on one instance in its own process; the plan checked by clcbs_check and pushr plan check."""
    with tempfile.TemporaryDirectory() as tmp:
        schedule, plan = Path(tmp) / "out.yaml", Path(tmp) / "plan.json"
        cmd = [sys.executable, "-m", "pushr", "plan", str(instance), "--clcbs-config", str(config)]
        cmd += ["--time-limit", str(time_limit), "--schedule-yaml", str(schedule), "--out", str(plan), "--json"]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=time_limit + 120, check=False)
        if done.returncode == 2 and "pushr: error: agents[" in done.stderr:
            # refused up front: a start or goal that is not free (the instance's fault, not a planner's failure)
            return {"solved": False, "refused": done.stderr.strip().removeprefix("pushr: error: ")}
        if done.returncode not in (0, 1) or not done.stdout.strip():  # a crash: surface it, with its traceback
            raise RuntimeError(f"pushr plan exited {done.returncode} on {instance.name}: {done.stderr.strip()}")
        summary = json.loads(done.stdout)
        if not summary["success"]:
            return {"solved": False, "reason": summary["reason"]}
        found = check(yaml.safe_load(instance.read_text()), car, yaml.safe_load(schedule.read_text()))
        checked = subprocess.run(
            [sys.executable, "-m", "pushr", "plan", "check", str(plan), "--json"],
            capture_output=True,
            text=True,
            check=False,
        )
        verdict = json.loads(checked.stdout)
    return {
        "solved": True,
        **{k: summary[k] for k in ("runtime_s", "makespan", "flowtime", "cost", "mode")},
        "kernel_load_s": summary.get("kernel_load_s"),  # before the planning clock: reported, not in runtime_s
        "refined": summary.get("refined"),  # robots the makespan refinement brought forward
        "violations": dict(Counter(v["kind"] for v in found)),
        "first_violation": found[0]["message"] if found else "",
        "plan_check_valid": verdict["valid"],
        "plan_check_kinds": sorted({v["kind"] for v in verdict["violations"]}),
    }


def _clean(side: dict[str, Any] | None) -> bool:
    """Solved with no violation at all: a plan from a start (or to a goal) that is not free is not collision-free."""
    return bool(side and side["solved"] and not side["violations"])


def _seconds(side: dict[str, Any]) -> str:
    return f"{side['runtime_s']:.2f} s" if side["solved"] else "unsolved"


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):.2f}" if values else "-"


def summary_table(rows: list[dict[str, Any]], agents: list[int]) -> list[str]:
    lines = [
        "| agents | instances | C++ solved | C++ collision-free | pushr solved | pushr valid | both | "
        "runtime pushr/C++ (median) | makespan ratio | flowtime ratio |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n in [*agents, None]:
        mine = [r for r in rows if n is None or r["agents"] == n]
        cpp = [r.get("cpp") for r in mine]
        ours = [r["pushr"] for r in mine]
        both = [r for r in mine if _clean(r.get("cpp")) and _clean(r["pushr"]) and r["pushr"]["plan_check_valid"]]
        ratio = [r["pushr"]["runtime_s"] / max(r["cpp"]["runtime_s"], 1e-3) for r in both]
        span = [r["pushr"]["makespan"] / r["cpp"]["makespan"] for r in both if r["cpp"]["makespan"] > 0]
        flow = [r["pushr"]["flowtime"] / r["cpp"]["flowtime"] for r in both if r["cpp"]["flowtime"] > 0]
        valid = sum(_clean(o) and o["plan_check_valid"] for o in ours)
        lines.append(
            f"| {'all' if n is None else n} | {len(mine)} | {sum(bool(c and c['solved']) for c in cpp)} | "
            f"{sum(_clean(c) for c in cpp)} | {sum(o['solved'] for o in ours)} | {valid} | {len(both)} | "
            f"{_median(ratio)} | {_median(span)} | {_median(flow)} |"
        )
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--config", type=Path, required=True, help="CL-CBS's car config (the binary's too)")
    parser.add_argument("--cpp", type=Path, default=None, help="the C++ CL-CBS binary, run interleaved")
    instance_arguments(parser)
    args = parser.parse_args()
    if missing_input("bench_clcbs", args):
        return 2
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # SIGTERM stops like Ctrl-C: finished rows kept
    car = read_car(args.config)
    agents, todo, done = selected(args)
    rows = []
    try:
        for k, path in enumerate(todo, 1):
            if path.name in done:
                rows.append(done[path.name])
                continue
            n_agents = len(yaml.safe_load(path.read_text())["agents"])
            row: dict[str, Any] = {"instance": path.name, "agents": n_agents, "kind": path.parent.name}
            if args.cpp is not None:
                batch = str(n_agents) if args.batch == "all" else args.batch
                row["cpp"] = run_one(args.cpp, path, car, batch, args.time_limit)
            row["pushr"] = run_pushr(path, args.config, car, args.time_limit)
            rows.append(row)
            if args.out is not None:
                with open(args.out, "a") as f:
                    f.write(json.dumps(row) + "\n")
            cpp = row.get("cpp")
            ours = row["pushr"]
            said = [f"pushr {_seconds(ours)}" + (f" (refused: {ours['refused']})" if "refused" in ours else "")]
            if ours["solved"] and not (_clean(ours) and ours["plan_check_valid"]):
                said.append(f"pushr violations {ours['violations']} {ours['plan_check_kinds']}")
            if cpp is not None:
                said.append(f"C++ {_seconds(cpp)}")
                if cpp["solved"] and not _clean(cpp):
                    said.append(f"C++ violations {cpp['violations']}")
            print(f"[{k}/{len(todo)}] {path.name}: {', '.join(said)}", file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        print(f"stopped; {len(rows)} instance(s) kept", file=sys.stderr)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print("\n".join(summary_table(rows, agents)))
    return 0


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    sys.exit(main())
