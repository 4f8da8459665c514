format: pushr-experiment/1
name: robustness-speed-aware
description: >-
  The robustness study's pushing NMPC with the speed-aware stable set (stable_set speed-aware: the motion cone
  at each step's speed, docs/pushing.md) instead of the quasistatic one, in the PyBullet plant (the kinematic
  plant's quasistatic blocks need no centripetal force, so there the speed-aware set is only more cautious):
  pushr-nmpc on S3.c, S4.a and S4.b, simulated mu 0.15 ... 0.6 with 0.25 assumed, delays 1 and 3 periods, 20
  seeds. Its trials pair with the `robustness` config's PyBullet pushr-nmpc trials (the same seeds and plans);
  the two decide the pushing NMPC's default stable set.
systems: [pushr-nmpc]
scenarios: [S3.c, S4.a, S4.b]
plant: pybullet
trials: 20
first_seed: 0
overrides: {planner_mu: 0.25, recovery: false, controller_options: {stable_set: speed-aware}}
grid:
  delay_steps: [1, 3]
  sim_mu: [0.15, 0.2, 0.25, 0.3, 0.45, 0.6]
