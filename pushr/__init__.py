"""pushr: multirobot nonprehensile rearrangement with car-like robots.

The package is layered, each layer importing only those below it (docs/architecture.md):
:mod:`pushr.util` (plumbing) and :mod:`pushr.models` (the domain model) at the bottom, then
:mod:`pushr.search`, :mod:`pushr.assignment` and :mod:`pushr.planning`, :mod:`pushr.control`, :mod:`pushr.sim`,
:mod:`pushr.trial` and :mod:`pushr.metrics`, the top-level packages ``experiments`` and ``paper_figures``,
:mod:`pushr.viz`, and :mod:`pushr.cli`.
"""

__version__ = "0.1.0"
