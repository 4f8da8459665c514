"""The supervisor (pushr.control.supervisor): what it takes for trouble, what a repair gives the controllers, and
whole trials in which it finishes the rearrangement when a fault would have ended it."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from pushr.control.base import Command, Diagnostics, Observation
from pushr.control.supervisor import Rebased, Supervisor
from pushr.metrics.trial_log import trial_log_frame
from pushr.models.car import CarParams
from pushr.models.pose import Pose
from pushr.models.scenario import Block, Robot, Scenario
from pushr.models.scenario_io import load_scenario
from pushr.models.workspace import Rect, Workspace
from pushr.planning.model import PlannerConfig
from pushr.planning.pipeline import plan_with_clearance
from pushr.planning.plan import RobotPlan
from pushr.planning.plan_file import plan_from_result
from pushr.sim.executor import execute
from pushr.sim.faults import parse_fault
from pushr.sim.plant import KinematicPlant, PlantNoise
from pushr.trial.run import TrialConfig, run_trial
from pushr.trial.systems import get_system

CAR = CarParams()
CONFIG = PlannerConfig()
D = CAR.axle_to_block(0.1)


class _Recorder:
    """A controller that stands still and remembers what it was told."""

    name = "recorder"

    def __init__(self, plan: RobotPlan | None = None) -> None:
        self.plan = plan
        self.diagnostics = Diagnostics()
        self.seen: list[float] = []

    def __call__(self, obs: Observation) -> Command:
        self.seen.append(obs.t)
        return Command(0.0, 0.0)


def test_a_repaired_plans_controller_is_told_the_time_since_that_plan_started() -> None:
    inner = _Recorder()
    rebased = Rebased(inner, 12.5)
    rebased(Observation(13.0, np.zeros(3), 0.0))
    rebased(Observation(14.25, np.zeros(3), 0.0))
    assert inner.seen == [0.5, 1.75]
    assert rebased.name == "recorder" and rebased.diagnostics is inner.diagnostics


@pytest.fixture(scope="module")
def one_push() -> tuple[Scenario, RobotPlan]:
    """One robot pushing one block 2 m straight along +x (planned by CL-CBS)."""
    scenario = Scenario(
        "one-push",
        Workspace.from_bounds(Rect(0.0, 0.0, 5.0, 3.0)),
        (Robot("r", Pose(0.3, 1.5, 0.0)),),
        (Block("b", (1.5, 1.5), (3.5, 1.5)),),
        {"r": ("b",)},
    )
    result = plan_with_clearance(scenario, {"r": ["b"]}, CONFIG, "joint", 30.0)
    return scenario, plan_from_result(result).robot_plan("r")


def _at(plan: RobotPlan, t: float) -> np.ndarray:
    return np.array([np.interp(t, plan.times, plan.poses[:, a]) for a in range(3)])


def _on_bumper(pose: np.ndarray, lateral: float = 0.0) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([[pose[0] + D * c - lateral * s, pose[1] + D * s + lateral * c, pose[2]]])


def _push_times(plan: RobotPlan) -> tuple[float, float]:
    k = [i for i, p in enumerate(plan.phases) if p == "push"]
    return float(plan.times[k[0]]), float(plan.times[k[-1] + 1])


def test_a_push_that_goes_as_planned_needs_no_repair(one_push: tuple[Scenario, RobotPlan]) -> None:
    scenario, plan = one_push
    supervisor = Supervisor(scenario, [plan], CONFIG, _Recorder, 100.0)
    start, end = _push_times(plan)
    for t in np.arange(0.0, plan.duration + 2.0, 0.02):
        pose = _at(plan, t)
        block = _on_bumper(pose) if t >= start else np.array([[1.5, 1.5, 0.0]])
        assert supervisor(float(t), pose[None], block) == {}
    assert supervisor.repairs == []
    assert "b" in supervisor.delivered  # judged at its end: on its goal


def test_a_block_off_the_bumper_mid_push_is_re_approached_from_where_it_lies(
    one_push: tuple[Scenario, RobotPlan],
) -> None:
    scenario, plan = one_push
    supervisor = Supervisor(scenario, [plan], CONFIG, _Recorder, 100.0)
    start, end = _push_times(plan)
    t_mid = 0.5 * (start + end)
    switched: dict[int, Any] = {}
    t = 0.0
    while t < t_mid + 0.6 and not switched:
        pose = _at(plan, min(t, t_mid))  # the car stops mid-push ...
        block = _on_bumper(pose) if t < t_mid else _on_bumper(pose, lateral=0.3)  # ... the block 0.3 m aside
        block = block if t >= start else np.array([[1.5, 1.5, 0.0]])
        switched = supervisor(t, pose[None], block)
        t = round(t + 0.02, 10)
    repair = supervisor.repairs[-1]
    assert (repair.cause, repair.ok, repair.scope, repair.replanned) == ("block_lost", True, "robots", ("r",))
    assert t - 0.02 == pytest.approx(t_mid + 0.5, abs=0.021)  # lost after lost_after_s = 0.5 s off the bumper
    new = repair.plans["r"]
    assert new.poses[0] == pytest.approx(_at(plan, t_mid))  # the new plan starts where the car is
    assert isinstance(switched[0], Rebased) and switched[0].t0 == pytest.approx(t - 0.02)
    assert switched[0].controller.plan is new
    # it pushes the block from where it lies now: contact 0.3 m to the side of the old path, on its face
    contact = new.poses[new.phases.index("push")]
    assert contact[:2] + D * np.array([math.cos(contact[2]), math.sin(contact[2])]) == pytest.approx(
        block[0, :2], abs=0.02
    )
    assert supervisor.time_limit >= repair.time + new.duration
    assert supervisor.finish_times()[0] == pytest.approx(repair.time + new.duration + 2.0)


def test_a_block_beside_the_bumpers_corner_is_lost_at_once(one_push: tuple[Scenario, RobotPlan]) -> None:
    # Nudged sideways past the bumper's corner (0.19 m off centre: the bumper's half-width and the block's half
    # size are 0.175 m), the block lies by the car's side, where a turn sweeps into it: it is lost at once, not
    # after the lost_after_s = 0.5 s a block ahead of the bumper gets to re-seat.
    scenario, plan = one_push
    start, end = _push_times(plan)
    t_mid = 0.5 * (start + end)
    for lateral, expected in ((0.19, 0.0), (0.0, 0.5)):
        supervisor = Supervisor(scenario, [plan], CONFIG, _Recorder, 100.0)
        t = 0.0
        while not supervisor.repairs and t < t_mid + 1.0:
            pose = _at(plan, min(t, t_mid))
            if t < t_mid:
                block = _on_bumper(pose) if t >= start else np.array([[1.5, 1.5, 0.0]])
            else:  # beside the corner, or 0.1 m ahead of the bumper (the car stopped, the block slid on)
                block = _on_bumper(pose, lateral) + (0.0 if lateral else 0.1) * np.array([[1.0, 0.0, 0.0]])
            supervisor(t, pose[None], block)
            t = round(t + 0.02, 10)
        assert supervisor.repairs[0].cause == "block_lost"
        assert supervisor.repairs[0].time - t_mid == pytest.approx(expected, abs=0.021)


def test_a_push_that_ends_short_of_the_goal_is_pushed_on(one_push: tuple[Scenario, RobotPlan]) -> None:
    scenario, plan = one_push
    supervisor = Supervisor(scenario, [plan], CONFIG, _Recorder, 100.0)
    start, end = _push_times(plan)
    shortfall = 0.09  # the car stops 9 cm short, its block with it: beyond deliver_tol_m, inside the 0.1 m
    short = _at(plan, end) - shortfall * np.array([math.cos(plan.poses[-1, 2]), math.sin(plan.poses[-1, 2]), 0.0])
    for t in np.arange(0.0, end + 1.6, 0.02):
        pose = _at(plan, t) if t < end - 0.3 else short
        block = _on_bumper(pose) if t >= start else np.array([[1.5, 1.5, 0.0]])
        supervisor(float(t), pose[None], block)
    repair = supervisor.repairs[-1]
    assert (repair.cause, repair.blocks, repair.ok) == ("block_missed", ("b",), True)
    # not at the car's pose's arrival (it never got within arrival_m): arrival_grace_s after the plan's end
    assert repair.time == pytest.approx(end + 1.5, abs=0.03)
    new = repair.plans["r"]
    assert new.poses[0] == pytest.approx(short)
    assert set(new.phases[:-1]) == {"push"}  # the block still on the bumper, the goal ahead: it pushes on
    x, y, heading = new.poses[-1]
    assert (x + D * math.cos(heading), y + D * math.sin(heading)) == pytest.approx((3.5, 1.5), abs=0.01)


@pytest.mark.parametrize(("shortfall", "left"), [(0.07, True), (0.2, False)], ids=["near", "far"])
def test_a_missed_block_whose_re_push_finds_no_plan_three_times_is_left_where_it_lies_if_near_its_goal(
    one_push: tuple[Scenario, RobotPlan], monkeypatch: pytest.MonkeyPatch, shortfall: float, left: bool
) -> None:
    # Every repair finds no plan (as by a wall, with no room to push from): a block 7 cm short of its goal is
    # left where it lies after max_unplanned = 3 tries (its robot goes on with its other blocks); one 0.2 m short,
    # beyond leave_within_m, is tried again (1, 2, 4 s apart) for as long as the trial lasts.
    import pushr.control.supervisor as supervisor_module
    from pushr.planning.clcbs import PlanningFailed

    def no_plan(*args: Any, **kwargs: Any) -> Any:
        raise PlanningFailed("no plan: found by the test")

    monkeypatch.setattr(supervisor_module, "repair", no_plan)
    scenario, plan = one_push
    supervisor = Supervisor(scenario, [plan], CONFIG, _Recorder, 100.0)
    start, end = _push_times(plan)
    u = np.array([math.cos(plan.poses[-1, 2]), math.sin(plan.poses[-1, 2]), 0.0])
    short = _at(plan, end) - shortfall * u
    for t in np.arange(0.0, end + 12.0, 0.02):
        pose = _at(plan, t) if t < end - 0.3 else short - 0.3 * u  # it backed away from the block
        block = _on_bumper(pose) if t < end - 0.3 else _on_bumper(short)
        supervisor(float(t), pose[None], block if t >= start else np.array([[1.5, 1.5, 0.0]]))
    tries = [r for r in supervisor.repairs if r.blocks == ("b",) and not r.ok]
    if left:
        assert len(tries) == 3 and "b" in supervisor.delivered and supervisor._remaining(0) == []
    else:
        assert len(tries) >= 4 and "b" not in supervisor.delivered and supervisor._remaining(0) == ["b"]


def test_off_axis_re_pushes_are_tried_nearest_the_straight_one_first_within_the_residual(
    one_push: tuple[Scenario, RobotPlan],
) -> None:
    # the block 5 cm beyond its goal (3.5, 1.5) along +y: the straight push heads -y; off-axis ones 10, 20, 30
    # degrees either side miss the goal by 0.05 sin(angle) <= 0.025 m, within 0.03 m
    scenario, plan = one_push
    supervisor = Supervisor(scenario, [plan], CONFIG, _Recorder, 100.0)
    blocks = np.array([[3.5, 1.55, 0.0]])
    tried = []
    while supervisor._off_axis("b", blocks):
        tried.append(math.degrees(supervisor.push_headings["b"] + math.pi / 2))
    assert tried == pytest.approx([10.0, -10.0, 20.0, -20.0, 30.0, -30.0])
    assert "b" not in supervisor.push_headings  # none left: the straight push is back
    # 10 cm beyond: 30 degrees off misses by 0.05 m, beyond the residual
    supervisor = Supervisor(scenario, [plan], CONFIG, _Recorder, 100.0)
    tried = []
    while supervisor._off_axis("b", np.array([[3.5, 1.6, 0.0]])):
        tried.append(math.degrees(supervisor.push_headings["b"] + math.pi / 2))
    assert tried == pytest.approx([10.0, -10.0])  # 0.1 sin 20 = 0.034 m is beyond 0.03 too


def _goal_moved(scenario: Scenario, goal: tuple[float, float]) -> Scenario:
    """The scenario with its block's goal elsewhere than the plan took it (the plan pushes it on past)."""
    block = scenario.blocks[0]
    return Scenario(
        scenario.name, scenario.workspace, scenario.robots, (replace(block, goal=goal),), scenario.assignment
    )


