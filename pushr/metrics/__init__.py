"""Metrics of executed trials, the same for simulation and the lab: the definitions (:mod:`.trial`), tracking
quality (:mod:`.tracking`), one trial's evaluation (:mod:`.evaluate`), its results-store row (:mod:`.row`) and
the long-format log (:mod:`.trial_log`)."""
