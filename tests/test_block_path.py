"""Block-path tracking (pushr.control.block_path): what the wrapped controller is told, in closed form, and a
whole trial in the physics plant whose block it delivers closer than the car-path tracker does."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushr.control.base import Command, Diagnostics, Observation
from pushr.control.block_path import MAX_OFFSET_M, MAX_SHIFT_M, BlockPathTracking
from pushr.models.car import CarParams
from pushr.planning.model import PlannerConfig
from pushr.planning.plan import RobotPlan

CAR = CarParams()


class _Recorder:
    """A controller that remembers the poses it was told."""

    name = "recorder"

    def __init__(self) -> None:
        self.diagnostics = Diagnostics(status="ok")
        self.poses: list[np.ndarray] = []

    def __call__(self, obs: Observation) -> Command:
        self.poses.append(obs.pose.copy())
        return Command(0.2, 0.0)


def _plan() -> RobotPlan:
    """Approach for 1 s, push block b for 2 s, back off for 1 s, push block c for 1 s (times on a 1 s grid)."""
    phases = ("approach", "push", "push", "backoff", "push", "wait")
    blocks = (None, "b", "b", None, "c", None)
    poses = np.array([[0.1 * k, 0.0, 0.0] for k in range(len(phases))])
    return RobotPlan(
        "r", np.arange(len(phases), dtype=float), poses, phases, blocks, PlannerConfig().phase_limits(), CAR
    )


def _told(
    tracking: BlockPathTracking, recorder: _Recorder, t: float, pose: tuple[float, float, float], e: float | None
) -> np.ndarray:
    tracking(Observation(t, np.array(pose), 0.2, lateral_offset=e))
    return recorder.poses[-1]


def test_the_tracker_is_told_the_pose_shifted_by_the_blocks_slide_since_the_push_began() -> None:
    recorder = _Recorder()
    tracking = BlockPathTracking(recorder, _plan())
    yaw = 0.7
    left = np.array([-math.sin(yaw), math.cos(yaw), 0.0])  # the car's left normal
    here = np.array([1.0, 2.0, yaw])
    # approaching (no push by the plan's clock): unchanged, whatever the offset
    assert _told(tracking, recorder, 0.5, tuple(here), 0.03) == pytest.approx(here)
    # the push's first period fixes e0 = 0.01: no shift; then the block slides to -0.03, 4 cm to the right: the
    # tracker is told the car stands 4 cm to its right, and steers it 4 cm left of its path, the block on its own
    assert _told(tracking, recorder, 1.0, tuple(here), 0.01) == pytest.approx(here)
    assert _told(tracking, recorder, 2.5, tuple(here), -0.03) == pytest.approx(here - 0.04 * left)
    assert tracking.shift_m == pytest.approx(-0.04)
    # no block observed on the bumper: unchanged
    assert _told(tracking, recorder, 2.6, tuple(here), None) == pytest.approx(here)
    # backing off: unchanged; the next push (block c) has its own e0
    assert _told(tracking, recorder, 3.5, tuple(here), -0.03) == pytest.approx(here)
    assert _told(tracking, recorder, 4.0, tuple(here), 0.05) == pytest.approx(here)
    assert _told(tracking, recorder, 4.5, tuple(here), 0.07) == pytest.approx(here + 0.02 * left)
    # a jump beyond MAX_SHIFT_M (knocked, not slid), or a block near the bumper's end: unchanged
    assert _told(tracking, recorder, 4.6, tuple(here), 0.05 + MAX_SHIFT_M + 0.01) == pytest.approx(here)
    assert _told(tracking, recorder, 4.7, tuple(here), MAX_OFFSET_M + 0.001) == pytest.approx(here)
    assert tracking.shift_m == 0.0


@pytest.mark.slow
def test_in_the_physics_plant_the_block_of_a_curved_push_by_the_wall_ends_closer_to_its_goal(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # S3.c seed 0: block1's push into its corner goal (0, 6) by the top wall slides it outwards of the turn; a
    # car-path tracker (recovery's other parts on) delivers it 5.6 cm off, where no re-push has room; tracking
    # the block's path, within 3 cm (measured 0.028 m)
    from pushr.models.scenario_io import load_scenario
    from pushr.trial import run as trial_run
    from pushr.trial.run import TrialConfig, run_trial
    from pushr.trial.systems import get_system

    scenario, system = load_scenario("S3.c"), get_system("pushr")
    config = TrialConfig(sim="pybullet", seed=0)
    tracked = run_trial(scenario, system, config).summary()
    assert tracked["success"] and tracked["block_errors_m"]["block1"] < 0.035

    monkeypatch.setattr(trial_run, "BlockPathTracking", lambda controller, plan: controller)
    untracked = run_trial(scenario, system, config).summary()
    assert untracked["block_errors_m"]["block1"] > 0.05
