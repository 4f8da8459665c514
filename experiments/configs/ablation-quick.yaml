format: pushr-experiment/1
name: ablation-quick
description: >-
  The ablation with 5 trials per cell (seeds 0-4): the same trials as the first five of `ablation`, so a full
  run on the same database resumes from it.
systems: [lc, ta-lc, gp, gp-ca, pushr, pushr-nmpc]  # the paper's five, then pushr-nmpc (not in the paper)
scenarios: [S2.a, S2.b, S3.a, S3.b, S3.c, S4.a, S4.b, S4.c]
plant: kinematic
trials: 5
first_seed: 0
overrides: {recovery: false}  # the paper's systems: open loop at the task level (no repairs)
