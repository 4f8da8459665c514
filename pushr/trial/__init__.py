"""One trial in simulation: the five systems (:mod:`pushr.trial.systems`) and the trial runner
(:mod:`pushr.trial.run`: perturb, assign, plan, execute, evaluate)."""
