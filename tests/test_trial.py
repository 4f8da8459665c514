"""Execution with blocks: the quasistatic block plant, failure detection, trials of the systems."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.studies.synthetic import plan_from_arcs
from pushr.control.factory import make_controller
from pushr.metrics.evaluate import EndState, TrialEvaluation, evaluate, never_ran
from pushr.metrics.trial import FAILURE_REASONS, classify
from pushr.models.car import CarParams
from pushr.models.kinematics import step
from pushr.models.scenario import Block
from pushr.models.scenario_io import load_scenario
from pushr.sim.blocks import FREE, BlockEvent, BlockPhysics
from pushr.sim.collisions import CollisionChecker
from pushr.sim.executor import execute
from pushr.sim.plant import KinematicPlant, PlantNoise
from pushr.trial.run import TrialConfig, plan_key, prepare_trial, run_trial
from pushr.trial.systems import SYSTEMS, get_system

CAR = CarParams()
D = CAR.axle_to_block(0.1)  # 0.41 m: rear axle to the centre of a flush cube


def drive(plant: KinematicPlant, v: float, steer: float, seconds: float) -> None:
    for _ in range(round(seconds / plant.dt)):
        plant.apply(np.array([[v, steer]]))


def test_a_block_pushed_straight_ends_where_the_kinematics_say() -> None:
    plant = KinematicPlant([[0.0, 0.0, 0.0]], noise=PlantNoise.none(), blocks=[[1.0, 0.02, 0.0]])
    drive(plant, 0.4, 0.0, 5.0)
    car = plant.true_poses[0]
    # one period of delay: 249 periods of motion at 0.4 m/s
    assert car[0] == pytest.approx(0.4 * 249 / 50, abs=1e-9)
    block = plant.block_poses[0]
    assert block[0] == pytest.approx(car[0] + D, abs=1e-9)  # flush on the bumper
    assert block[1] == pytest.approx(0.02, abs=1e-12)  # a straight push keeps the lateral offset (sticking)
    assert block[2] == pytest.approx(0.0, abs=1e-12)
    kinds = [e.kind for e in plant.block_events]
    assert kinds == ["contact"] and plant.block_contact[0] == 0
    # contact began when the bumper reached the block's rear face: x_car = 1.0 - 0.05 - 0.36 = 0.59 m
    t_contact = plant.block_events[0].t
    assert 0.4 * (t_contact - 0.02) == pytest.approx(0.59, abs=0.4 / 50 + 1e-9)


def test_a_block_stays_where_it_was_left_when_the_car_backs_away() -> None:
    plant = KinematicPlant([[0.0, 0.0, 0.0]], noise=PlantNoise.none(), blocks=[[1.0, 0.0, 0.0]])
    drive(plant, 0.4, 0.0, 3.0)
    left = plant.block_poses[0].copy()
    drive(plant, -0.4, 0.0, 2.0)
    assert [e.kind for e in plant.block_events] == ["contact", "release"]
    assert plant.block_contact[0] == FREE
    # the release happens on the first reversing period; the block does not move after it
    np.testing.assert_allclose(plant.block_poses[0], left, atol=0.4 / 50 + 1e-9)


@pytest.mark.parametrize(("radius", "stable"), [(3.0, True), (1.72, True), (1.2, False), (0.92, False)])
def test_arcs_tighter_than_r_min_lose_the_block(radius: float, stable: bool) -> None:
    """mu = 0.25: the ellipsoid model's R_min is 1.64 m.  Above it the block sticks; below it it slides off."""
    steer = math.atan(CAR.wheelbase / radius)
    start = np.array([[0.0, 0.0, 0.0]])
    plant = KinematicPlant(start, noise=PlantNoise.none(), delay_steps=0, blocks=[[D, 0.0, 0.0]])
    plant.apply(np.array([[0.4, 0.0]]))  # pick it up
    drive(plant, 0.4, steer, 6.0)
    kinds = [e.kind for e in plant.block_events]
    if stable:
        assert kinds == ["contact"]
        car = plant.true_poses[0]
        expected = car[:2] + D * np.array([math.cos(car[2]), math.sin(car[2])])
        np.testing.assert_allclose(plant.block_poses[0, :2], expected, atol=1e-9)  # stuck flush and centred
    else:
        assert kinds[:2] == ["contact", "lost"], kinds
        assert "slid off" in plant.block_events[1].detail or "turned" in plant.block_events[1].detail


