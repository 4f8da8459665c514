"""Does a planner change keep its plans?  The eight scenarios and generated instances, planned and compared.

    python benchmarks/compare_plans.py plan OUT.json [--robots 6,8] [--seeds 5] [--warehouse 0] [--time-limit 30]
    python benchmarks/compare_plans.py compare BEFORE.json AFTER.json

``plan`` plans the eight built-in scenarios and the generated n-robot, n-block pushing instances in 8 m x 8 m (as
``bench_planning.py``'s growth rows: ECBS-TA, then CL-CBS with the clearance fallback) and writes every robot's
poses and phases, whether it was solved and its wall time (s).  Run it from each checkout (``PYTHONPATH`` set to
it), one after the other or side by side on the two cores.  ``compare`` prints one row per instance (solved
before / after, the same plan, the wall times) and exits 1 when a plan differs: poses are compared exactly.
``--warehouse K`` adds the generated warehouse instances of seeds 0 .. K-1 (16 robots, 16 blocks, shelf rows:
static obstacles and the grid heuristic round them), planned under their fixed assignment.

Used for the planner changes that must not change a plan (issue 20: the cusp sampling scaled to the car, the
bounding-circle pre-filter of the conflict test).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from experiments.generated import generated_scenario, warehouse_scenario
from pushr.assignment.solve import assign
from pushr.models.scenario import Scenario
from pushr.models.scenario_io import builtin_names, load_scenario
from pushr.planning.clcbs import PlanningFailed
from pushr.planning.model import PlannerConfig
from pushr.planning.pipeline import plan_with_clearance


def _plan(name: str, scenario: Scenario, time_limit: float, fixed: bool = False) -> dict[str, Any]:
    started = time.perf_counter()
    try:
        if fixed:
            assignment = {r: list(b) for r, b in (scenario.assignment or {}).items()}
        else:
            assignment = assign(scenario).assignment
        result = plan_with_clearance(scenario, assignment, PlannerConfig(), time_limit=time_limit)
    except PlanningFailed as exc:  # unsolved within the limit: recorded, not fatal
        return {"name": name, "solved": False, "wall_s": time.perf_counter() - started, "plan": str(exc)}
    wall = time.perf_counter() - started
    plan = {r: {"poses": t.poses.tolist(), "phases": list(t.phases)} for r, t in result.trajectories.items()}
    return {"name": name, "solved": True, "wall_s": wall, "plan": plan}


def plan_all(out: Path, robots: list[int], seeds: int, time_limit: float, warehouse: int = 0) -> None:
    cases = [(n, load_scenario(n), False) for n in builtin_names()]
    cases += [
        (f"generated {n}x{n} seed {s}", generated_scenario(n, n, size=8.0, seed=s), False)
        for n in robots
        for s in range(seeds)
    ]
    cases += [(f"warehouse 16x16 seed {s}", warehouse_scenario(16, 16, seed=s), True) for s in range(warehouse)]
    rows = []
    for name, scenario, fixed in cases:
        rows.append(_plan(name, scenario, time_limit, fixed))
        print(f"{name}: {'solved' if rows[-1]['solved'] else 'unsolved'} in {rows[-1]['wall_s']:.3f} s", flush=True)
    out.write_text(json.dumps(rows))


def compare(before: Path, after: Path) -> int:
    old = {r["name"]: r for r in json.loads(before.read_text())}
    new = {r["name"]: r for r in json.loads(after.read_text())}
    differ = 0
    print("| instance | solved before / after | same plan | wall before / after (s) |")
    print("|---|---|---|---|")
    for name in [n for n in old if n in new]:
        a, b = old[name], new[name]
        same = a["solved"] == b["solved"] and (not a["solved"] or a["plan"] == b["plan"])
        differ += not same
        print(f"| {name} | {a['solved']} / {b['solved']} | {same} | {a['wall_s']:.3f} / {b['wall_s']:.3f} |")
    missing = old.keys() ^ new.keys()
    if missing:
        print(f"in one file only: {sorted(missing)}")
    return 1 if differ or missing else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plan")
    p.add_argument("out", type=Path)
    p.add_argument("--robots", default="6,8", help="team sizes of the generated instances (default 6,8)")
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--warehouse", type=int, default=0, help="warehouse instances, seeds 0 .. K-1 (default none)")
    p.add_argument("--time-limit", type=float, default=30.0)
    c = sub.add_parser("compare")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    args = parser.parse_args()
    if args.command == "plan":
        plan_all(args.out, [int(n) for n in args.robots.split(",")], args.seeds, args.time_limit, args.warehouse)
        return 0
    return compare(args.before, args.after)


if __name__ == "__main__":
    sys.exit(main())
