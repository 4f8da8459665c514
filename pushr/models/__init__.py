"""The domain model, imported by every layer above it and importing none of them (docs/architecture.md).

- :mod:`pushr.models.pose` -- SE(2) poses (CCW yaw in (-pi, pi]) and vectorized helpers,
- :mod:`pushr.models.car` -- :class:`~pushr.models.car.CarParams` (MuSHR defaults),
- :mod:`pushr.models.kinematics` -- the rear-axle simple car with exact arc integration,
- :mod:`pushr.models.curves` -- Dubins and Reeds-Shepp path lengths and poses (OMPL),
- :mod:`pushr.models.footprint` -- oriented-rectangle footprints and collision tests,
- :mod:`pushr.models.workspace` -- bounds, arena and obstacles,
- :mod:`pushr.models.scenario` -- robots, blocks, tasks and scenarios (with validation),
- :mod:`pushr.models.scenario_io` -- the one scenario loader (own YAML format, upstream formats),
- :mod:`pushr.models.upstream_scenarios` -- the original PuSHR scenario files' formats,
- :mod:`pushr.models.push_steering` -- the steering limit a car may push with (from :mod:`pushing_mechanics`).
"""