def _follow(supervisor: Supervisor, plan: RobotPlan, until: float) -> tuple[float, np.ndarray] | None:
    """Drive the plan exactly, the block flush on the bumper; (time, block pose) of the first repair, if any."""
    start, _ = _push_times(plan)
    for t in np.arange(0.0, until, 0.02):
        pose = _at(plan, t)
        block = _on_bumper(pose) if t >= start else np.array([[1.5, 1.5, 0.0]])
        if supervisor(float(t), pose[None], block):
            return float(t), block[0]
    return None


def test_a_block_that_reaches_its_goal_before_its_plan_ends_is_delivered_there(
    one_push: tuple[Scenario, RobotPlan],
) -> None:
    scenario, plan = one_push  # the plan pushes the block to x = 3.5; its goal is at 3.3
    supervisor = Supervisor(_goal_moved(scenario, (3.3, 1.5)), [plan], CONFIG, _Recorder, 100.0)
    t, block = _follow(supervisor, plan, plan.duration + 2.0) or pytest.fail("no repair")
    repair = supervisor.repairs[-1]
    assert (repair.cause, repair.scope, repair.replanned, repair.ok) == ("block_delivered", "robots", ("r",), True)
    # at the first period the block is within reached_m = 0.02 m of its goal (0.4 m/s: 8 mm per period)
    assert 3.3 - 0.02 <= block[0] <= 3.3 - 0.02 + 0.009
    hold = repair.plans["r"]
    assert set(hold.phases) == {"wait"} and np.allclose(hold.poses, _at(plan, t))  # it stops where it is
    assert "b" in supervisor.delivered
    for later in np.arange(t + 0.02, plan.duration + 2.0, 0.02):  # standing there, the block on its goal
        assert supervisor(float(later), hold.poses[:1], block[None]) == {}


