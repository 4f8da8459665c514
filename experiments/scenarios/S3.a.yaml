# Built-in scenario S3.a of the PuSHR paper, converted from the upstream benchmark ex2.yaml.
# Regenerate with: python -m experiments.scenarios.build UPSTREAM_DIR
format: pushr-scenario/1
name: S3.a
description: 'PuSHR paper scenario S3.a: 3 robots, 3 blocks (upstream ex2)'
workspace:
  bounds: [0.0, 0.0, 4.0, 6.0]
  arena: [-0.5, -0.5, 4.5, 6.5]
cell_size: 0.5
robots:
- id: car1
  start: [4.0, 0.0, 1.5708]
- id: car2
  start: [2.5, 6.0, -1.5708]
- id: car3
  start: [0.0, 0.0, 1.5708]
blocks:
- id: block1
  start: [1.0, 3.0]
  goal: [4.0, 6.0]
  push_heading: 1.5708
  goal_heading: 0.0
- id: block2
  start: [3.0, 3.0]
  goal: [0.0, 6.0]
  push_heading: 1.5708
  goal_heading: 3.1415
- id: block3
  start: [2.0, 3.5]
  goal: [3.0, 0.0]
  push_heading: -1.5708
  goal_heading: -1.5708
assignment:
  car1: [block1]
  car2: [block2]
  car3: [block3]
provenance:
  source: ex2.yaml
  source_sha256: 9a14cf54ef3ee8be446b9fd689bf0b5c7f61164472c3ffd331454375dfebdd92
  format: upstream-waypoints
  randomness: [0.05, 0.05, 0.0]
  paper_label: S3.a
  repository: github.com/prl-mushr/mushr_pixelart_mpc
  commit: 21598184ead10bc4ba84a285510d973cb0e83d10
  path: benchmarks/ex2.yaml
