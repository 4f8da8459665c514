"""The C++ CL-CBS on CL-CBS's own benchmark, every plan it returns checked independently (benchmarks/clcbs_check.py).

    python benchmarks/clcbs_reference.py --cpp PATH/CL-CBS --config CONFIG.yaml --maps BENCHMARK_DIR \\
        [--size 100] [--agents 10,20,30,40,50] [--kinds empty,obstacle] [--examples 0-9] [--batch N|all] \\
        [--time-limit 60] [--out RESULTS.jsonl] [--json]

``BENCHMARK_DIR`` holds CL-CBS's instances in its layout (``map100by100/agents30/obstacle/
map_100by100_obst50_agents30_ex0.yaml``); ``CONFIG.yaml`` is the car config the binary was built with (CL-CBS
reads it from a path fixed at compile time; the checker needs the same one).  ``--batch``: CL-CBS's batch size
(default: its own, 10; ``all``: every agent in one search).  Each instance runs as its own process, stopped after
``--time-limit`` s (counted as unsolved).  One JSON line per instance goes to ``--out`` as it finishes, and a
rerun skips the instances already there (Ctrl-C keeps what finished).

Per instance: solved (C++ says so), ``runtime_s`` (its own ``statistics.runtime``), makespan, flowtime, cost, and
``violations`` (clcbs_check's kinds and count).  A solved instance with any violation but the instance's own (a
start or goal that is not free) is not a collision-free plan.  The summary counts, per agent count: solved, solved
collision-free, instances with a start or goal that is not free (``instance_faults``, found with or without a
plan), and the median runtime of the collision-free ones.  The pushr side of the comparison (issue 20) is to run
on the same instances with the same checker.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import yaml
from clcbs_check import INSTANCE_FAULTS, check, instance_faults, read_car  # benchmarks/clcbs_check.py


def _examples(text: str) -> list[int]:
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def instances(root: Path, size: int, agents: list[int], kinds: list[str], examples: list[int]) -> list[Path]:
    """The instance files, in CL-CBS's layout, that exist among those asked for (agent count, kind, example)."""
    found = []
    for n in agents:
        for kind in kinds:
            folder = root / f"map{size}by{size}" / f"agents{n}" / kind
            for k in examples:
                found += sorted(folder.glob(f"map_{size}by{size}_obst*_agents{n}_ex{k}.yaml"))
    return found


def run_one(cpp: Path, instance: Path, car: Any, batch: str | None, time_limit: float) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.yaml"
        cmd = [str(cpp), "-i", str(instance), "-o", str(out)] + (["-b", batch] if batch else [])
        started = time.perf_counter()
        try:
            subprocess.run(cmd, capture_output=True, timeout=time_limit, check=False)
            timed_out = False
        except subprocess.TimeoutExpired:
            timed_out = True
        wall = time.perf_counter() - started
        doc = yaml.safe_load(out.read_text()) if out.exists() and out.stat().st_size else None
    problem = yaml.safe_load(instance.read_text())
    faults = sorted({v["kind"] for v in instance_faults(problem, car)})
    row: dict[str, Any] = {"instance": instance.name, "wall_s": wall, "timed_out": timed_out, "instance_faults": faults}
    if not doc or "schedule" not in doc:
        return row | {"solved": False}
    stats = doc.get("statistics") or {}
    found = check(problem, car, doc)
    kinds = Counter(v["kind"] for v in found)
    return row | {
        "solved": True,
        "runtime_s": float(stats.get("runtime", float("nan"))),
        "makespan": float(stats.get("makespan", float("nan"))),
        "flowtime": float(stats.get("flowtime", float("nan"))),
        "cost": float(stats.get("cost", float("nan"))),
        "violations": dict(kinds),
        "first_violation": found[0]["message"] if found else "",
    }


