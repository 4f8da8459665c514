# Built-in scenario S4.c of the PuSHR paper, converted from the upstream benchmark ex8.yaml.
# Regenerate with: python -m experiments.scenarios.build UPSTREAM_DIR
format: pushr-scenario/1
name: S4.c
description: 'PuSHR paper scenario S4.c: 4 robots, 3 blocks (upstream ex8)'
workspace:
  bounds: [0.0, 0.0, 4.0, 6.0]
  arena: [-0.5, -0.5, 4.5, 6.5]
cell_size: 0.5
robots:
- id: car1
  start: [4.0, 0.0, 1.5708]
- id: car2
  start: [2.0, 6.0, -1.5708]
- id: car3
  start: [0.5, 0.0, 1.5708]
- id: car4
  start: [0.0, 6.0, -1.5708]
blocks:
- id: block1
  start: [1.5, 3.0]
  goal: [4.0, 6.0]
  push_heading: 1.5708
  goal_heading: 0.0
- id: block2
  start: [2.5, 3.5]
  goal: [3.0, 0.0]
  push_heading: -1.5708
  goal_heading: -1.5708
- id: block3
  start: [0.5, 3.5]
  goal: [0.0, 0.0]
  push_heading: -1.5708
  goal_heading: -1.5708
provenance:
  source: ex8.yaml
  source_sha256: c36cc8f79d5d4a2b123c71b0acbccae94b63d162fa2c06d89dd01249874e818c
  format: upstream-tasks
  randomness: [0.0, 0.0, 0.0]
  paper_label: S4.c
  repository: github.com/prl-mushr/mushr_pixelart_mpc
  commit: 21598184ead10bc4ba84a285510d973cb0e83d10
  path: benchmarks/ex8.yaml