def test_a_push_tighter_than_r_min_fails_the_trial() -> None:
    """The planner's 0.17 rad pushing turns (R = 1.69 m) with a simulator mu of 0.1 (R_min = 4.1 m), open loop."""
    config = TrialConfig(block_physics=BlockPhysics(mu=0.1), recovery=False)
    result = run_trial(load_scenario("S2.a"), get_system("pushr"), config)
    assert not result.success
    assert result.failure_reason in ("block_lost", "block_missed")
    assert any(e.kind == "lost" for e in result.block_events) or max(result.block_errors_m.values()) > 0.1


def _run_two_plans(plans: list, starts: np.ndarray, arena: np.ndarray) -> tuple[str, str]:
    checker = CollisionChecker(("car1", "car2")[: len(plans)], (), CAR, 0.1, arena)
    found: list[str] = []

    def monitor(t: float, plant: KinematicPlant) -> str | None:
        failure = checker.check(t, plant.true_poses, plant.block_poses, plant.block_contact)
        if failure is not None:
            found.append(failure.detail)
            return failure.kind
        return None

    plant = KinematicPlant(starts, noise=PlantNoise.none())
    controllers = [make_controller("gp", p) for p in plans]  # no collision term: it drives into the other car
    log = execute([p.robot for p in plans], controllers, plant, 30.0, monitor=monitor)
    return classify(log.end_reason, np.zeros(0), set())[1] or "none", found[0] if found else ""


def test_a_head_on_course_ends_in_a_collision() -> None:
    a = plan_from_arcs((0.0, 0.0, 0.0), [(4.0, 0.0, "approach")], robot="car1")
    b = plan_from_arcs((4.0, 0.0, math.pi), [(4.0, 0.0, "approach")], robot="car2")
    reason, detail = _run_two_plans([a, b], np.array([[0.0, 0.0, 0.0], [4.0, 0.0, math.pi]]), np.array([-1, -2, 5, 2]))
    assert reason == "collision"
    assert detail == "car1 and car2"


def test_a_car_driven_out_of_the_arena_fails_with_arena() -> None:
    a = plan_from_arcs((0.5, 1.0, 0.0), [(3.0, 0.0, "approach")], robot="car1")
    reason, detail = _run_two_plans([a], np.array([[0.5, 1.0, 0.0]]), np.array([0.0, 0.0, 2.5, 2.0]))
    assert reason == "arena"
    assert "car1" in detail


def test_the_same_seed_gives_the_same_metrics() -> None:
    scenario, system = load_scenario("S2.b"), get_system("pushr")
    one = run_trial(scenario, system, TrialConfig(seed=3)).summary()
    two = run_trial(scenario, system, TrialConfig(seed=3)).summary()
    other = run_trial(scenario, system, TrialConfig(seed=4)).summary()
    for s in (one, two, other):
        s.pop("wall_s"), s.pop("planning_s"), s.pop("warmup_ms")
        for repair in s["repairs"]:  # its planning time is wall time; what it did is the seed's
            repair.pop("planning_s")
    assert one == two
    assert one != other  # the seed matters (perturbed starts, plant noise)
    assert one["success"] and one["failure_reason"] is None


def test_pushr_succeeds_on_s4a_with_metrics_in_range() -> None:
    result = run_trial(load_scenario("S4.a"), get_system("pushr"), TrialConfig(seed=0))
    assert result.success, result.failure_detail
    assert result.makespan_s is not None and 15.0 < result.makespan_s < 30.0
    assert result.min_distance_m is not None and result.min_distance_m > 0.3
    assert all(0.0 <= e <= 0.1 for e in result.block_errors_m.values())
    assert all(v is not None and v < 0.05 for v in result.tracking_error_m.values())
    assert result.log is not None and result.log.end_reason == "finished"
    # the makespan is when the last block came to rest within the tolerance of its goal, inside the run
    assert result.makespan_s <= result.log.end_time