def test_a_block_pushed_past_its_goal_is_judged_at_once_not_pushed_on(one_push: tuple[Scenario, RobotPlan]) -> None:
    scenario, plan = one_push  # the block passes 6 cm beside its goal (beyond deliver_tol_m), 0.2 m before the end
    supervisor = Supervisor(_goal_moved(scenario, (3.3, 1.56)), [plan], CONFIG, _Recorder, 100.0)
    t, block = _follow(supervisor, plan, plan.duration + 2.0) or pytest.fail("no repair")
    assert supervisor.repairs[-1].cause == "block_missed"
    # judged where its distance to the goal grew overshoot_m = 0.03 m past its closest (0.06 m): 0.09 m, i.e.
    # sqrt(0.09^2 - 0.06^2) = 0.067 m past the goal's side, within one period
    assert 3.3 + 0.067 <= block[0] <= 3.3 + 0.067 + 0.009
    _, end = _push_times(plan)
    assert t < end - 0.2  # before its plan's end


def _turned_off_its_path(scenario: Scenario, plan: RobotPlan) -> Supervisor:
    """A supervisor that saw the robot push as planned until 1.8 m before the goal, then stand turned 0.8 rad
    off its path for 3 s with its block 3 cm off centre: no push from there reaches the goal (out of reach)."""
    supervisor = Supervisor(scenario, [plan], CONFIG, _Recorder, 100.0)
    start, end = _push_times(plan)
    t_turned = end - 1.8 / CAR.v_max
    for t in np.arange(0.0, t_turned, 0.02):
        pose = _at(plan, t)
        block = _on_bumper(pose) if t >= start else np.array([[1.5, 1.5, 0.0]])
        supervisor(float(t), pose[None], block)
    pose = _at(plan, t_turned) + np.array([0.0, 0.0, 0.8])
    for t in np.arange(t_turned, t_turned + 3.0, 0.02):
        if supervisor(float(t), pose[None], _on_bumper(pose, lateral=0.03)):
            break
    return supervisor


