"""The built-in scenarios S2.a ... S4.c as ``pushr-scenario/1`` YAML files.

They are converted from the upstream PuSHR benchmark files by
``python -m experiments.scenarios.build UPSTREAM_DIR`` (see :mod:`.build`);
load them with ``pushr.models.scenario_io.load_scenario("S4.a")``.
"""
