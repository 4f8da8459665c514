"""Faults injected into a simulated trial (pushr.sim.faults): the parser, the reproducible draws, each fault's
effect on a kinematic plant with real numbers, the ``pushr run --fault`` error path, and no change without one."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pushr.trial.run
from pushr.models.scenario_io import load_scenario
from pushr.sim.blocks import initial_block_poses
from pushr.sim.faults import KINDS, Fault, FaultyPlant, fault_records, parse_fault, resolve
from pushr.sim.plant import KinematicPlant, PlantNoise
from pushr.trial.run import TrialConfig, make_plant
from pushr.util.errors import FieldError
from tests.control_helpers import CAR

DT = 0.02
ROBOTS, BLOCKS = ("car1", "car2"), ("b1",)


# ---- the parser ---------------------------------------------------------------------------------------------
def _value(param: Any) -> st.SearchStrategy[Any]:
    if param.kind == "id":
        return st.sampled_from(("car1", "b1", "x-2"))
    if param.kind == "int":
        return st.integers(0, 50)
    low = st.floats(0.0, 1e3, allow_nan=False, allow_infinity=False)
    return low.filter(lambda v: v > 0.0) if param.strict else low


@st.composite
def faults(draw: st.DrawFn) -> Fault:
    kind = draw(st.sampled_from(sorted(KINDS)))
    keys = draw(st.lists(st.sampled_from(list(KINDS[kind])), unique=True))
    params = {k: draw(_value(KINDS[kind][k])) for k in keys}
    return Fault(kind, tuple((k, params[k]) for k in KINDS[kind] if k in params))


@settings(max_examples=200, deadline=None)
@given(faults())
def test_a_fault_written_in_the_cli_syntax_parses_back_to_itself(fault: Fault) -> None:
    assert parse_fault(str(fault)) == fault
    spaced = str(fault).replace(":", " : ").replace(",", " , ").replace("=", " = ")
    assert parse_fault(spaced) == fault


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=30))
def test_any_text_parses_or_is_a_one_line_error_naming_the_field(text: str) -> None:
    try:
        fault = parse_fault(text, "--fault")
    except FieldError as exc:
        assert exc.field == "--fault" and "\n" not in str(exc) and str(exc).startswith("--fault: ")
    else:
        assert fault.kind in KINDS


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("bogus", "unknown fault kind 'bogus'"),
        ("stop:speed=1", "stop: unknown key 'speed'; choose from robot, at, duration"),
        ("nudge:distance=far", "nudge.distance: expected a number, got 'far'"),
        ("stop:duration=-1", "stop.duration: must be > 0, got -1"),
        ("dropout:duration=0", "dropout.duration: must be > 0, got 0"),
        ("dropout:at=-0.5", "dropout.at: must be >= 0, got -0.5"),
        ("delay:steps=2.5", "delay.steps: expected an integer, got '2.5'"),
        ("delay:steps=-1", "delay.steps: must be >= 0, got -1"),
        ("friction:mu=nan", "friction.mu: expected a finite number"),
        ("stop:at", "stop: expected KEY=VALUE, got 'at'"),
        ("stop:at=1,at=2", "stop: at given twice"),
    ],
)
def test_bad_faults_are_one_line_errors(text: str, problem: str) -> None:
    with pytest.raises(FieldError) as info:
        parse_fault(text, "--fault")
    assert info.value.field == "--fault" and problem in str(info.value) and "\n" not in str(info.value)


def test_unknown_ids_are_errors_when_resolved() -> None:
    with pytest.raises(FieldError, match="stop.robot: no robot 'car9' in the scenario"):
        resolve([parse_fault("stop:robot=car9")], ROBOTS, BLOCKS, 0, 10.0)
    with pytest.raises(FieldError, match="nudge.block: no block 'b7'"):
        resolve([parse_fault("nudge:block=b7")], ROBOTS, BLOCKS, 0, 10.0)


# ---- the draws ----------------------------------------------------------------------------------------------
def test_defaults_are_drawn_from_the_seed_in_their_ranges_and_given_values_leave_the_rest_unchanged() -> None:
    kinds = [parse_fault(k) for k in ("nudge", "stop", "dropout", "friction", "delay")]
    robots, blocks = ("car1", "car2", "car3"), ("b1", "b2", "b3")
    draws = [resolve(kinds, robots, blocks, seed, makespan=20.0) for seed in range(40)]
    assert resolve(kinds, robots, blocks, 7, 20.0) == draws[7]  # reproducible
    nudge, stop, dropout, friction, delay = (np.array([[d[n][k] for d in draws] for k in d0.values]) for n, d0 in
                                             enumerate(draws[0]))  # fmt: skip
    assert nudge[0].min() >= 0.10 and nudge[0].max() <= 0.20 and set(nudge[1]) == {0, 1, 2}
    assert nudge[2].min() >= 1.0 and nudge[2].max() <= 3.0
    assert {d[0].side for d in draws} == {-1.0, 1.0}
    assert set(stop[0]) == {0, 1, 2} and stop[1].min() >= 4.0 and stop[1].max() <= 10.0  # 0.2-0.5 x 20 s
    assert stop[2].min() >= 5.0 and stop[2].max() <= 10.0
    assert dropout[0].min() >= 4.0 and dropout[0].max() <= 12.0 and set(dropout[1]) == {0.3}
    assert set(friction[0]) == {0.2} and set(delay[0]) == {3}
    assert len({round(float(v), 9) for v in nudge[0]}) == 40  # drawn, not fixed
    # naming the block or the distance changes nothing else of the draws (every parameter is always drawn)
    named = resolve([parse_fault("nudge:block=b3,distance=0.11"), *kinds[1:]], robots, blocks, 7, 20.0)
    assert named[0].values == {"distance": 0.11, "block": 2.0, "after": draws[7][0]["after"]}
    assert named[0].side == draws[7][0].side and named[1:] == draws[7][1:]
    with pytest.raises(ValueError, match="makespan"):
        resolve([parse_fault("stop")], robots, blocks, 0)
    assert resolve([parse_fault("stop:at=3")], robots, blocks, 0)[0]["at"] == 3.0  # no makespan needed


# ---- each fault on a kinematic plant ------------------------------------------------------------------------
def _plant(starts: Any, blocks: Any = None, noise: PlantNoise | None = None, **kw: Any) -> KinematicPlant:
    return KinematicPlant(starts, CAR, dt=DT, noise=noise or PlantNoise.none(), seed=5, blocks=blocks, **kw)


def test_stop_holds_the_robot_for_its_duration_and_not_the_others() -> None:
    plant = FaultyPlant(_plant([[0, 0, 0], [0, 1, 0]]), [parse_fault("stop:robot=car1,at=0.5,duration=1")], ROBOTS,
                        BLOCKS[:0], seed=0)  # fmt: skip
    poses = []
    for _ in range(100):
        plant.apply([[0.3, 0.1], [0.3, 0.0]])
        poses.append(plant.true_poses)
    p = np.array(poses)  # p[k]: after k + 1 periods
    moved = np.hypot(*np.diff(p[:, :, :2], axis=0).transpose(2, 0, 1))  # (99, 2) m per period
    # commands of periods 25..74 (t = 0.50..1.48 s) are zeroed; with the one-period delay they act in 26..75
    assert np.all(moved[25:75, 0] == 0.0) and np.all(moved[:24, 0] > 0.005) and np.all(moved[75:, 0] > 0.005)
    assert np.all(moved[:, 1] > 0.005)  # car2 never stopped
    np.testing.assert_allclose(moved[:, 1].sum(), 0.3 * DT * 99, rtol=1e-12)
    assert [(r.t, r.kind, r.robot) for r in plant.injected] == [(0.5, "stop", "car1")]


def test_dropout_serves_the_last_measurement_for_0_3_s_then_fresh_ones_on_the_nominal_noise_stream() -> None:
    block = [[CAR.front + 0.06, 0.0, 0.0]]  # just ahead of car1's bumper: pushed from the first periods
    faulty = FaultyPlant(_plant([[0, 0, 0]], block, PlantNoise()), [parse_fault("dropout:at=0.4")], ("car1",),
                         BLOCKS, seed=0)  # fmt: skip
    nominal = _plant([[0, 0, 0]], block, PlantNoise())
    seen, fresh = [], []
    for _ in range(50):
        seen.append(faulty.measure())
        fresh.append(nominal.measure())
        faulty.apply([[0.3, 0.0]])
        nominal.apply([[0.3, 0.0]])
    stale = [k for k in range(50) if seen[k] is seen[19]]
    assert stale == list(range(19, 35))  # k = 20..34: t = 0.40 .. 0.68 s, 15 periods = 0.3 s
    moved = fresh[34].poses[0, 0] - seen[34].poses[0, 0]
    assert moved == pytest.approx(15 * 0.3 * DT, abs=0.004)  # what a stale pose hides: 9 cm of driving
    assert fresh[34].block_poses[0, 0] - seen[34].block_poses[0, 0] == pytest.approx(0.09, abs=0.004)
    for k in [*range(19), *range(35, 50)]:  # outside the dropout: the nominal plant's noisy measurements, exactly
        np.testing.assert_array_equal(seen[k].poses, fresh[k].poses)
        np.testing.assert_array_equal(seen[k].block_poses, fresh[k].block_poses)
    assert [(r.t, r.kind) for r in faulty.injected] == [(pytest.approx(0.4), "dropout")]


def test_measurements_report_the_true_block_poses_without_drawing_noise() -> None:
    block = [[2.0, 1.0, 0.3]]
    a, b = _plant([[0, 0, 0]], block, PlantNoise()), _plant([[0, 0, 0]], None, PlantNoise())
    for _ in range(5):
        ma, mb = a.measure(), b.measure()
        np.testing.assert_array_equal(ma.block_poses, block)
        np.testing.assert_array_equal(ma.poses, mb.poses)  # the same noise draws with or without blocks
        a.apply([[0.2, 0.1]])
        b.apply([[0.2, 0.1]])
    assert b.measure().block_poses.shape == (0, 3)


@pytest.mark.parametrize("distance", [0.2, 0.15])
def test_nudge_displaces_the_pushed_block_sideways_and_releases_it(distance: float) -> None:
    block = [[CAR.front + 0.06, 0.0, 0.0]]
    fault = parse_fault(f"nudge:block=b1,distance={distance},after=1")
    side = resolve([fault], ("car1",), BLOCKS, 3)[0].side
    car = np.array([0.0, 0.0, 0.4])
    block = [[(CAR.front + 0.06) * math.cos(0.4), (CAR.front + 0.06) * math.sin(0.4), 0.4]]  # 1 cm off the bumper
    faulty = FaultyPlant(_plant([car], block), [fault], ("car1",), BLOCKS, seed=3)
    nominal = _plant([car], block)
    contact_t = None
    for _k in range(200):
        faulty.apply([[0.3, 0.0]])
        nominal.apply([[0.3, 0.0]])
        if contact_t is None and faulty.block_contact[0] == 0:
            contact_t = faulty.t
        if faulty.injected:
            break
    assert contact_t is not None and contact_t < 0.2  # pushed from its first periods
    (record,) = faulty.injected
    assert record.t == pytest.approx(contact_t + 1.0) and (record.robot, record.block) == ("car1", "b1")
    shift = faulty.block_poses[0] - nominal.block_poses[0]
    heading = faulty.true_poses[0, 2]
    np.testing.assert_allclose(shift, [-side * distance * math.sin(heading), side * distance * math.cos(heading), 0])
    assert heading == pytest.approx(0.4) and faulty.block_contact[0] == -1 and nominal.block_contact[0] == 0
    lost = faulty.block_events[-1]
    assert (lost.kind, lost.block, lost.robot) == ("lost", 0, 0) and lost.detail.startswith(f"nudged {distance:.3f} m")
    for _ in range(50):
        faulty.apply([[0.3, 0.0]])
    # beyond the bumper's reach (0.125 + 0.05 m) the block stays where it was put; within it, the bumper picks it up
    # again at its new offset in the next period (and, that far off centre, it turns off the bumper soon)
    after = [(e.kind, round(e.t - record.t, 6)) for e in faulty.block_events[2:]]
    assert after == ([] if distance > 0.5 * CAR.width + 0.05 else [("contact", DT), ("lost", 0.24)])
    assert len(faulty.injected) == 1  # once


def test_a_nudge_of_a_block_never_pushed_is_recorded_as_not_applied() -> None:
    faulty = FaultyPlant(_plant([[0, 0, 0]], [[3.0, 3.0, 0.0]]), [parse_fault("nudge")], ("car1",), BLOCKS, seed=0)
    for _ in range(10):
        faulty.apply([[0.3, 0.0]])
    assert faulty.injected == []
    faulty.close()
    faulty.close()  # idempotent
    assert fault_records(faulty) == [
        {"t": 0.2, "kind": "nudge", "robot": None, "block": "b1", "detail": "not applied: the block was never pushed"}
    ]


# ---- through make_plant: delay, friction, and no change without faults --------------------------------------
def _make(faults: tuple[str, ...], **config: Any) -> Any:
    scenario = load_scenario("S2.a")
    blocks = initial_block_poses([b.start for b in scenario.blocks], [b.task.push_heading for b in scenario.blocks])
    cfg = TrialConfig(faults=tuple(parse_fault(f) for f in faults), plant_noise=PlantNoise.none(), **config)
    return make_plant("kinematic", scenario, cfg, cfg.planner.car, blocks, makespan=20.0)


def test_delay_makes_a_command_act_steps_periods_later_and_friction_sets_the_simulators_mu() -> None:
    plant = _make(("delay", "friction:mu=0.15"))
    assert isinstance(plant, FaultyPlant) and plant.inner.blocks.physics.mu == 0.15
    start = plant.true_poses
    plant.apply(np.tile([0.3, 0.0], (2, 1)))  # one command, then stops
    moved = []
    for _ in range(5):
        moved.append(float(np.abs(plant.true_poses - start).max()))
        plant.apply(np.zeros((2, 2)))
    assert moved[:3] == [0.0, 0.0, 0.0] and moved[3] == pytest.approx(0.3 * DT) and moved[4] == moved[3]
    assert [(r["kind"], r["t"]) for r in fault_records(plant)] == [("delay", 0.0), ("friction", 0.0)]
    nominal = _make(())
    assert type(nominal) is KinematicPlant and nominal.blocks.physics.mu == 0.25 and len(nominal._pending) == 1


def test_without_faults_or_with_one_that_never_fires_a_trial_is_the_same() -> None:
    from pushr.trial.run import run_trial
    from pushr.trial.systems import get_system

    scenario, system = load_scenario("S2.a"), get_system("pushr")
    base = run_trial(scenario, system, TrialConfig(seed=2))
    late = run_trial(scenario, system, TrialConfig(seed=2, faults=(parse_fault("stop:at=1000,duration=1"),)))
    assert base.success and late.success and base.log is not None and late.log is not None
    for name in ("times", "poses", "commands", "block_poses", "block_contact", "final_poses", "final_block_poses"):
        np.testing.assert_array_equal(getattr(base.log, name), getattr(late.log, name))
    assert base.summary()["faults"] == []


# ---- the command line -----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("fault", "problem"),
    [
        ("wobble", "unknown fault kind 'wobble'"),
        ("stop:robot=car9", "stop.robot: no robot 'car9' in the scenario (it has car1, car2)"),
        ("nudge:block=b9", "nudge.block: no block 'b9'"),
        ("stop:duration=-2", "stop.duration: must be > 0, got -2"),
        ("nudge:after=soon", "nudge.after: expected a number, got 'soon'"),
    ],
)
def test_run_with_a_bad_fault_exits_2_in_one_line_writing_nothing(
    cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fault: str, problem: str
) -> None:
    def never(*_a: Any, **_k: Any) -> None:
        raise AssertionError("the trial ran despite bad input")

    monkeypatch.setattr(pushr.trial.run, "run_trial", never)
    result = cli("run", "S2.a", "--fault", "delay", "--fault", fault, "--json", "--log", str(tmp_path / "log.csv"))
    assert result.code == 2 and result.out == "" and list(tmp_path.iterdir()) == []
    lines = result.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pushr: error: --fault: ") and problem in lines[0], result.err


def test_run_passes_its_faults_to_the_trial(cli, monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[TrialConfig] = []
    real = pushr.trial.run.run_trial

    def spy(scenario: Any, system: Any, config: TrialConfig, *a: Any, **k: Any) -> Any:
        seen.append(config)
        return real(scenario, system, config, *a, **k)

    monkeypatch.setattr(pushr.trial.run, "run_trial", spy)
    result = cli("run", "S2.a", "--fault", "friction:mu=0.2", "--fault", "stop:robot=car2,at=2", "--json")
    assert result.code == 0, result.err
    assert seen[0].faults == (Fault("friction", (("mu", 0.2),)), Fault("stop", (("robot", "car2"), ("at", 2.0))))
    assert '"faults": [' in result.out


def test_the_pybullet_plant_moves_a_block_at_rest_and_its_bumper_loses_it() -> None:
    pytest.importorskip("pybullet")
    from pushr.sim.pybullet_plant import PybulletPlant

    block = [[CAR.front + 0.06, 0.0, 0.0]]
    plant = PybulletPlant([[0.0, 0.0, 0.0]], blocks=block, car=CAR, noise=PlantNoise.none())
    try:
        for _ in range(30):
            plant.apply([[0.3, 0.0]])
        assert plant.block_contact[0] == 0
        np.testing.assert_array_equal(plant.measure().block_poses, plant.block_poses)  # motion capture: the truth
        target = plant.block_poses[0] + [0.0, 0.2, 0.0]  # 0.2 m left of the car heading along x
        plant.move_block(0, target, "nudged 0.200 m")
        np.testing.assert_allclose(plant.block_poses[0], target)
        assert plant.block_contact[0] == -1
        assert (plant.block_events[-1].kind, plant.block_events[-1].detail) == ("lost", "nudged 0.200 m")
        for _ in range(10):
            plant.apply([[0.3, 0.0]])
        np.testing.assert_allclose(plant.block_poses[0, :2], target[:2], atol=1e-3)  # at rest, clear of the bumper
        assert plant.block_contact[0] == -1
    finally:
        plant.close()


def test_the_metrics_table_lists_the_injected_faults() -> None:
    from pushr.cli.run_cmd import metrics_table

    summary: dict[str, Any] = {
        "scenario": "S2.a", "system": "pushr", "sim": "kinematic", "seed": 0, "success": True, "makespan_s": 20.0,
        "min_distance_m": 1.0, "planning_s": 0.1, "wall_s": 2.0, "block_errors_m": {"b1": 0.02},
        "faults": [{"t": 4.5, "kind": "stop", "robot": "car2", "block": None, "detail": "zero commands for 6.2 s"}],
    }  # fmt: skip
    assert "  fault            stop at 4.50 s (car2): zero commands for 6.2 s" in metrics_table(summary).splitlines()
