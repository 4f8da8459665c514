format: pushr-experiment/1
name: ablation
description: >-
  The paper's ablation (Table I-III): its five systems, and pushr-nmpc (PuSHR's plans tracked by the
  pushing-aware NMPC; not in the paper), x eight scenarios x 100 trials in the kinematic plant
  with quasistatic blocks; robots' starts perturbed in a 5 cm disc by each trial's seed.
systems: [lc, ta-lc, gp, gp-ca, pushr, pushr-nmpc]  # the paper's five, then pushr-nmpc (not in the paper)
scenarios: [S2.a, S2.b, S3.a, S3.b, S3.c, S4.a, S4.b, S4.c]
plant: kinematic
trials: 100
first_seed: 0
overrides: {recovery: false}  # the paper's systems: open loop at the task level (no repairs)
