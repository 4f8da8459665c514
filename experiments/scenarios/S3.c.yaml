# Built-in scenario S3.c of the PuSHR paper, converted from the upstream benchmark ex9.yaml.
# Regenerate with: python -m experiments.scenarios.build UPSTREAM_DIR
format: pushr-scenario/1
name: S3.c
description: 'PuSHR paper scenario S3.c: 3 robots, 4 blocks (upstream ex9)'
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
  start: [2.0, 0.0, 1.5708]
blocks:
- id: block1
  start: [3.5, 3.0]
  goal: [0.0, 6.0]
  push_heading: 1.5708
  goal_heading: 3.1415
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
- id: block4
  start: [1.5, 3.0]
  goal: [4.0, 6.0]
  push_heading: 1.5708
  goal_heading: 0.0
provenance:
  source: ex9.yaml
  source_sha256: ddd1cfcb71b5170ed6a97ce67e847c07b340f1ed6f4bb99410e028112ec3a261
  format: upstream-tasks
  randomness: [0.0, 0.0, 0.0]
  ignored: [car4]
  paper_label: S3.c
  repository: github.com/prl-mushr/mushr_pixelart_mpc
  commit: 21598184ead10bc4ba84a285510d973cb0e83d10
  path: benchmarks/ex9.yaml
  note: the file lists a 4th car; num_agent is 3
