# Built-in scenario S2.a of the PuSHR paper, converted from the upstream benchmark ex1.yaml.
# Regenerate with: python -m experiments.scenarios.build UPSTREAM_DIR
format: pushr-scenario/1
name: S2.a
description: 'PuSHR paper scenario S2.a: 2 robots, 2 blocks (upstream ex1)'
workspace:
  bounds: [0.0, 0.0, 4.0, 6.0]
  arena: [-0.5, -0.5, 4.5, 6.5]
cell_size: 0.5
robots:
- id: car1
  start: [0.0, 0.0, 1.5708]
- id: car2
  start: [4.0, 0.0, 1.5708]
blocks:
- id: block1
  start: [1.0, 4.0]
  goal: [4.0, 6.0]
  push_heading: 1.5708
  goal_heading: 0.0
- id: block2
  start: [3.0, 4.0]
  goal: [0.0, 6.0]
  push_heading: 1.5708
  goal_heading: 3.1415
assignment:
  car1: [block1]
  car2: [block2]
provenance:
  source: ex1.yaml
  source_sha256: 01e5904d06bb2dfda510afce1c7cdc96a9c95eb72cfce2b070e6b89a933ed5fc
  format: upstream-waypoints
  randomness: [0.0, 0.0, 0.0]
  paper_label: S2.a
  repository: github.com/prl-mushr/mushr_pixelart_mpc
  commit: 21598184ead10bc4ba84a285510d973cb0e83d10
  path: benchmarks/ex1.yaml
