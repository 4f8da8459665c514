"""Regenerates the tables and figures of the PuSHR paper from the results store (``pushr figures``).

Each figure is a function of the results store and the project's public APIs (scenarios, mechanics, the
assignment solver, the planner), written as PNG and PDF by :func:`paper_figures.build.build`:

- ``architecture`` (:mod:`.architecture`): the system diagram;
- ``scenarios`` (:mod:`.scenario_row`): the eight scenarios in one row;
- ``pushing``: the five-panel stable-pushing figure (:func:`pushing_mechanics.figures.pushing_figure`);
- ``ta_quality``, ``ta_simplify`` (:mod:`.assignment_quality`): assignment cost against plan makespan for
  all 4! assignments of S4.b, and the plans under the median and the optimal assignment;
- ``tables``, ``ablation``, ``lab`` (:mod:`.results`): the three tables with the best value per column in bold,
  a seaborn overview of the ablation, and the lab trials' makespans and minimum distances;
- ``recovery``: one trial (S2.b, a block nudged 0.15 m off its bumper mid-push) with its repairs -- the first plan,
  the repaired legs and the moment of each repair (docs/recovery.md).
"""
