format: pushr-experiment/1
name: robustness-speed-aware-plans
description: >-
  The speed-aware stable set on plans that respect it: pushr-nmpc in PyBullet on S3.c, S4.a and S4.b, planned
  with push turns up to 0.153 rad (plan_steer: the speed-aware limit of mu 0.25 at 0.4 m/s, `pushr mechanics
  derive --mu 0.25 --speed 0.4`, instead of the quasistatic 0.175 rad) and tracked with the quasistatic or the
  speed-aware stable set (controller_options), simulated mu 0.2, 0.25 and 0.3 with 0.25 assumed, 5 seeds. The
  `robustness-speed-aware` config tracks the quasistatic plans (0.175 rad turns), which the speed-aware set
  cannot follow; here both sets get the same plans, made for the stricter one.
systems: [pushr-nmpc]
scenarios: [S3.c, S4.a, S4.b]
plant: pybullet
trials: 5
first_seed: 0
overrides: {planner_mu: 0.25, plan_steer: 0.153, recovery: false}
grid:
  controller_options: [{stable_set: quasistatic}, {stable_set: speed-aware}]
  sim_mu: [0.2, 0.25, 0.3]
