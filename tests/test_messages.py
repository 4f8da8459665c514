"""Coordinator <-> robot messages (hardware_io.messages): authentication, replays, staleness, and real sockets."""

from __future__ import annotations

import time

import pytest

from hardware_io.messages import CoordinatorBus, MessageCodec, RobotBus, lab_secret
from pushr.util.errors import FieldError

SECRET = b"0123456789abcdef-lab"


def test_only_authentic_fresh_new_messages_pass() -> None:
    now = [1000.0]
    sender = MessageCodec(SECRET, "coordinator", clock=lambda: now[0])
    receiver = MessageCodec(SECRET, "car1", clock=lambda: now[0])
    frames = sender.encode("plan", {"robot": "car1", "plan": {"x": 1}})
    message = receiver.decode(frames)
    assert message is not None and message.kind == "plan" and message.body["plan"] == {"x": 1}
    assert receiver.decode(frames) is None  # the same message again: a replay
    forged = MessageCodec(b"another secret, 16+ bytes", "coordinator", clock=lambda: now[0])
    assert receiver.decode(forged.encode("abort", {})) is None  # unauthenticated
    tampered = sender.encode("start", {"start_at": 5.0})
    assert receiver.decode([tampered[0], tampered[1].replace(b"5.0", b"9.0")]) is None
    assert receiver.decode([b"only one frame"]) is None
    old = sender.encode("abort", {})
    now[0] += 10.0
    assert receiver.decode(old) is None  # stale
    assert receiver.decode(sender.encode("launch", {})) is None  # unknown kind
    restarted = MessageCodec(SECRET, "coordinator", clock=lambda: now[0])  # a new session: seq 1 again is fine
    assert receiver.decode(restarted.encode("abort", {})) is not None
    assert set(receiver.rejected) == {
        "replayed sequence number 1 from coordinator",
        "bad authentication tag",
        "1 frames instead of 2",
        "stale (sent 10.0 s ago)",
        "unknown kind 'launch'",
    }
    assert receiver.rejected["bad authentication tag"] == 2


def test_secret_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PUSHR_LAB_SECRET", raising=False)
    with pytest.raises(FieldError, match="PUSHR_LAB_SECRET"):
        lab_secret()
    assert len(lab_secret(generate=True)) == 32
    monkeypatch.setenv("PUSHR_LAB_SECRET", "short")
    with pytest.raises(FieldError, match="too short"):
        lab_secret()
    monkeypatch.setenv("PUSHR_LAB_SECRET", "a-long-enough-secret")
    assert lab_secret() == b"a-long-enough-secret"


def test_over_loopback_sockets_an_unauthenticated_plan_is_dropped() -> None:
    coordinator = CoordinatorBus(SECRET)
    assert all(e.startswith("tcp://127.0.0.1:") for e in coordinator.endpoints)
    robot = RobotBus(SECRET, "car1", *coordinator.endpoints)
    intruder = CoordinatorBus(b"not the lab's secret!!")
    robot_of_intruder = RobotBus(SECRET, "car1", intruder.endpoints[0], coordinator.endpoints[1])
    try:
        got = []
        deadline = time.monotonic() + 3.0
        while not got and time.monotonic() < deadline:  # PUB/SUB: repeat until the subscription is up
            coordinator.send("plan", {"robot": "car1", "n": 1})
            coordinator.send("plan", {"robot": "car2", "n": 2})  # for another robot: filtered out
            got = robot.receive(0.05)
        assert got and all(m.body == {"robot": "car1", "n": 1} for m in got)
        dropped = []
        deadline = time.monotonic() + 3.0
        while not robot_of_intruder.codec.rejected and time.monotonic() < deadline:
            intruder.send("plan", {"robot": "car1", "n": 666})
            dropped += robot_of_intruder.receive(0.05)
        assert dropped == [] and robot_of_intruder.codec.rejected.get("bad authentication tag", 0) >= 1
        robot.send_status({"state": "loaded"})
        status = coordinator.receive(2.0)
        assert [(m.kind, m.sender, m.body["state"]) for m in status] == [("status", "car1", "loaded")]
    finally:
        for bus in (robot, robot_of_intruder, coordinator, intruder):
            bus.close()
