format: pushr-scenario/1
name: mixed-sizes
description: 'Blocks of 0.1, 0.15 and 0.2 m (issue 17): each planned, simulated, checked and drawn at its own size'
workspace:
  bounds: [0.0, 0.0, 4.0, 5.0]
  arena: [-0.5, -0.5, 4.5, 5.5]
cell_size: 0.5
robots:
- id: car1
  start: [0.5, 0.0, 1.5708]
- id: car2
  start: [3.5, 0.0, 1.5708]
blocks:
- id: small
  start: [0.5, 1.5]
  goal: [0.5, 3.0]
  push_heading: 1.5708
  size: 0.1
- id: big
  start: [2.0, 2.0]
  goal: [2.0, 4.0]
  push_heading: 1.5708
  size: 0.2
- id: mid
  start: [3.5, 2.0]
  goal: [3.5, 4.0]
  push_heading: 1.5708
  size: 0.15
assignment:
  car1: [small, big]
  car2: [mid]
