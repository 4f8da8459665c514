# libMultiRobotPlanning test/mapfta_simple1_a1.yaml (whoenig/libMultiRobotPlanning @ f9e5a58); ECBS-TA cost 6
map:
  dimensions: [5, 2]
  obstacles: [[0, 1], [1, 1], [3, 1], [4, 1]]
agents:
  - {name: agent0, start: [0, 0], potentialGoals: [[4, 0], [3, 0]]}
  - {name: agent1, start: [1, 0], potentialGoals: [[4, 0], [3, 0]]}
