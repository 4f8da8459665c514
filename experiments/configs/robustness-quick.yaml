format: pushr-experiment/1
name: robustness-quick
description: >-
  The robustness study in small: S4.a and S4.b, simulated mu 0.15, 0.25 and 0.6, 3 seeds per cell (seeds 0-2),
  both delays and both plants. Its cases are cases of `robustness` (the same overrides, so the same config
  hashes) and its seeds the first of its seeds: a full run on the same database resumes from it.
systems: [pushr, pushr-nmpc, gp]
scenarios: [S4.a, S4.b]
trials: 3
first_seed: 0
overrides: {planner_mu: 0.25, recovery: false}
grid:
  plant: [kinematic, pybullet]
  delay_steps: [1, 3]
  sim_mu: [0.15, 0.25, 0.6]
