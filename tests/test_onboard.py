"""The onboard loop (hardware_io.onboard) in virtual time: start signal, motion-capture dropout, exceptions,
Ctrl-C; and over a real serial byte stream to a fake VESC that is unplugged and replugged."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from experiments.studies.synthetic import plan_from_arcs
from hardware_io.mocap.sources import SimulatedSource
from hardware_io.mocap.tracker import PoseTracker
from hardware_io.onboard import OnboardLoop
from hardware_io.vesc.fake import FakeVesc
from hardware_io.vesc.link import VescDriver, VescLink
from pushr.control.factory import make_controller
from pushr.models.kinematics import step

DT = 0.02


class World:
    """One car driven exactly by the commands it receives, a virtual clock, and a recording motor."""

    def __init__(self) -> None:
        self.t = 0.0
        self.pose = np.zeros(3)
        self.sent: list[tuple[float, float, float]] = []  # (t, v, steer)

    # the motor
    def command(self, v: float, steer: float) -> bool:
        self.sent.append((self.t, v, steer))
        return True

    def stop(self) -> bool:
        return self.command(0.0, 0.0)

    def advance(self) -> None:
        v, steer = self.sent[-1][1:] if self.sent else (0.0, 0.0)
        self.pose = step(self.pose, v, steer, DT, 0.29)
        self.t = round(self.t + DT, 9)

    def poses(self) -> dict[str, tuple[float, float, float]]:
        return {"car1": (float(self.pose[0]), float(self.pose[1]), float(self.pose[2]))}


def make_loop(world: World, dropout: tuple[float, float] | None = None) -> OnboardLoop:
    def dropped(name: str, t: float) -> bool:
        return dropout is not None and dropout[0] <= t < dropout[1]

    source = SimulatedSource(world.poses, clock=lambda: world.t, dropout=dropped)
    return OnboardLoop("car1", world, source, PoseTracker(["car1"]), clock=lambda: world.t)


def plan_controller() -> object:
    return make_controller("sampling", plan_from_arcs((0.0, 0.0, 0.0), [(3.0, 0.0, "approach")]))


def run_steps(world: World, loop: OnboardLoop, seconds: float) -> None:
    for _ in range(int(round(seconds / DT))):
        loop.step()
        world.advance()


def test_waits_for_the_plan_and_the_start_signal_then_drives() -> None:
    world = World()
    loop = make_loop(world)
    run_steps(world, loop, 0.2)
    assert all(v == 0.0 and s == 0.0 for _, v, s in world.sent)
    loop.load(plan_controller(), start_at=0.4)  # type: ignore[arg-type]
    run_steps(world, loop, 0.4)
    assert all(v == 0.0 for t, v, _ in world.sent if t < 0.4)
    assert any(v > 0.0 for t, v, _ in world.sent if t >= 0.4)
    assert [(e.kind, e.reason) for e in loop.events][:2] == [
        ("stop", "no plan"),
        ("stop", "waiting for the start signal"),
    ]
    assert loop.events[-1].kind == "drive"
    loop.abort("plan withdrawn")
    run_steps(world, loop, 0.1)
    assert world.sent[-1][1:] == (0.0, 0.0) and loop.events[-1].reason == "plan withdrawn"


def test_a_200_ms_dropout_stops_the_car_within_one_period_of_the_pose_going_stale() -> None:
    world = World()
    loop = make_loop(world, dropout=(1.0, 1.2))
    loop.load(plan_controller(), start_at=0.0)  # type: ignore[arg-type]
    run_steps(world, loop, 2.0)
    moving = [(t, v) for t, v, _ in world.sent]
    assert all(v > 0.0 for t, v in moving if 0.3 <= t < 1.07)  # driving, then the last pose (t = 0.98) ages
    # Stale once the last pose is 100 ms old (t = 1.08): zero speed within one period of that.
    first_stop = min(t for t, v in moving if t >= 1.0 and v == 0.0)
    assert 1.08 - 1e-9 <= first_stop <= 1.08 + DT + 1e-9
    assert all(v == 0.0 for t, v in moving if first_stop <= t < 1.2)
    assert any(v > 0.0 for t, v in moving if t >= 1.2)  # poses are back: driving again
    stops = [e for e in loop.events if e.reason == "pose stale"]
    assert len(stops) == 1 and stops[0].t == pytest.approx(first_stop)


def test_an_exception_or_ctrl_c_stops_the_car_before_the_loop_ends() -> None:
    class Broken:
        name = "broken"

        def __call__(self, obs: object) -> object:
            raise RuntimeError("solver exploded")

    world = World()
    loop = make_loop(world)
    loop.load(Broken(), start_at=0.0)  # type: ignore[arg-type]
    with pytest.raises(RuntimeError):
        loop.run(duration=1.0)
    assert world.sent[-1][1:] == (0.0, 0.0) and loop.events[-1].reason == "error: RuntimeError: solver exploded"

    world = World()
    loop = make_loop(world)
    loop.load(plan_controller(), start_at=0.0)  # type: ignore[arg-type]
    calls = []

    def sleep(seconds: float) -> None:  # the virtual clock advances in the sleeps; Ctrl-C on the 30th
        calls.append(seconds)
        world.advance()
        if len(calls) == 30:
            raise KeyboardInterrupt

    loop.sleep = sleep
    with pytest.raises(KeyboardInterrupt):
        loop.run()
    assert any(v > 0.0 for _, v, _ in world.sent[:-1])
    assert world.sent[-1][1:] == (0.0, 0.0) and loop.events[-1].reason == "interrupted (Ctrl-C)"


def test_over_a_serial_stream_to_a_fake_vesc_unplugged_and_replugged(tmp_path: Path) -> None:
    fake = FakeVesc(link_path=str(tmp_path / "vesc-car1"))
    driver = VescDriver(VescLink(fake.port, reconnect_s=0.05))
    world = World()
    loop = OnboardLoop("car1", driver, SimulatedSource(world.poses, clock=time.monotonic), PoseTracker(["car1"]))
    loop.load(plan_controller(), start_at=time.monotonic())  # type: ignore[arg-type]

    def wait_for(condition: object, timeout: float = 2.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            loop.step()
            if condition():  # type: ignore[operator]
                return True
            time.sleep(DT)
        return False

    try:
        assert wait_for(lambda: fake.command[0] > 0.1)  # the commanded speed crossed the wire
        fake.inject(b"\x02\x05garbage\x03" + bytes(20))  # noise on the line: nothing breaks
        assert wait_for(lambda: loop.periods > 10)
        fake.unplug()
        assert wait_for(lambda: any(e.reason == "vesc link down" for e in loop.events))
        fake.replug()
        assert wait_for(lambda: driver.link.reconnects >= 1 and fake.frames > 0 and fake.command[0] > 0.1)
        loop.abort("test over")
        assert wait_for(lambda: fake.command == pytest.approx((0.0, 0.0), abs=1e-9))
        assert math.isfinite(fake.command[1])
    finally:
        driver.link.close()
        fake.unplug()


def test_a_loop_delayed_between_reading_motion_capture_and_deciding_drives_on_the_newest_pose() -> None:
    # Every clock reading comes 150 ms after the previous one (a loop preempted on a loaded computer): the
    # newest pose, taken after the period began, is fresh for that period -- no "pose stale" stop.
    class LateClock:
        t = 0.0

        def __call__(self) -> float:
            self.t += 0.15
            return self.t

    clock = LateClock()
    world = World()
    loop = OnboardLoop("car1", world, SimulatedSource(world.poses, clock=clock), PoseTracker(["car1"]), clock=clock)
    loop.load(plan_controller(), start_at=0.0)  # type: ignore[arg-type]
    run_steps(world, loop, 0.4)
    assert [e.reason for e in loop.events if e.kind == "stop"] == []
    assert all(v > 0.0 for _, v, _ in world.sent)


class _Told:
    """A controller that drives slowly ahead and remembers the lateral offsets it was told."""

    name = "told"

    def __init__(self) -> None:
        from pushr.control.base import Diagnostics

        self.diagnostics = Diagnostics(status="ok")
        self.offsets: list[float | None] = []

    def __call__(self, obs: object) -> object:
        from pushr.control.base import Command

        self.offsets.append(obs.lateral_offset)  # type: ignore[attr-defined]
        self.blocks = (obs.block_ids, obs.blocks)  # type: ignore[attr-defined]
        return Command(0.1, 0.0)


def test_the_loop_tells_the_controller_its_blocks_offset_on_the_bumper_from_motion_capture() -> None:
    from pushr.models.car import CarParams

    car = CarParams()
    reach = car.axle_to_block(0.1)
    world = World()
    block = {"block1": (reach, 0.03, 0.0)}  # flush on the bumper, 3 cm left of its centre

    def poses() -> dict[str, tuple[float, float, float]]:
        return world.poses() | block

    source = SimulatedSource(poses, clock=lambda: world.t)
    loop = OnboardLoop("car1", world, source, PoseTracker(["car1"]), clock=lambda: world.t)
    told = _Told()
    loop.load(told, start_at=0.0)  # type: ignore[arg-type]
    run_steps(world, loop, 0.06)
    assert told.offsets == [None, None, None]  # blocks not tracked: not observed
    assert told.blocks[0] == () and told.blocks[1].shape == (0, 3)
    loop.track_blocks({"block1": 0.1})
    run_steps(world, loop, 0.04)
    assert told.offsets[-1] == pytest.approx(0.03, abs=1e-9)  # driving straight along x: 3 cm to its left
    ids, poses = told.blocks
    assert ids == ("block1",) and np.allclose(poses, [block["block1"]], atol=1e-9)  # and where it is
    block["block1"] = (reach + 0.5, 0.03, 0.0)  # half a metre ahead: off the bumper
    run_steps(world, loop, 0.02)
    assert told.offsets[-1] is None