def instance_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags that pick the benchmark's instances and where the results go (this script's and bench_clcbs's)."""
    parser.add_argument("--maps", type=Path, required=True, help="the benchmark's root folder")
    parser.add_argument("--size", type=int, default=100)
    parser.add_argument("--agents", default="10,20,30,40,50")
    parser.add_argument("--kinds", default="empty,obstacle")
    parser.add_argument("--examples", default="0-9", help="examples ex0-ex9 as a range (default 0-9)")
    parser.add_argument("--batch", default=None, help="CL-CBS's batch size, or 'all' (default: its own, 10)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="per planner and instance (s)")
    parser.add_argument("--out", type=Path, default=None, help="JSON lines, one per instance (resumes)")
    parser.add_argument("--json", action="store_true")


def missing_input(script: str, args: argparse.Namespace) -> bool:
    """Whether one of the input paths given (``--cpp``, ``--config``, ``--maps``) does not exist (said on stderr)."""
    for flag, path in (("--cpp", args.cpp), ("--config", args.config), ("--maps", args.maps)):
        if path is not None and not path.exists():
            print(f"{script}: {flag}: {path} does not exist", file=sys.stderr)
            return True
    return False


def selected(args: argparse.Namespace) -> tuple[list[int], list[Path], dict[str, dict[str, Any]]]:
    """The agent counts, the instance files picked by the flags, and the rows already in ``--out`` (resuming)."""
    agents = [int(n) for n in args.agents.split(",")]
    todo = instances(args.maps, args.size, agents, args.kinds.split(","), _examples(args.examples))
    done: dict[str, dict[str, Any]] = {}
    if args.out is not None and args.out.exists():
        done = {r["instance"]: r for r in map(json.loads, args.out.read_text().splitlines()) if r}
    return agents, todo, done


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--cpp", type=Path, required=True, help="the CL-CBS binary")
    parser.add_argument("--config", type=Path, required=True, help="the car config the binary was built with")
    instance_arguments(parser)
    args = parser.parse_args()
    if missing_input("clcbs_reference", args):
        return 2
    car = read_car(args.config)
    agents, todo, done = selected(args)
    rows = []
    for k, path in enumerate(todo, 1):
        if path.name in done:
            rows.append(done[path.name])
            continue
        batch = None
        if args.batch is not None:
            batch = str(len(yaml.safe_load(path.read_text())["agents"])) if args.batch == "all" else args.batch
        try:
            row = run_one(args.cpp, path, car, batch, args.time_limit)
        except KeyboardInterrupt:
            print(f"stopped; {len(rows)} instance(s) kept", file=sys.stderr)
            break
        rows.append(row)
        if args.out is not None:
            with open(args.out, "a") as f:
                f.write(json.dumps(row) + "\n")
        verdict = (
            "unsolved"
            if not row["solved"]
            else ("collision-free" if not row["violations"] else f"violations {row['violations']}")
        )
        print(
            f"[{k}/{len(todo)}] {path.name}: {verdict}, {row.get('runtime_s', row['wall_s']):.2f} s",
            file=sys.stderr,
            flush=True,
        )
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    # the instances' own faults, from the files (rows of an older run may not have them)
    faults = {p.name: instance_faults(yaml.safe_load(p.read_text()), car) for p in todo}
    print(
        "| agents | instances | C++ solved | collision-free | start or goal not free "
        "| median runtime of the collision-free (s) |"
    )
    print("|---|---|---|---|---|---|")
    for n in agents:
        mine = [r for r in rows if f"_agents{n}_" in r["instance"]]
        clean = [r for r in mine if r["solved"] and set(r["violations"]) <= set(INSTANCE_FAULTS)]
        faulty = sum(bool(faults[r["instance"]]) for r in mine)
        median = f"{statistics.median(r['runtime_s'] for r in clean):.2f}" if clean else "-"
        print(f"| {n} | {len(mine)} | {sum(r['solved'] for r in mine)} | {len(clean)} | {faulty} | {median} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
