"""The pybullet plant: kinematically driven cars pushing physically simulated cubes."""

from __future__ import annotations

import contextlib
import math
import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from pushr.models.car import CarParams
from pushr.models.scenario_io import load_scenario
from pushr.sim.blocks import FREE, BlockPhysics
from pushr.sim.plant import KinematicPlant, PlantNoise
from pushr.sim.pybullet_plant import PybulletPlant
from pushr.trial.run import TrialConfig, run_trial
from pushr.trial.systems import get_system
from pushr.util.errors import FieldError

CAR = CarParams()
D = CAR.axle_to_block(0.1)


def drive(plant: PybulletPlant | KinematicPlant, v: float, steer: float, seconds: float) -> None:
    for _ in range(round(seconds / plant.dt)):
        plant.apply(np.array([[v, steer]]))


def make(block: list[float], **kw: object) -> PybulletPlant:
    return PybulletPlant([[0.0, 0.0, 0.0]], noise=PlantNoise.none(), blocks=[block], **kw)  # type: ignore[arg-type]


def test_the_cars_move_exactly_as_in_the_kinematic_plant() -> None:
    bullet = make([5.0, 5.0, 0.0])
    twin = KinematicPlant([[0.0, 0.0, 0.0]], noise=PlantNoise.none())
    try:
        for plant in (bullet, twin):
            drive(plant, 0.4, 0.2, 2.0)
            drive(plant, -0.3, -0.1, 1.0)
        np.testing.assert_allclose(bullet.true_poses, twin.true_poses, atol=1e-12)
        np.testing.assert_allclose(bullet.block_poses[0], [5.0, 5.0, 0.0], atol=1e-6)  # untouched: at rest
        assert bullet.block_events == []
    finally:
        bullet.close()


def test_a_straight_push_carries_the_block_flush_and_straight() -> None:
    plant = make([1.0, 0.02, 0.0])
    try:
        drive(plant, 0.4, 0.0, 4.0)
        car = plant.true_poses[0]
        block = plant.block_poses[0]
        assert [e.kind for e in plant.block_events] == ["contact"]  # read back from pybullet's contact points
        assert plant.block_contact[0] == 0
        assert block[0] - car[0] == pytest.approx(D, abs=0.003)  # flush (contact penetration is sub-millimetre)
        assert block[1] == pytest.approx(0.02, abs=0.003)  # a straight push does not slide it along the bumper
        assert abs(block[2]) < 0.01
        drive(plant, 0.0, 0.0, 1.0)  # stop: the block slides on a little (0.4^2 / (2 * 0.3 * 9.81) = 2.7 cm)
        ahead = plant.block_poses[0, 0] - plant.true_poses[0, 0] - D
        assert 0.01 < ahead < 0.04
        assert [e.kind for e in plant.block_events] == ["contact", "release"]
        assert plant.block_contact[0] == FREE
    finally:
        plant.close()


@contextlib.contextmanager
def pushed_into_a_turn(radius: float) -> Iterator[PybulletPlant]:
    """A block (mu = 0.3) met on the bumper, then 5 s of a turn of ``radius`` (m) at 0.4 m/s: the plant after."""
    plant = make([D + 0.001, 0.0, 0.0], block_physics=BlockPhysics(mu=0.3))
    try:
        drive(plant, 0.4, 0.0, 0.2)
        drive(plant, 0.4, math.atan(CAR.wheelbase / radius), 5.0)
        yield plant
    finally:
        plant.close()


def test_a_turn_much_tighter_than_r_min_loses_the_block() -> None:
    """mu = 0.3: R_min 1.37 m (quasistatic), about 1.55 m at 0.4 m/s; at R = 0.7 m the block slides off."""
    with pushed_into_a_turn(0.7) as plant:
        kinds = [e.kind for e in plant.block_events]
        assert kinds[0] == "contact" and "lost" in kinds, kinds
        lost = next(e for e in plant.block_events if e.kind == "lost")
        assert "slid off" in lost.detail or "turned" in lost.detail


def test_a_gentle_turn_keeps_the_block() -> None:
    with pushed_into_a_turn(3.0) as plant:
        assert [e.kind for e in plant.block_events] == ["contact"]
        car, block = plant.true_poses[0], plant.block_poses[0]
        c, s = math.cos(car[2]), math.sin(car[2])
        lateral = -s * (block[0] - car[0]) + c * (block[1] - car[1])
        assert abs(lateral) < 0.01  # slid less than a centimetre along the bumper over 2 m


def test_a_video_needs_ffmpeg(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(FieldError, match="ffmpeg"):
        make([1.0, 0.0, 0.0], video=str(tmp_path / "out.mp4"))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not installed")
def test_a_video_is_written_whole(tmp_path: Path) -> None:
    out = tmp_path / "push.mp4"
    plant = make([1.0, 0.0, 0.0], video=str(out))
    try:
        drive(plant, 0.4, 0.0, 1.0)
    finally:
        plant.close()
    assert out.stat().st_size > 1000
    assert [p.name for p in tmp_path.iterdir()] == ["push.mp4"]  # no temporary file left behind


@pytest.mark.slow
@pytest.mark.parametrize("name", ["S2.a", "S3.a", "S4.a"])
def test_pushr_succeeds_in_pybullet(name: str) -> None:
    """The paper's system (open loop) in the physics plant."""
    result = run_trial(load_scenario(name), get_system("pushr"), TrialConfig(sim="pybullet", seed=0, recovery=False))
    assert result.success, (result.failure_reason, result.failure_detail)
    assert result.sim == "pybullet"
    assert all(e <= 0.1 for e in result.block_errors_m.values())


@pytest.mark.slow
def test_recovery_finishes_a_rearrangement_the_open_loop_system_misses_in_pybullet() -> None:
    """S4.b: the blocks slide along the bumpers on the long curved pushes; open loop, one ends off its goal; the
    supervisor re-plans the pushes from where the blocks are and every block ends within 5 cm (docs/recovery.md)."""
    scenario, system = load_scenario("S4.b"), get_system("pushr")
    off = run_trial(scenario, system, TrialConfig(sim="pybullet", seed=0, recovery=False))
    on = run_trial(scenario, system, TrialConfig(sim="pybullet", seed=0))
    assert not off.success and off.failure_reason == "block_missed"
    assert on.success and max(on.block_errors_m.values()) <= 0.05, (on.failure_reason, on.block_errors_m)
    assert sum(r.ok for r in on.repairs) >= 1


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not installed")
def test_an_interrupted_run_leaves_no_video(tmp_path: Path) -> None:
    out = tmp_path / "push.mp4"
    plant = make([1.0, 0.0, 0.0], video=str(out))
    with pytest.raises(KeyboardInterrupt):
        try:
            drive(plant, 0.4, 0.0, 0.5)
            raise KeyboardInterrupt
        finally:
            plant.close()
    assert list(tmp_path.iterdir()) == []
