"""One trial in simulation: the systems (:mod:`pushr.trial.systems`: the paper's five and ``pushr-nmpc``) and the
trial runner (:mod:`pushr.trial.run`: perturb, assign, plan, execute, evaluate)."""
