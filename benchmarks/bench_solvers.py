"""The formal MPCs' NLP solvers against IPOPT and the sampling MPC on the fixed 4-robot situation of `mpc bench`.

    python benchmarks/bench_solvers.py [--repeat 3] [--duration 4] [--json] [--out ROWS.json]

Per repeat and case, :func:`experiments.studies.bench.bench_controllers` runs the controller on 4 robots with 3
neighbours each at 50 Hz (10 warm-up calls per robot not counted; the time is ``Diagnostics.solve_ms``, the
whole control call) and, for a fast NLP solver, an IPOPT twin on the same observations outside the timing:
``dv``/``dsteer`` are |command - IPOPT's command| per call.  The references are measured in the same run: each
NMPC with IPOPT, and the sampling MPC.  The figures are medians over repeats of each repeat's median / p95
(``max``: over every call).  ``--out`` writes the rows as the JSON list ``pushr figures --bench`` reads.
Targets (issue 21): ``nmpc`` and ``pushing-nmpc`` median <= 0.5 ms, p95 <= 1.5 ms; ``ltv`` <= 0.5 ms.
"""

from __future__ import annotations

import json
import platform
from typing import Any

import numpy as np
from common import arguments, report  # benchmarks/common.py

from experiments.studies.bench import bench_controllers
from pushr.control.params import NLP_SOLVERS


def _median_row(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """One case's row: the medians over repeats (the max of maxima)."""
    row = dict(runs[0])
    for key in row:
        if key.endswith(("_median", "_p95")):
            row[key] = float(np.median([r[key] for r in runs]))
    row["solve_ms_max"] = float(max(r["solve_ms_max"] for r in runs))
    row["calls"] = int(sum(r["calls"] for r in runs))
    return row


def main() -> None:
    parser = arguments(__doc__, repeat=3)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--controllers", default="nmpc,pushing-nmpc,ltv,sampling")
    parser.add_argument("--solvers", default=",".join(NLP_SOLVERS))
    parser.add_argument("--out", help="also write the rows (JSON list) here")
    args = parser.parse_args()
    names, solvers = args.controllers.split(","), args.solvers.split(",")
    repeats = [bench_controllers(names, args.duration, solvers=solvers) for _ in range(args.repeat)]
    rows = [_median_row([rep[i] for rep in repeats]) for i in range(len(repeats[0]))]
    ipopt = {r["controller"]: r["solve_ms_median"] for r in rows if r.get("solver") == "ipopt"}
    sampling = next((r["solve_ms_median"] for r in rows if r["controller"] == "sampling"), None)
    for r in rows:
        if r["controller"] in ipopt:
            r["ratio_to_ipopt"] = r["solve_ms_median"] / ipopt[r["controller"]]
        if sampling:
            r["ratio_to_sampling"] = r["solve_ms_median"] / sampling
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(rows, fh, indent=2)
    report(
        args.json,
        {"python": platform.python_version(), "rows": rows},
        [
            "| controller | solver | median | p95 | max | / IPOPT | / sampling | dv median, p95 | dsteer median, p95 |",
            "|---|---|---|---|---|---|---|---|---|",
        ],
        rows,
        lambda r: (
            f"| {r['controller']} | {r.get('solver', '')} | {r['solve_ms_median']:.3f} ms | {r['solve_ms_p95']:.3f} ms"
            f" | {r['solve_ms_max']:.1f} ms | {_ratio(r.get('ratio_to_ipopt'))} | {_ratio(r.get('ratio_to_sampling'))}"
            f" | {_pair(r, 'dv', 'm/s')} | {_pair(r, 'dsteer', 'rad')} |"
        ),
    )


def _ratio(value: float | None) -> str:
    return "" if value is None else f"{value:.2f}"


def _pair(row: dict[str, Any], key: str, unit: str) -> str:
    if f"{key}_median" not in row or row.get("solver") == "ipopt":
        return ""
    return f"{row[f'{key}_median']:.1e}, {row[f'{key}_p95']:.1e} {unit}"


if __name__ == "__main__":
    main()
