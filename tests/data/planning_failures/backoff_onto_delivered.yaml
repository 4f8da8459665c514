# car1 delivers b1 where b2's pre-contact pose is: the backoff-and-approach leg to b2 can never end.
# Used by tests/test_planning.py and benchmarks/bench_planning_failures.py.
workspace: {bounds: [0, 0, 4, 6]}
robots:
  - {id: car1, start: [3.5, 0.5, 1.5707963267948966]}
blocks:
  - {id: b1, start: [1.0, 1.5], goal: [2.0, 2.3]}
  - {id: b2, start: [2.0, 3.0], goal: [2.0, 5.0], push_heading: 1.5707963267948966}