def test_a_push_on_out_of_reach_stays_on_its_plan_once_then_backs_off(one_push: tuple[Scenario, RobotPlan]) -> None:
    scenario, plan = one_push
    supervisor = _turned_off_its_path(scenario, plan)
    first, second = supervisor.repairs
    # the first time it keeps its plan (which delivers the block a few centimetres off, judged at its end: a
    # car backing off mid-push stops in the others' way) ...
    assert (first.cause, first.ok, first.plans) == ("block_off_path", False, {})
    assert "no push from here reaches the goal" in first.detail
    # ... the second time the block is still off (it keeps sliding: the friction is lower than planned), it backs
    # off and pushes the block again, one cooldown (1 s) later
    assert (second.cause, second.ok) == ("block_off_path", True)
    assert second.plans["r"].phases[:2] == ("backoff", "backoff")
    assert second.time - first.time == pytest.approx(1.0, abs=0.021)


def test_a_robot_that_stays_behind_its_plan_gets_a_new_one(one_push: tuple[Scenario, RobotPlan]) -> None:
    scenario, plan = one_push
    supervisor = Supervisor(scenario, [plan], CONFIG, _Recorder, 100.0)
    here = plan.poses[0]
    lag_from = next(t for t in np.arange(0.0, 10.0, 0.02) if np.hypot(*(_at(plan, t)[:2] - here[:2])) > 0.4)
    for t in np.arange(0.0, lag_from + 1.2, 0.02):
        supervisor(float(t), here[None], np.array([[1.5, 1.5, 0.0]]))
    repair = supervisor.repairs[-1]
    assert repair.cause == "behind_schedule" and repair.ok
    assert repair.time == pytest.approx(lag_from + 1.0, abs=0.03)  # behind_m for behind_s
    assert repair.plans["r"].poses[0] == pytest.approx(here)


