# Built-in scenario S2.b of the PuSHR paper, converted from the upstream benchmark ex4.yaml.
# Regenerate with: python -m experiments.scenarios.build UPSTREAM_DIR
format: pushr-scenario/1
name: S2.b
description: 'PuSHR paper scenario S2.b: 2 robots, 2 blocks (upstream ex4)'
workspace:
  bounds: [0.0, 0.0, 4.0, 6.0]
  arena: [-0.5, -0.5, 4.5, 6.5]
cell_size: 0.25
robots:
- id: car1
  start: [2.0, 0.0, 1.57]
- id: car2
  start: [0.5, 0.0, 1.57]
blocks:
- id: block1
  start: [0.75, 2.0]
  goal: [0.0, 6.0]
  push_heading: 1.57
  goal_heading: 1.7
- id: block2
  start: [1.6, 2.5]
  goal: [4.0, 6.0]
  push_heading: 1.57
  goal_heading: 0.8
assignment:
  car1: [block1]
  car2: [block2]
provenance:
  source: ex4.yaml
  source_sha256: 6bc4cdcc7ea4f955c1b59ae28d1c5b3fb5bf933a46c178bc0351b182ae27a9c7
  format: upstream-waypoints
  randomness: [0.0, 0.0, 0.0]
  paper_label: S2.b
  repository: github.com/prl-mushr/mushr_pixelart_mpc
  commit: 21598184ead10bc4ba84a285510d973cb0e83d10
  path: benchmarks/ex4.yaml
  note: 'written at scale 4: a 0.25 m task-assignment grid'
