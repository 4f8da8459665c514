format: pushr-experiment/1
name: faults
description: >-
  Issue 19's faults: the pushr system on the eight scenarios in the kinematic plant, 20 trials per cell, under
  each injected fault (pushr.sim.faults; docs/simulation.md, Faults) with recovery on and off. A fault's unset
  parameters are drawn from each trial's seed (its own RNG stream), so a case's trials are reproducible and the
  on and off cases of one fault see the same draws.
systems: [pushr]
scenarios: [S2.a, S2.b, S3.a, S3.b, S3.c, S4.a, S4.b, S4.c]
plant: kinematic
trials: 20
first_seed: 0
overrides: {}
cases:
  - {name: friction, overrides: {faults: ["friction:mu=0.2"]}}
  - {name: friction-no-recovery, overrides: {faults: ["friction:mu=0.2"], recovery: false}}
  - {name: nudge, overrides: {faults: [nudge]}}
  - {name: nudge-no-recovery, overrides: {faults: [nudge], recovery: false}}
  - {name: stop, overrides: {faults: [stop]}}
  - {name: stop-no-recovery, overrides: {faults: [stop], recovery: false}}
  - {name: dropout, overrides: {faults: [dropout]}}
  - {name: dropout-no-recovery, overrides: {faults: [dropout], recovery: false}}
  - {name: delay, overrides: {faults: ["delay:steps=3"]}}
  - {name: delay-no-recovery, overrides: {faults: ["delay:steps=3"], recovery: false}}