def test_the_starts_are_perturbed_within_the_disc() -> None:
    scenario = load_scenario("S4.a")
    result = run_trial(scenario, get_system("pushr"), TrialConfig(seed=7, time_limit=0.1))
    moved = np.hypot(*(result.perturbed.robot_starts()[:, :2] - scenario.robot_starts()[:, :2]).T)
    assert np.all(moved <= 0.05 + 1e-12) and np.all(moved > 0.0)
    np.testing.assert_array_equal(result.perturbed.robot_starts()[:, 2], scenario.robot_starts()[:, 2])
    assert result.failure_reason == "timeout"  # 0.1 s is not enough for anything


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(set(SYSTEMS) - {"pushr-nmpc"}))  # a whole pushr-nmpc trial: 12 s of solves
def test_every_system_runs_a_trial(name: str) -> None:
    result = run_trial(load_scenario("S2.b"), get_system(name), TrialConfig(seed=0))
    simulated = set(FAILURE_REASONS) - {"fault", "controller_error"}  # the lab's, and a controller's bug
    assert result.success or result.failure_reason in simulated
    summary = result.summary()
    for key in ("scenario", "system", "sim", "seed", "success", "failure_reason", "makespan_s", "min_distance_m"):
        assert key in summary
    assert summary["system"] == name


def test_pushr_nmpc_runs_pushrs_plan_with_the_pushing_nmpc() -> None:
    """The sixth system: PuSHR's assignment and plan (one plan serves both), each robot's commands from the pushing
    NMPC (IPOPT's statuses, one per 50 Hz period of a 1 s trial), assuming mu 0.25."""
    from pushr.control.params import PushingNMPCOptions

    nmpc, pushr = get_system("pushr-nmpc"), get_system("pushr")
    assert (nmpc.assignment, nmpc.plans, nmpc.controller) == ("ecbs-ta", True, "pushing-nmpc")
    assert plan_key(nmpc) == plan_key(pushr) and PushingNMPCOptions().mu == 0.25
    scenario, config = load_scenario("S2.b"), TrialConfig(seed=0, time_limit=1.0)
    prepared = prepare_trial(scenario, pushr, config)
    result = run_trial(scenario, nmpc, config, prepared=prepared)
    assert result.system == "pushr-nmpc" and result.plan is prepared.plan and result.failure_reason == "timeout"
    statuses = result.controller_statuses
    assert sorted(statuses) == ["car1", "car2"] and all(sum(s.values()) == 50 for s in statuses.values())
    assert all(
        s.get("Solve_Succeeded", 0) >= 45 and not any(k.startswith("fallback") for k in s) for s in statuses.values()
    )
    assert result.summary()["system"] == "pushr-nmpc"


def test_a_systems_controller_options_reach_its_controllers_under_the_configs(monkeypatch: pytest.MonkeyPatch) -> None:
    """pushr-nmpc keeps 0.4 m between body centres (its controller's own 0.6 m swerves off S4.b's plan); a config's
    controller_options apply over the system's, and another controller starts from its own defaults."""
    import pushr.trial.run as trial_run
    from pushr.control.base import Command, Diagnostics

    seen: list[dict[str, object]] = []

    class Standing:
        name = "standing"
        diagnostics = Diagnostics()

        def __call__(self, obs: object) -> Command:
            return Command(0.0, 0.0)

    def recording(name: str, plan: object, weights: object = None, options: object = None) -> Standing:
        seen.append(dict(options or {}))  # type: ignore[call-overload]
        return Standing()

    monkeypatch.setattr(trial_run, "make_controller", recording)
    scenario = load_scenario("S2.b")
    for config, want in (
        (TrialConfig(seed=0, time_limit=0.1, recovery=False), {"d_safe": 0.4}),
        (TrialConfig(seed=0, time_limit=0.1, recovery=False, controller_options={"d_safe": 0.5}), {"d_safe": 0.5}),
    ):
        seen.clear()
        run_trial(scenario, get_system("pushr-nmpc"), config)
        assert seen and all(o == want for o in seen), seen
    assert get_system("pushr-nmpc", "nmpc").controller_options == ()