class _Extends:
    """A supervisor that asks for 1 s more at the start."""

    def __init__(self) -> None:
        self.time_limit = 1.0
        self.repairs: list[Any] = []

    def __call__(self, t: float, robot_poses: np.ndarray, block_poses: np.ndarray) -> dict[int, Any]:
        self.time_limit = 2.0
        return {}


def test_a_repair_that_extends_the_time_limit_lengthens_the_run() -> None:
    plant = KinematicPlant(np.zeros((1, 3)), noise=PlantNoise.none())
    log = execute(["r"], [_Recorder()], plant, 1.0, supervisor=_Extends())
    assert len(log.times) == 100 and log.end_time == pytest.approx(2.0)  # 50 Hz for 2 s, not 1
    assert np.allclose(log.times, np.arange(100) * 0.02)


def _log_arrays(result: Any) -> list[np.ndarray]:
    log = result.log
    return [log.times, log.poses, log.commands, log.block_poses, log.block_contact, log.final_poses]


def test_recovery_that_finds_nothing_wrong_changes_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    # The supervisor and the guard change nothing where nothing goes wrong: the same log as open loop, exactly.
    # (The block-path tracking recovery brings, which steers a block that slid back onto its path, is taken
    # out: it changes the paths by design; tests/test_block_path.py.)
    from pushr.trial import run as trial_run

    monkeypatch.setattr(trial_run, "BlockPathTracking", lambda controller, plan: controller)
    scenario, system = load_scenario("S2.b"), get_system("pushr")
    on = run_trial(scenario, system, TrialConfig(seed=3))
    off = run_trial(scenario, system, TrialConfig(seed=3, recovery=False))
    assert on.repairs == [] and on.success
    for a, b in zip(_log_arrays(on), _log_arrays(off), strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_block_nudged_off_the_bumper_is_recovered() -> None:
    scenario, system = load_scenario("S2.b"), get_system("pushr")
    nudge = (parse_fault("nudge:distance=0.15"),)
    off = run_trial(scenario, system, TrialConfig(seed=0, faults=nudge, recovery=False))
    on = run_trial(scenario, system, TrialConfig(seed=0, faults=nudge))
    assert not off.success and off.failure_reason == "block_lost"  # open loop: the nudged block stays off
    assert on.success and max(on.block_errors_m.values()) <= 0.05
    nudged = on.faults_injected[0]["block"]  # re-approached where it lies (off the bumper, or at its very end)
    assert any(r.ok and r.blocks == (nudged,) and r.cause in ("block_lost", "block_off_path") for r in on.repairs)
    assert any(p.phases[0] != "push" for rep in on.repairs for p in rep.plans.values())  # a re-approach, not a push on
    assert on.summary()["repairs"] == [r.as_dict() for r in on.repairs]
    frame = trial_log_frame(on.log, on.perturbed.block_ids)  # the trial log's file has a row per repair
    rows = frame[frame.entity == "repair"]
    assert list(rows.t) == pytest.approx([r.time for r in on.repairs], abs=1e-9)
    assert [c.split()[0] for c in rows.contact] == [r.cause for r in on.repairs]
    assert len(frame) - len(rows) == len(on.log.all_times) * (len(on.log.robots) + len(on.perturbed.blocks))
