# A valid scenario the planner's model cannot push as assigned: b2 rests on b1's run-in (the car spans
# y 2.01..2.45 at b1's pre-contact pose and 2.51..2.95 at contact), and b2 is car2's, so it is still there.
# Used by tests/test_planning.py and benchmarks/bench_planning_failures.py.
workspace: {bounds: [0, 0, 4, 6]}
robots:
  - {id: car1, start: [1.0, 0.5, 1.5707963267948966]}
  - {id: car2, start: [3.0, 0.5, 1.5707963267948966]}
blocks:
  - {id: b1, start: [2.0, 3.0], goal: [2.0, 5.0], push_heading: 1.5707963267948966}
  - {id: b2, start: [2.0, 2.65], goal: [3.5, 2.65], push_heading: 0.0}
assignment: {car1: [b1], car2: [b2]}
