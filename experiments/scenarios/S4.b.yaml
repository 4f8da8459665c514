# Built-in scenario S4.b of the PuSHR paper, converted from the upstream benchmark ex6.yaml.
# Regenerate with: python -m experiments.scenarios.build UPSTREAM_DIR
format: pushr-scenario/1
name: S4.b
description: 'PuSHR paper scenario S4.b: 4 robots, 4 blocks (upstream ex6)'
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
  start: [1.0, 0.0, 1.5708]
- id: car4
  start: [3.0, 6.0, -1.5708]
blocks:
- id: block1
  start: [1.0, 3.5]
  goal: [2.0, 0.0]
  push_heading: -1.5708
  goal_heading: -1.5708
- id: block2
  start: [2.0, 3.5]
  goal: [0.0, 6.0]
  push_heading: 3.1415
  goal_heading: 1.5708
- id: block3
  start: [2.0, 3.0]
  goal: [0.0, 0.5]
  push_heading: 3.1415
  goal_heading: -1.5708
- id: block4
  start: [1.5, 3.5]
  goal: [4.0, 6.0]
  push_heading: 1.5708
  goal_heading: 0.0
provenance:
  source: ex6.yaml
  source_sha256: 4ea16a8200a18eae252d8b73eb895d742d2180f0fdf2a34dc97a73605a0a2ab7
  format: upstream-tasks
  randomness: [0.0, 0.0, 0.0]
  paper_label: S4.b
  repository: github.com/prl-mushr/mushr_pixelart_mpc
  commit: 21598184ead10bc4ba84a285510d973cb0e83d10
  path: benchmarks/ex6.yaml
