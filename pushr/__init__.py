"""pushr: multirobot nonprehensile rearrangement with car-like robots.

The domain model lives in small modules reused by every layer:

- :mod:`pushr.pose` -- SE(2) poses (CCW yaw in (-pi, pi]) and vectorized helpers,
- :mod:`pushr.car` -- :class:`~pushr.car.CarParams` (MuSHR defaults),
- :mod:`pushr.kinematics` -- the rear-axle simple car with exact arc integration,
- :mod:`pushr.footprint` -- oriented-rectangle footprints and collision tests,
- :mod:`pushr.workspace` -- bounds, arena and obstacles,
- :mod:`pushr.scenario` -- robots, blocks, tasks and scenarios (with validation),
- :mod:`pushr.scenario_io` -- the scenario loader (own YAML format, upstream formats).
"""

__version__ = "0.1.0"
