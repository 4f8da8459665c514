"""A new bumper material: how tightly may the car turn while pushing, and what does a plan look like with it?

    python examples/steering_limit.py [OUT_DIR]

Derives the stable-pushing steering limit for a bumper-block friction of 0.4 (both models, and at the car's push
speed), sweeps it over mu = 0.1 ... 0.9, and plans the paper's scenario S2.a with the new limit.  Writes into
OUT_DIR (default: a new temporary folder): ``limit.json`` (the derived limit), ``sweep.csv`` and ``sweep.png``
(the limit against mu), ``plan.json`` (the plan, checked).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

import pushr

MU = 0.4  # bumper-block friction of the new material
SPEED = 0.4  # m/s: the car's push speed

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="pushr-limit-"))
out.mkdir(parents=True, exist_ok=True)

# 1. The limit for this friction: R_min (m) and phi_push (rad) per model, and what the car can use.
limit = pushr.derive_limit(MU, speed=SPEED)
for model, value in limit.limits.items():
    print(f"{model:>9}: R_min {value.r_min_m:.3f} m, phi_push {value.steer_max_rad:.3f} rad", end=", ")
    print(f"usable {value.usable_steer_rad:.3f} rad")
if limit.speed_aware is not None:
    print(f"at {SPEED} m/s: R_min {limit.speed_aware.r_min_m:.3f} m (the block's centripetal force: a wider turn)")
for warning in limit.warnings["ellipsoid"]:
    print("caution:", warning)
(out / "limit.json").write_text(limit.to_json())

# 2. The same over a range of friction: a table and its plot.
sweep = pushr.sweep_limits(np.round(np.arange(0.1, 0.91, 0.05), 2))
sweep.write_csv(out / "sweep.csv")
sweep.figure().savefig(out / "sweep.png", dpi=100)
print(f"swept {len(sweep)} values of mu")
print(sweep.frame[["mu", "ellipsoid_r_min_m", "stable_r_min_m", "ellipsoid_usable_steer_rad"]].head(3))

# 3. Plan with the new limit (the planner derives it from mu) and check the plan independently.
planned = pushr.plan("S2.a", mu=MU)
planned.save(out / "plan.json")
check = pushr.check_plan(out / "plan.json")
print(f"S2.a planned with mu {MU}: makespan {planned.makespan_s:.1f} s, valid: {check.valid}")
print(f"wrote {out}")
