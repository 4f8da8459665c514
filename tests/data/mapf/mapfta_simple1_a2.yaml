# libMultiRobotPlanning test/mapfta_simple1_a2.yaml; cost 6 (agent1 has no goal), agent0 ends at (4, 0) at t = 4, agent1 at (2, 1)
map:
  dimensions: [5, 2]
  obstacles: [[0, 1], [1, 1], [3, 1], [4, 1]]
agents:
  - {name: agent0, start: [0, 0], potentialGoals: [[4, 0]]}
  - {name: agent1, start: [1, 0], potentialGoals: []}
