"""Studies: experiments with a question of their own, run by the one runner into the one store.

A config's ``study`` (:data:`experiments.config.STUDIES`) says what its trials run and record:

- ``trial``: whole trials of the pipeline (the ablation);
- ``push``: the same trials, with the pushing figures in ``study_metrics`` (:mod:`.push_figures`);
  :mod:`.push_compare` is ``pushr mpc compare-push``, the sampling MPC's clip against the pushing NMPC;
- ``tracking``: a controller per robot on a plan, no blocks (:mod:`.tracking_trial`); :mod:`.tracking` is
  ``pushr mpc compare``.

Beside them, :mod:`.bench` (``pushr mpc bench``: solve times, a timing tool, not stored) on the hand-made plans
of :mod:`.synthetic`.
"""
