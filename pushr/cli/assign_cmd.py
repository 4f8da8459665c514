"""``pushr assign``: which robot pushes which blocks (ECBS-TA, the manual baseline, exhaustive search)."""

from __future__ import annotations

import argparse
from typing import Any

from pushr.cli.common import add_json_flag, add_scenario_argument, finite_float, flags_for, print_json


def register(groups: Any) -> None:
    p = groups.add_parser("assign", help="assign blocks to robots (ECBS-TA, manual median baseline, exhaustive)")
    add_scenario_argument(p)
    p.add_argument(
        "--method",
        choices=("ecbs-ta", "manual", "exhaustive"),
        default="ecbs-ta",
        help="ecbs-ta (PuSHR, default), manual (the baselines' median assignment) or exhaustive",
    )
    p.add_argument(
        "--cost",
        choices=("grid", "kinematic"),
        default="grid",
        help="grid moves (the paper, default) or Dubins/Reeds-Shepp leg lengths for the car",
    )
    p.add_argument("--w", type=finite_float, default=1.3, help="ECBS suboptimality bound w >= 1 (default 1.3)")
    p.add_argument(
        "--cell",
        type=finite_float,
        default=None,
        metavar="M",
        help="grid cell (default: the scenario's, else 0.5 m)",
    )
    p.add_argument(
        "--mu",
        type=finite_float,
        default=None,
        help="kinematic cost: derive the pushing radius from this friction (default: the paper's 0.17 rad)",
    )
    p.add_argument(
        "--time-limit", type=finite_float, default=60.0, metavar="S", help="search time limit (default 60 s)"
    )
    add_json_flag(p)
    p.set_defaults(handler=cmd_assign)


def cmd_assign(args: argparse.Namespace) -> int:
    from pushr.api import assign, load_scenario

    scenario = load_scenario(args.scenario)
    with flags_for({"time_limit": "--time-limit"}):
        result = assign(scenario, args.method, args.cost, args.w, args.cell, args.mu, args.time_limit)
    if args.json:
        print_json({"scenario": scenario.name, **result.to_dict()})
        return 0
    print(
        f"{scenario.name}: {result.method}, {result.cost_model} cost, w {result.w:g}, cell {result.cell:g} m: "
        f"cost {result.cost:.6g} {result.cost_unit}, {len(result.rounds)} round(s), {1e3 * result.runtime_s:.1f} ms "
        f"({result.high_level_expanded} high-level / {result.low_level_expanded} low-level expansions)"
    )
    for robot, blocks in result.assignment.items():
        print(f"  {robot:<8} -> {', '.join(blocks) if blocks else '(idle)'}")
    if result.ranking is not None:
        costs = [r.cost for r in result.ranking]
        print(f"  manual = rank {len(costs) // 2 + 1} of {len(costs)} (costs {min(costs):.6g} .. {max(costs):.6g})")
    return 0