def test_plant_noise_and_delay_are_what_the_docs_say() -> None:
    """One period of delay: the first command acts from the second period on; noise is seeded."""
    plant = KinematicPlant([[0.0, 0.0, 0.0]], noise=PlantNoise.none())
    plant.apply(np.array([[0.4, 0.1]]))
    np.testing.assert_allclose(plant.true_poses[0], [0.0, 0.0, 0.0])
    plant.apply(np.array([[0.0, 0.0]]))
    np.testing.assert_allclose(plant.true_poses[0], step(np.zeros(3), 0.4, 0.1, 0.02, CAR.wheelbase), atol=1e-12)
    noisy = [KinematicPlant([[0.0, 0.0, 0.0]], seed=seed) for seed in (5, 5, 6)]
    for p in noisy:
        drive(p, 0.4, 0.05, 1.0)
    np.testing.assert_array_equal(noisy[0].true_poses, noisy[1].true_poses)
    assert not np.array_equal(noisy[0].true_poses, noisy[2].true_poses)
    # the default actuation noise (0.01 m/s, 0.005 rad) moves the car by millimetres over a metre, not more
    clean = KinematicPlant([[0.0, 0.0, 0.0]], noise=PlantNoise.none())
    drive(clean, 0.4, 0.05, 1.0)
    gap = np.hypot(*(noisy[0].true_poses[0, :2] - clean.true_poses[0, :2]))
    assert 1e-5 < gap < 0.01


def test_the_collision_checker_names_the_first_failure() -> None:
    """Each kind of overlap, in the checker's order, against hand-placed shapes (1 mm tolerance)."""
    arena = np.array([0.0, 0.0, 10.0, 10.0])
    obstacle = np.array([[[8.0, 8.0, 1.0, 0.0, 0.2, 0.2]]])  # a 0.4 m square at (8, 8)
    checker = CollisionChecker(("a", "b"), ("x", "y"), CAR, 0.1, arena, obstacle)
    cars = np.array([[1.0, 1.0, 0.0], [5.0, 5.0, 0.0]])
    free = np.array([FREE, FREE])
    far = np.array([[3.0, 3.0, 0.0], [3.0, 6.0, 0.0]])
    assert checker.check(0.0, cars, far, free) is None
    flush = far.copy()
    flush[0] = [1.0 + D, 1.0, 0.0]  # flush on car a's bumper
    assert checker.check(0.0, cars, flush, np.array([0, FREE])) is None  # pushed: not a collision
    hit = checker.check(0.0, cars, flush - [[0.002, 0.0, 0.0], [0.0, 0.0, 0.0]], free)
    assert hit is not None and (hit.kind, hit.detail) == ("collision", "a and block x")
    both = checker.check(0.0, np.array([[1.0, 1.0, 0.0], [1.2, 1.0, 0.0]]), far, free)
    assert both is not None and both.detail == "a and b"
    blocks = checker.check(0.0, cars, np.array([[3.0, 3.0, 0.0], [3.05, 3.0, 0.0]]), free)
    assert blocks is not None and blocks.detail == "blocks x and y"
    obst = checker.check(0.0, np.array([[1.0, 1.0, 0.0], [7.5, 8.0, 0.0]]), far, free)
    assert obst is not None and obst.detail == "b and obstacle 0"
    bobst = checker.check(0.0, cars, np.array([[3.0, 3.0, 0.0], [8.2, 8.0, 0.0]]), free)
    assert bobst is not None and bobst.detail == "block y and obstacle 0"
    out = checker.check(0.0, np.array([[1.0, 1.0, 0.0], [9.8, 5.0, 0.0]]), far, free)
    assert out is not None and (out.kind, out.detail) == ("arena", "b left the arena")
    bout = checker.check(0.0, cars, np.array([[3.0, 3.0, 0.0], [9.99, 5.0, 0.0]]), free)
    assert bout is not None and (bout.kind, bout.detail) == ("arena", "block y left the arena")
    # touching (within the tolerance) is not a collision
    touching = checker.check(
        0.0, np.array([[1.0, 1.0, 0.0], [1.0 + CAR.front + CAR.rear_overhang, 1.0, 0.0]]), far, free
    )
    assert touching is None


