format: pushr-experiment/1
name: robustness
description: >-
  Robustness to friction mismatch and actuation delay: pushr, pushr-nmpc and gp (the untuned tracker) on S3.c,
  S4.a and S4.b, with the planner and the controllers assuming mu 0.25 (planner_mu: the planner's pushing limit
  derived for it, 0.175 rad, which the sampling MPCs clip to; the pushing NMPC's own mu is 0.25 by default), in
  simulators whose bumper-block friction is each of 0.15 ... 0.6, with 1 and 3 control periods of actuation
  delay, in the kinematic and the PyBullet plant; 20 seeds per cell. Open loop at the task level (no recovery),
  as the paper's systems, so that what the mismatch does to the trackers is not repaired by the supervisor.
systems: [pushr, pushr-nmpc, gp]
scenarios: [S3.c, S4.a, S4.b]
trials: 20
first_seed: 0
overrides: {planner_mu: 0.25, recovery: false}
grid:  # a case per combination (24), each its own config hash: plant=kinematic,delay_steps=1,sim_mu=0.15, ...
  plant: [kinematic, pybullet]
  delay_steps: [1, 3]
  sim_mu: [0.15, 0.2, 0.25, 0.3, 0.45, 0.6]
