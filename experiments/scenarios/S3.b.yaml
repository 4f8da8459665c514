# Built-in scenario S3.b of the PuSHR paper, converted from the upstream benchmark ex5.yaml.
# Regenerate with: python -m experiments.scenarios.build UPSTREAM_DIR
format: pushr-scenario/1
name: S3.b
description: 'PuSHR paper scenario S3.b: 3 robots, 3 blocks (upstream ex5)'
workspace:
  bounds: [0.0, 0.0, 4.0, 6.0]
  arena: [-0.5, -0.5, 4.5, 6.5]
cell_size: 0.5
robots:
- id: car1
  start: [4.0, 0.0, 1.5708]
- id: car2
  start: [0.5, 6.0, -1.5708]
- id: car3
  start: [3.0, 6.0, -1.5708]
blocks:
- id: block1
  start: [1.0, 3.0]
  goal: [2.0, 0.0]
  push_heading: -1.5708
  goal_heading: -1.5708
- id: block2
  start: [2.0, 3.5]
  goal: [0.0, 6.0]
  push_heading: 3.1415
  goal_heading: 1.5708
- id: block3
  start: [2.0, 2.5]
  goal: [0.0, 0.0]
  push_heading: 3.1415
  goal_heading: -1.5708
assignment:
  car1: [block1]
  car2: [block2]
  car3: [block3]
provenance:
  source: ex5.yaml
  source_sha256: 51fe5328f8f5813378fe77d0f18a7dd8537f85bd26dcc026b3cd895173015633
  format: upstream-waypoints
  randomness: [0.0, 0.0, 0.0]
  paper_label: S3.b
  repository: github.com/prl-mushr/mushr_pixelart_mpc
  commit: 21598184ead10bc4ba84a285510d973cb0e83d10
  path: benchmarks/ex5.yaml