# One evaluation for simulation and the lab (pushr.metrics.evaluate), on hand-made runs: car1 drives along its
# plan 0.1 m to the side of it, car2 on its own; the block b1 sits 0.5 m short of its goal in every sample and
# is 5 cm from it in the simulator's state after the last step (``end``), where car1 has also come within 0.5 m
# of car2 (0.9 m before).
BLOCK = Block("b1", (2.5, 0.0), (3.0, 0.0))
RUN_TIMES = np.array([0.0, 0.5, 1.0])
RUN_ROBOTS = np.array([[[x, 0.1, 0.0], [x, 1.0, 0.0]] for x in (0.0, 0.2, 0.4)])
RUN_BLOCKS = np.array([[[2.5, 0.0, 0.0]]] * 3)
RUN_END = EndState(1.5, np.array([[0.6, 0.5, 0.0], [0.6, 1.0, 0.0]]), np.array([[3.0, 0.05, 0.0]]))
RUN_PLANS = [
    plan_from_arcs((0.0, 0.0, 0.0), [(2.0, 0.0, "approach")], robot="car1"),
    plan_from_arcs((0.0, 1.0, 0.0), [(2.0, 0.0, "approach")], robot="car2"),
]


def _evaluate(
    end_reason: str = "finished",
    end_detail: str = "",
    lost: tuple[BlockEvent, ...] = (),
    end: EndState | None = None,
    timed_plans: bool = True,
) -> TrialEvaluation:
    return evaluate(
        RUN_TIMES,
        RUN_ROBOTS,
        RUN_BLOCKS,
        [BLOCK],
        plans=RUN_PLANS,
        timed_plans=timed_plans,
        end_reason=end_reason,
        end_detail=end_detail,
        lost=lost,
        end=end,
    )


def test_the_end_state_counts_for_blocks_makespan_and_distance_not_for_tracking() -> None:
    ended = _evaluate(end=RUN_END)
    assert (ended.success, ended.failure_reason, ended.failure_detail) == (True, None, "")
    assert ended.makespan_s == 1.5 and ended.min_distance_m == pytest.approx(0.5, abs=1e-12)
    assert ended.block_errors_m == {"b1": pytest.approx(0.05, abs=1e-12)}
    assert ended.tracking_error_m == {"car1": pytest.approx(0.1, abs=1e-9), "car2": pytest.approx(0.0, abs=1e-9)}
    samples = _evaluate()  # the lab: its samples only
    assert (samples.success, samples.failure_reason) == (False, "block_missed")
    assert samples.failure_detail == "block b1 0.50 m from its goal"
    assert samples.makespan_s is None and samples.min_distance_m == pytest.approx(0.9, abs=1e-12)
    assert samples.tracking_error_m == ended.tracking_error_m
    # goal plans: nothing to measure tracking against; no plans (never ran): no robots
    assert _evaluate(timed_plans=False).tracking_error_m == {"car1": None, "car2": None}


