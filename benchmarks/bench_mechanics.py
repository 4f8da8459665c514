"""Cost of the stable-pushing derivation and of its pybullet validation.

    python benchmarks/bench_mechanics.py [--repeat 7] [--pybullet] [--json]

- build: constructing the CasADi functions (once per process);
- one evaluation: ``steering_limit(mu)`` after the build (what a planner pays per query);
- 1000-point sweep: ``steering_limits(mu_array)`` over 1000 values of mu (mapped CasADi function);
- sliding model: one ``quasistatic_contact`` call (what the simulator pays per pushed block and step);
- with ``--pybullet``: one 2 m push run and one empirical R_min bisection per mu in {0.2, 0.3, 0.4, 0.6, 0.8}.
"""

from __future__ import annotations

import json
import time
import timeit

import numpy as np
from common import arguments  # benchmarks/common.py


def main() -> None:
    parser = arguments(__doc__, repeat=7)
    parser.add_argument("--pybullet", action="store_true")
    args = parser.parse_args()

    t0 = time.perf_counter()
    from pushing_mechanics.derivation import ellipsoid_function, motion_cone_function, stable_function

    ellipsoid_function(), stable_function(), motion_cone_function()
    build_ms = 1e3 * (time.perf_counter() - t0)

    from pushing_mechanics.geometry import PusherGeometry
    from pushing_mechanics.limits import steering_limit, steering_limits
    from pushing_mechanics.sliding import car_pusher_twist, quasistatic_contact

    mus = np.linspace(0.1, 0.9, 1000)
    steering_limits(mus)  # build the 1000-wide map once
    g = PusherGeometry()
    vp = car_pusher_twist(0.4, 0.3, g.wheelbase, g.axle_to_block)
    cases = {
        "steering_limit(mu), one evaluation": (lambda: steering_limit(0.3), 200),
        "steering_limits over 1000 values of mu": (lambda: steering_limits(mus), 50),
        "steering_limits, stable model, 1000 values": (lambda: steering_limits(mus, model="stable"), 50),
        "quasistatic_contact, one call (sliding)": (lambda: quasistatic_contact(vp, 0.25, g.half_side, g.c), 500),
    }
    results: dict[str, float] = {"build CasADi functions (once)": build_ms}
    for name, (fn, number) in cases.items():
        times = timeit.repeat(fn, number=number, repeat=args.repeat)
        results[name] = 1e3 * float(np.median(times)) / number

    pybullet_rows = []
    if args.pybullet:
        from pushing_mechanics.pybullet_validation import PushSetup, empirical_min_radius, push_arc

        for mu in (0.2, 0.3, 0.4, 0.6, 0.8):
            setup = PushSetup(mu=mu)
            guess = steering_limit(mu).r_min_m
            run = push_arc(setup, 1.5 * guess)
            found = empirical_min_radius(setup, guess)
            pybullet_rows.append(
                {
                    "mu": mu,
                    "one_run_s": run.wall_s,
                    "bisection_s": found.wall_s,
                    "runs": len(found.runs),
                    "empirical_r_min_m": found.r_min_m,
                }
            )

    if args.json:
        print(json.dumps({"ms": results, "pybullet": pybullet_rows}, indent=2))
        return
    print(f"{'case':<48} {'ms':>10}")
    for name, ms in results.items():
        print(f"{name:<48} {ms:>10.4f}")
    for row in pybullet_rows:
        print(
            f"pybullet mu {row['mu']:.1f}: one 2 m run {row['one_run_s']:.2f} s, bisection {row['bisection_s']:.1f} s "
            f"({row['runs']} runs), empirical R_min {row['empirical_r_min_m']:.3f} m"
        )


if __name__ == "__main__":
    main()
