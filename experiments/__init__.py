"""The evaluation: the paper's scenario files (``experiments/scenarios``), experiment
configs, the trial runner and the results store."""
