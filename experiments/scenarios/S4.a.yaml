# Built-in scenario S4.a of the PuSHR paper, converted from the upstream benchmark ex3.yaml.
# Regenerate with: python -m experiments.scenarios.build UPSTREAM_DIR
format: pushr-scenario/1
name: S4.a
description: 'PuSHR paper scenario S4.a: 4 robots, 4 blocks (upstream ex3)'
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
  start: [0.0, 0.0, 1.5708]
- id: car4
  start: [0.0, 6.0, -1.5708]
blocks:
- id: block1
  start: [1.5, 3.0]
  goal: [4.0, 6.0]
  push_heading: 1.5708
  goal_heading: 0.0
- id: block2
  start: [3.5, 3.0]
  goal: [0.0, 6.0]
  push_heading: 1.5708
  goal_heading: 3.1415
- id: block3
  start: [2.5, 3.5]
  goal: [3.0, 0.0]
  push_heading: -1.5708
  goal_heading: -1.5708
- id: block4
  start: [0.5, 3.5]
  goal: [0.0, 0.0]
  push_heading: -1.5708
  goal_heading: -1.5708
assignment:
  car1: [block1]
  car2: [block2]
  car3: [block3]
  car4: [block4]
provenance:
  source: ex3.yaml
  source_sha256: 1616107265659f20e086b62260d3e4bd19c7ed4cea74afe9b850dc8a6a9f9487
  format: upstream-waypoints
  randomness: [0.0, 0.0, 0.0]
  paper_label: S4.a
  repository: github.com/prl-mushr/mushr_pixelart_mpc
  commit: 21598184ead10bc4ba84a285510d973cb0e83d10
  path: benchmarks/ex3.yaml
