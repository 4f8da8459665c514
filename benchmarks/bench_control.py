"""Per-call solve time of every controller on the fixed 4-robot situation of ``pushr mpc bench``.

    python benchmarks/bench_control.py [--repeat 3] [--duration 4] [--json]

Each repeat runs :func:`experiments.studies.bench.bench_controller` (4 robots, 3 neighbours each, 50 Hz, 10 warm-up
calls per robot not counted); the figures are the median over repeats of each repeat's median / p95.  The
time is the controller's own ``Diagnostics.solve_ms``: the whole call (reference and limits, problem update,
solve).  Targets (issue 6): sampling < 0.5 ms, OSQP LTV < 2 ms, CasADi NMPC (1.5 s horizon, warm) < 15 ms.
"""

from __future__ import annotations

import platform

import numpy as np
from common import arguments, report  # benchmarks/common.py

from experiments.studies.bench import bench_controller
from pushr.control.factory import CONTROLLERS

TARGETS_MS = {"sampling": 0.5, "gp": 0.5, "ltv": 2.0, "nmpc": 15.0, "pushing-nmpc": 20.0}


def _target(ms: float | None) -> str:
    return f"< {ms:g} ms" if ms else ""


def main() -> None:
    parser = arguments(__doc__, repeat=3)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    args = parser.parse_args()
    rows = []
    for name in args.controllers.split(","):
        runs = [bench_controller(name, args.duration) for _ in range(args.repeat)]
        rows.append(
            {
                "controller": name,
                "solve_ms_median": float(np.median([np.median(r) for r in runs])),
                "solve_ms_p95": float(np.median([np.percentile(r, 95) for r in runs])),
                "solve_ms_max": float(max(r.max() for r in runs)),
                "calls": int(sum(r.size for r in runs)),
                "target_ms": TARGETS_MS.get(name),
            }
        )
    report(
        args.json,
        {"python": platform.python_version(), "rows": rows},
        ["| controller | median | p95 | max | target (median) |", "|---|---|---|---|---|"],
        rows,
        lambda r: (
            f"| {r['controller']} | {r['solve_ms_median']:.3f} ms | {r['solve_ms_p95']:.3f} ms | "
            f"{r['solve_ms_max']:.2f} ms | {_target(r['target_ms'])} |"
        ),
    )


if __name__ == "__main__":
    main()
