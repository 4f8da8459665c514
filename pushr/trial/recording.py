"""A simulated trial's result as a :class:`~pushr.metrics.mcap_log.TrialRecording` (``pushr run --mcap``).

What the MCAP writer needs of a :class:`~pushr.trial.run.TrialResult`: the perturbed scenario the trial ran on,
its log (none when planning failed: the file then holds the scene and the failure), every plan a robot was given
(the supervisor's plan history; without repairs, the first plans at t = 0), the outcome and its identity.
"""

from __future__ import annotations

import numpy as np

from pushr.metrics.mcap_log import TrialRecording, recording_from_log
from pushr.models.car import CarParams
from pushr.trial.run import TrialResult


def trial_recording(result: TrialResult) -> TrialRecording:
    """The recording of ``result`` (module docstring); the cars' geometry is the plans' (the planner's car)."""
    scenario = result.perturbed
    car = result.robot_plans[0].car if result.robot_plans else (scenario.car or CarParams())
    plans = list(result.plan_history) or [(0.0, p.robot, p) for p in result.robot_plans]
    info = {"scenario": result.scenario, "system": result.system, "plant": result.sim, "seed": str(result.seed)}
    if result.log is None:  # never ran: no samples
        n, m = len(scenario.robots), len(scenario.blocks)
        return TrialRecording(
            scenario=scenario,
            car=car,
            times=np.zeros(0),
            poses=np.zeros((0, n, 3)),
            block_poses=np.zeros((0, m, 3)),
            plans=plans,
            evaluation=result.evaluation,
            info=info,
        )
    return recording_from_log(result.log, scenario, car=car, plans=plans, evaluation=result.evaluation, info=info)
