"""``pushr demo``: the README's main job on the built-in scenario S4.a.

For now the demo loads S4.a, validates it and draws it; later layers
(assignment, planning, control, execution) extend it to the full system.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .common import add_json_flag, print_json

DEMO_SCENARIO = "S4.a"


def register(groups: Any) -> None:
    p = groups.add_parser("demo", help=f"run the system on the built-in scenario {DEMO_SCENARIO} and write pictures")
    p.add_argument("--out", default="pushr-demo", metavar="DIR", help="folder for the outputs (default: ./pushr-demo)")
    add_json_flag(p)
    p.set_defaults(handler=cmd_demo)


def cmd_demo(args: argparse.Namespace) -> int:
    from ..scenario_io import load_scenario
    from ..viz import save_figure, scenario_figure

    scenario = load_scenario(DEMO_SCENARIO)
    out = Path(args.out)
    png = out / f"{scenario.name}-scenario.png"
    save_figure(scenario_figure(scenario), png, field="--out")
    if args.json:
        print_json(
            {
                "scenario": scenario.name,
                "valid": True,
                "robots": len(scenario.robots),
                "blocks": len(scenario.blocks),
                "outputs": {"scenario_png": str(png)},
            }
        )
        return 0
    print(f"scenario {scenario.name} (valid): {len(scenario.robots)} robots, {len(scenario.blocks)} blocks")
    for r in scenario.robots:
        x, y, yaw = r.start.as_tuple()
        print(f"  robot {r.id:<8} start x={x:5.2f} m  y={y:5.2f} m  yaw={yaw:+.3f} rad")
    for b in scenario.blocks:
        print(
            f"  block {b.id:<8} start ({b.start[0]:.2f}, {b.start[1]:.2f}) -> goal ({b.goal[0]:.2f}, {b.goal[1]:.2f})"
        )
    print(f"outputs in {out}/:")
    print(f"  {png.name}  (the scenario: cars at their starts, blocks as squares, goals as circles)")
    return 0
