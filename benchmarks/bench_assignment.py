"""Task-assignment time: the eight paper scenarios and generated 8-robot, 8-block instances.

    python benchmarks/bench_assignment.py [--repeat 5] [--seeds 5] [--json]

Times ``pushr.assignment.solve.assign`` in-process (scenario already loaded), the
median over ``--repeat`` runs, for ECBS-TA with the grid cost (the paper's) and
the kinematic cost.  Targets (issue 4): every scenario under 100 ms; an 8-robot,
8-block instance in an 8 m x 8 m workspace under 1 s.
"""

from __future__ import annotations

import statistics
import time

from common import arguments, report  # benchmarks/common.py

from experiments.generated import generated_scenario
from pushr.assignment.solve import assign
from pushr.models.scenario_io import builtin_names, load_scenario


def timed(scenario, repeat: int, **kwargs) -> tuple[float, object]:  # type: ignore[no-untyped-def]
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = assign(scenario, **kwargs)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def main() -> None:
    parser = arguments(__doc__, repeat=5)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    assign(load_scenario("S2.a"))  # warm caches and imports
    rows = []
    for name in builtin_names():
        s = load_scenario(name)
        grid_s, grid = timed(s, args.repeat)
        kin_s, kin = timed(s, args.repeat, cost_model="kinematic")
        rows.append(
            {
                "instance": name,
                "grid_ms": 1e3 * grid_s,
                "kinematic_ms": 1e3 * kin_s,
                "rounds": len(grid.rounds),
                "high_level": grid.high_level_expanded,  # type: ignore[attr-defined]
                "low_level": grid.low_level_expanded,
            }
        )  # type: ignore[attr-defined]
    for seed in range(args.seeds):
        s = generated_scenario(8, 8, size=8.0, seed=seed)
        grid_s, grid = timed(s, args.repeat)
        kin_s, _ = timed(s, args.repeat, cost_model="kinematic")
        rows.append(
            {
                "instance": f"8 robots, 8 blocks, 8 m, seed {seed}",
                "grid_ms": 1e3 * grid_s,
                "kinematic_ms": 1e3 * kin_s,
                "rounds": len(grid.rounds),  # type: ignore[attr-defined]
                "high_level": grid.high_level_expanded,
                "low_level": grid.low_level_expanded,
            }
        )  # type: ignore[attr-defined]
    report(
        args.json,
        rows,
        [f"{'instance':<36} {'grid ms':>9} {'kinematic ms':>13} {'rounds':>6} {'HL':>5} {'LL':>7}"],
        rows,
        lambda r: (
            f"{r['instance']:<36} {r['grid_ms']:>9.1f} {r['kinematic_ms']:>13.1f} {r['rounds']:>6} "
            f"{r['high_level']:>5} {r['low_level']:>7}"
        ),
    )


if __name__ == "__main__":
    main()
