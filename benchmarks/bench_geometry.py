"""Throughput of the domain model's hot paths: arc integration and footprint collision tests.

    python benchmarks/bench_geometry.py [--repeat 7] [--json]

Prints the median time per call over ``--repeat`` runs of many calls each.
The cases are the shapes later layers use: the sampling MPC rolls out 30
control sequences of 12 steps; a planner checks a batch of successor states
against the other robots' footprints; a checker tests all pairs of 8 robots.
"""

from __future__ import annotations

import json
import platform
import timeit

import numpy as np
from common import arguments  # benchmarks/common.py

from pushr.models.car import CarParams
from pushr.models.footprint import Footprint, footprints_overlap, pairwise_overlap
from pushr.models.kinematics import rollout


def cases() -> dict[str, tuple[object, int]]:
    rng = np.random.default_rng(0)
    car = CarParams()
    fp = Footprint.car_pushing(car)
    controls = np.stack([np.full((30, 12), 0.4), rng.uniform(-0.38, 0.38, (30, 12))], axis=-1)
    start = np.array([1.0, 1.0, 0.3])
    batch = fp.place(rng.uniform([0, 0, -np.pi], [4, 6, np.pi], size=(1000, 3)))
    others = fp.place(rng.uniform([0, 0, -np.pi], [4, 6, np.pi], size=(7, 3)))
    eight = fp.place(rng.uniform([0, 0, -np.pi], [4, 6, np.pi], size=(8, 3)))
    poses = rng.uniform([0, 0, -np.pi], [4, 6, np.pi], size=(1000, 3))
    return {
        "rollout 30 sequences x 12 steps": (lambda: rollout(start, controls, 0.125, car.wheelbase), 200),
        "place 1000 car+block footprints": (lambda: fp.place(poses), 200),
        "1000 footprints vs 7 robots (car+block)": (
            lambda: footprints_overlap(batch[:, None], others[None, :]),
            20,
        ),
        "all pairs of 8 robots (car+block)": (lambda: pairwise_overlap(eight), 500),
    }


def main() -> None:
    parser = arguments(__doc__, repeat=7)
    args = parser.parse_args()
    results = {}
    for name, (fn, number) in cases().items():
        times = timeit.repeat(fn, number=number, repeat=args.repeat)  # type: ignore[arg-type]
        results[name] = 1e3 * float(np.median(times)) / number
    if args.json:
        print(json.dumps({"machine": platform.processor() or platform.machine(), "ms_per_call": results}, indent=2))
        return
    print(f"{'case':<45} {'ms/call':>10}")
    for name, ms in results.items():
        print(f"{name:<45} {ms:>10.4f}")


if __name__ == "__main__":
    main()
