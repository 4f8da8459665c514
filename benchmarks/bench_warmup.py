"""Warm-up of every controller: the compile/load time of a fresh process, and the first call with and without it.

    python benchmarks/bench_warmup.py [--repeat 3] [--controllers sampling,nhttc,nmpc] [--json]

Each repeat and controller runs in a new Python process (numba's on-disk cache as the install left it; nothing
compiled in memory): the S2.a plan's car1 controller is built, then either warmed up
(:func:`pushr.control.base.warm_up` on :func:`~pushr.control.base.start_observation`) and called, or called
cold.  Reported (medians over repeats, ms): ``warmup_ms``, the first call after the warm-up
(``first_call_warm_ms``), the first call of a cold process (``first_call_cold_ms``: what the first control
period of a trial paid before warm-up existed) and a later call (``steady_ms``), all ``Diagnostics.solve_ms``
except the warm-up (wall time of :func:`warm_up`).
"""

from __future__ import annotations

import json
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
from common import arguments, report  # benchmarks/common.py

ROOT = Path(__file__).resolve().parents[1]
CHILD = """
import json, sys
import numpy as np
from pushr.control.base import start_observation, warm_up
from pushr.control.factory import make_controller
from pushr.planning.pipeline import plan_for
from pushr.models.scenario_io import load_scenario

name, warm = sys.argv[1], sys.argv[2] == "warm"
whole = plan_for(load_scenario("S2.a"))
plan, other = whole.robot_plan("car1"), whole.robot_plan("car2")
controller = make_controller(name, plan)
obs = start_observation(plan, [other.poses[0]])
out = {"warmup_ms": warm_up(controller, obs) if warm else None}
controller(obs)
out["first_call_ms"] = controller.diagnostics.solve_ms
for _ in range(20):
    controller(obs)
out["steady_ms"] = controller.diagnostics.solve_ms
print(json.dumps(out))
"""


def run(name: str, warm: bool) -> dict[str, float]:
    done = subprocess.run(
        [sys.executable, "-c", CHILD, name, "warm" if warm else "cold"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def main() -> None:
    parser = arguments(__doc__, repeat=3)
    parser.add_argument("--controllers", default="sampling,gp,nhttc,nmpc,pushing-nmpc,ltv")
    args = parser.parse_args()
    rows = []
    for name in args.controllers.split(","):
        warm = [run(name, True) for _ in range(args.repeat)]
        cold = [run(name, False) for _ in range(args.repeat)]
        rows.append(
            {
                "controller": name,
                "warmup_ms": float(np.median([r["warmup_ms"] for r in warm])),
                "first_call_warm_ms": float(np.median([r["first_call_ms"] for r in warm])),
                "first_call_cold_ms": float(np.median([r["first_call_ms"] for r in cold])),
                "steady_ms": float(np.median([r["steady_ms"] for r in warm + cold])),
            }
        )
    report(
        args.json,
        {"python": platform.python_version(), "rows": rows},
        [
            "| controller | warm-up | first call after it | first call without it | later calls |",
            "|---|---|---|---|---|",
        ],
        rows,
        lambda r: (
            f"| {r['controller']} | {r['warmup_ms']:.0f} ms | {r['first_call_warm_ms']:.2f} ms | "
            f"{r['first_call_cold_ms']:.0f} ms | {r['steady_ms']:.2f} ms |"
        ),
    )


if __name__ == "__main__":
    main()
