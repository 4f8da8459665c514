# libMultiRobotPlanning test/mapfta_simple1_a3.yaml; cost 5, agent0 ends at (3, 0) at t = 3
map:
  dimensions: [5, 2]
  obstacles: [[0, 1], [1, 1], [3, 1], [4, 1]]
agents:
  - {name: agent0, start: [0, 0], potentialGoals: [[3, 0]]}
  - {name: agent1, start: [1, 0], potentialGoals: []}