def test_each_end_reason_gives_its_failure_and_detail() -> None:
    assert (_evaluate("time limit").failure_reason, _evaluate("time limit").failure_detail) == (
        "timeout",
        "block b1 0.50 m from its goal",
    )
    stalled = _evaluate("stalled", end_detail="nothing moved for 10 s (a deadlock) before the time limit")
    assert (stalled.failure_reason, stalled.failure_detail) == (
        "timeout",
        "nothing moved for 10 s (a deadlock) before the time limit; block b1 0.50 m from its goal",
    )
    lost = _evaluate("finished", lost=(BlockEvent(0.74, "lost", 0, 0, "slid off the bumper"),))
    assert (lost.failure_reason, lost.failure_detail) == ("block_lost", "block b1 at t = 0.7 s: slid off the bumper")
    # A run stopped for a reason is failed for it, with its detail, even with every block delivered.
    for reason, detail in [
        ("collision", "car1 and car2"),
        ("arena", "car1 left the arena"),
        ("fault", "car1: pose stale"),
        ("controller_error", "car1: TypeError: unsupported operand"),
    ]:
        result = _evaluate(reason, end_detail=detail, end=RUN_END)
        assert (result.success, result.failure_reason, result.failure_detail) == (False, reason, detail)
        assert reason in FAILURE_REASONS and result.makespan_s is None
        assert result.min_distance_m == pytest.approx(0.5, abs=1e-12)
    never = never_ran([BLOCK], "planning_failed", "no plan within 60 s")
    assert never == TrialEvaluation(False, "planning_failed", "no plan within 60 s", None, None, {"b1": 0.5}, {})


def test_a_trial_counts_each_robots_controller_statuses() -> None:
    result = run_trial(load_scenario("S2.a"), get_system("pushr"), TrialConfig(seed=0))
    assert result.log is not None
    periods = len(result.log.times)
    assert set(result.controller_statuses) == {"car1", "car2"}
    # the sampling MPC: "ok" while driving, "stop" while it holds; every period counted once per robot
    assert all(sum(c.values()) == periods and set(c) <= {"ok", "stop"} for c in result.controller_statuses.values())
    assert all(c["ok"] > 0.5 * periods for c in result.controller_statuses.values())
    assert result.summary()["controller_statuses"] == result.controller_statuses


class _PushThenPark:
    """Pushes at 0.2 m/s until ``stop_s``, then stands (at ``creep`` m/s: 0 parks it against its block)."""

    name = "push-then-park"

    def __init__(self, stop_s: float, creep: float = 0.0) -> None:
        from pushr.control.base import Diagnostics

        self.stop_s, self.creep, self.diagnostics = stop_s, creep, Diagnostics()

    def __call__(self, obs):  # type: ignore[no-untyped-def]
        from pushr.control.base import Command

        return Command(0.2 if obs.t < self.stop_s else self.creep, 0.0)


class _StickyContact(KinematicPlant):
    """The kinematic plant, but its block stays on the bumper once met (PyBullet's, whose contact points persist
    while a car stands flush against its block; the kinematic plant releases a block when the car stops)."""

    @property
    def block_contact(self):  # type: ignore[no-untyped-def]
        contact = super().block_contact
        self._met = getattr(self, "_met", False) or bool((contact >= 0).all())
        return np.zeros_like(contact) if self._met else contact


@pytest.mark.parametrize(("creep", "end_reason"), [(0.0, "finished"), (0.01, "time limit")])
def test_a_run_whose_cars_are_parked_against_their_blocks_ends_once_nothing_moves(
    creep: float, end_reason: str
) -> None:
    from pushr.trial.run import PARKED_S, _Monitor

    plant = _StickyContact([[0.0, 0.0, 0.0]], noise=PlantNoise.none(), blocks=[[D, 0.0, 0.0]])
    checker = CollisionChecker(("car",), ("block",), CAR, 0.1, arena=np.array([-10.0, -10.0, 10.0, 10.0]))
    controller = _PushThenPark(stop_s=2.0, creep=creep)
    # the plan is over at 1 s: the robot is finished from then, with the block on its bumper throughout
    log = execute(["car"], [controller], plant, 20.0, monitor=_Monitor(checker, [1.0], [controller]))
    assert (log.block_contact[5:] >= 0).all()  # on the bumper from the first push (0.04 s) on
    assert log.end_reason == end_reason
    if end_reason == "finished":  # the car stopped at 2 s (+ a period's delay): parked for PARKED_S after that
        assert log.end_time == pytest.approx(2.0 + 0.02 + PARKED_S, abs=0.03)
        assert plant.block_contact[0] == 0  # still on the bumper: the end does not wait for a release
    else:  # creeping at 1 cm/s moves the block 5 mm in half a second: never parked, so on to the limit
        assert log.end_time == pytest.approx(20.0, abs=0.03)
