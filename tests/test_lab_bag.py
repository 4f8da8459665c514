"""Lab sessions as ROS bags (hardware_io.bag, ``pushr lab run --bag`` / ``--replay``): a fake-lab trial recorded
as a ROS 2 bag (MCAP) and read back, replayed offline to the same outcome, the same session as a ROS 1 bag,
the replay's timeline on a virtual clock, and bad input.  Every bag is written here."""

from __future__ import annotations

import contextlib
import io
import json
import math
import sys
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("rosbags")

from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.rosbag1 import Writer as Ros1Writer  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from hardware_io.bag import types as bt  # noqa: E402
from hardware_io.bag.read import read_bag  # noqa: E402
from hardware_io.bag.write import SessionRecorder  # noqa: E402
from hardware_io.mocap.calibration import MocapCalibration  # noqa: E402
from hardware_io.mocap.sources import MocapFrame, Recording, Replay, planar_body  # noqa: E402
from pushr.cli.main import main  # noqa: E402
from pushr.planning.plan import Plan  # noqa: E402
from pushr.util.errors import FieldError  # noqa: E402

# One car, one block pushed 1 m straight ahead: a lab trial of about 10 s.
SCENARIO = """\
format: pushr-scenario/1
name: T1
description: one robot, one short straight push
workspace:
  bounds: [0.0, 0.0, 2.0, 3.0]
  arena: [-0.5, -0.5, 2.5, 3.5]
cell_size: 0.5
robots:
- id: car1
  start: [1.0, 0.0, 1.5708]
blocks:
- id: block1
  start: [1.0, 1.5]
  goal: [1.0, 2.5]
  push_heading: 1.5708
  goal_heading: 1.5708
"""
GOAL = (1.0, 2.5)


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """One fake-lab trial of T1 recorded with --bag (the module's tests share it)."""
    tmp = tmp_path_factory.mktemp("lab-bag")
    scenario = tmp / "t1.yaml"
    scenario.write_text(SCENARIO)
    bags = tmp / "bags"
    code, out, err = _run(
        ["lab", "run", str(scenario), "--fake", "--db", str(tmp / "lab.sqlite"), "--bag", str(bags), "--json"]
    )
    assert code == 0, err
    report = json.loads(out)
    return {
        "tmp": tmp,
        "scenario": scenario,
        "bags": bags,
        "bag": bags / "T1-pushr-fake-lab-0",
        "row": report["trials"][0],
    }


def _messages(bag: Path, typestore: Any = None) -> tuple[dict[str, tuple[str, int]], list[tuple[str, int, Any]]]:
    """A bag's topics ({topic: (type, count)}) and its messages (topic, log time ns, decoded)."""
    with AnyReader([bag], default_typestore=typestore or bt.typestore()) as reader:
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        messages = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
    return topics, messages


def _same_outcome(replayed: dict[str, Any], recorded: dict[str, Any]) -> None:
    assert (replayed["success"], replayed["failure_reason"]) == (recorded["success"], recorded["failure_reason"])
    assert set(replayed["block_errors_m"]) == set(recorded["block_errors_m"])
    for block, error in recorded["block_errors_m"].items():
        assert replayed["block_errors_m"][block] == pytest.approx(error, abs=1e-9)


@pytest.mark.slow
def test_a_fake_lab_session_is_recorded_as_a_ros2_bag(session: dict[str, Any]) -> None:
    row, bag = session["row"], session["bag"]
    assert row["success"], row
    assert sorted(p.suffix for p in bag.iterdir()) == [".mcap", ".yaml"]  # a rosbag2 directory, MCAP storage
    assert "storage_identifier: mcap" in (bag / "metadata.yaml").read_text()
    assert not [p for p in session["bags"].iterdir() if p.name.startswith(".")]  # no scratch left behind
    topics, messages = _messages(bag)
    assert topics.keys() == {
        "/vrpn_client_node/car1/pose",
        "/vrpn_client_node/block1/pose",
        "/car1/ackermann_cmd",
        "/pushr/plan",
        "/pushr/trial",
        "/rosout",
    }
    assert topics["/vrpn_client_node/car1/pose"][0] == "geometry_msgs/msg/PoseStamped"
    assert topics["/car1/ackermann_cmd"][0] == "ackermann_msgs/msg/AckermannDriveStamped"
    # every frame has both bodies; the coordinator's 50 Hz from before the start to the end (makespan + 2 s)
    poses = topics["/vrpn_client_node/car1/pose"][1]
    assert poses == topics["/vrpn_client_node/block1/pose"][1] and poses > 40 * (row["makespan_s"] + 2.0)
    assert topics["/pushr/trial"][1] == 3 and topics["/pushr/plan"][1] == 1  # no repair: the one plan
    records = [json.loads(m.data) for topic, _, m in messages if topic == "/pushr/trial"]
    assert [r["kind"] for r in records] == ["session", "start", "outcome"]
    assert records[0]["scenario"] == "T1" and records[0]["seed"] == 0 and records[0]["robots"] == ["car1"]
    assert records[2]["row"] == row  # the outcome as stored
    start = records[1]["start_at"]
    # the poses: the first is where the plan starts (it was planned from it), the last is what the row's block
    # error was measured on
    plan = Plan.from_dict(json.loads(next(m.data for topic, _, m in messages if topic == "/pushr/plan")))
    car = [m for topic, _, m in messages if topic == "/vrpn_client_node/car1/pose"]
    block = [m for topic, _, m in messages if topic == "/vrpn_client_node/block1/pose"]
    assert car[0].header.frame_id == "world"
    x, y, yaw = MocapCalibration().planar_pose("car1", *_body(car[0]))
    assert (x, y, yaw) == pytest.approx(tuple(plan.start_pose("car1")), abs=1e-12)
    bx, by, _ = MocapCalibration().planar_pose("block1", *_body(block[-1]))
    assert math.hypot(bx - GOAL[0], by - GOAL[1]) == pytest.approx(row["block_errors_m"]["block1"], abs=1e-12)
    assert bt.header_ns(car[0]) < start * 1e9 < bt.header_ns(car[-1])
    # the car's commands, from the start on at 50 Hz, within its limits; it drove forward
    commands = [m for topic, _, m in messages if topic == "/car1/ackermann_cmd"]
    assert len(commands) > 40 * row["makespan_s"]
    stamps = [bt.header_ns(m) / 1e9 - start for m in commands]
    assert 0.0 <= stamps[0] < 0.1 and stamps == sorted(stamps)
    assert 0.1 < max(m.drive.speed for m in commands) <= plan.car.v_max + 1e-6
    steer_max = plan.car.params(plan.phases).steer_max
    assert all(abs(m.drive.steering_angle) <= steer_max + 1e-6 for m in commands)
    events = [m.msg for topic, _, m in messages if topic == "/rosout"]
    assert any("starts" in e for e in events) and "stop every robot: trial over" in events


def _body(message: Any) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    p, q = message.pose.position, message.pose.orientation
    return (p.x, p.y, p.z), (q.w, q.x, q.y, q.z)


@pytest.mark.slow
def test_the_recorded_bag_replays_to_the_same_outcome(session: dict[str, Any]) -> None:
    db = session["tmp"] / "replay.sqlite"
    argv = ["lab", "run", str(session["scenario"]), "--replay", str(session["bag"]), "--db", str(db), "--json"]
    code, out, err = _run(argv)
    assert code == 0, err
    report = json.loads(out)
    replayed = report["trials"][0]
    assert report["plant"] == "replay" and replayed["plant"] == "replay" and replayed["seed"] == 0
    _same_outcome(replayed, session["row"])
    assert report["replay"]["differences"] == [] and report["replay"]["recorded"] == session["row"]
    # the coordinator's monitor ran the whole recorded trial: about the recorded makespan
    assert replayed["makespan_s"] == pytest.approx(session["row"]["makespan_s"], abs=0.3)
    code, out, _ = _run(argv)  # stored: running it again finds it there
    assert code == 0 and json.loads(out)["ran"] == 0


@pytest.mark.slow
def test_a_ros1_bag_of_the_session_replays_to_the_same_outcome(session: dict[str, Any]) -> None:
    # The session's poses (on other topics: the pattern is an option) and its trial records, as ROS 1 messages
    # written with rosbags' ROS 1 writer.
    ros1 = get_typestore(Stores.ROS1_NOETIC)
    bag = session["tmp"] / "session.bag"
    _, messages = _messages(session["bag"])
    with Ros1Writer(bag) as writer:
        connections: dict[str, Any] = {}
        for topic, logged, m in messages:
            if topic == "/pushr/trial":
                name, typename, out = topic, bt.STRING, ros1.types[bt.STRING](data=m.data)
            elif topic.startswith("/vrpn_client_node/"):
                name, typename = topic.replace("/vrpn_client_node/", "/mocap/"), bt.POSE_STAMPED
                stamp = ros1.types["builtin_interfaces/msg/Time"](
                    sec=m.header.stamp.sec, nanosec=m.header.stamp.nanosec
                )
                head = ros1.types["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id="world")
                out = ros1.types[bt.POSE_STAMPED](header=head, pose=m.pose)
            else:
                continue
            if name not in connections:
                connections[name] = writer.add_connection(name, typename, typestore=ros1)
            writer.write(connections[name], logged, ros1.serialize_ros1(out, typename))
    db = session["tmp"] / "ros1.sqlite"
    argv = ["lab", "run", str(session["scenario"]), "--replay", str(bag), "--replay-topics", "/mocap/{body}/pose"]
    code, out, err = _run([*argv, "--db", str(db)])
    assert code == 0, err
    assert (
        out.splitlines()[-1]
        == f"replay of {bag}: the recorded outcome (success, failure reason, block errors) reproduced"
    )
    _same_outcome(_stored(db), session["row"])


def _stored(db: Path) -> dict[str, Any]:
    from experiments.store import ResultsStore

    with ResultsStore(db) as store:
        (row,) = store.rows()
    return row


@pytest.mark.slow
def test_bad_replay_and_bag_input_is_one_line_and_exit_2(session: dict[str, Any], tmp_path: Path) -> None:
    scenario, bag = str(session["scenario"]), str(session["bag"])
    strings = tmp_path / "strings"  # a bag without a pose topic
    with Writer(strings, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection("/chatter", bt.STRING, typestore=bt.typestore())
        writer.write(connection, 1, bt.typestore().serialize_cdr(bt.string_message("hello"), bt.STRING))
    silent = tmp_path / "silent"  # a pose topic without a message
    with Writer(silent, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection("/vrpn_client_node/car1/pose", bt.POSE_STAMPED, typestore=bt.typestore())
    cases = [
        (["--replay", str(tmp_path / "missing.bag")], "--replay: no bag at"),
        (
            ["--replay", str(silent)],
            f"--replay: '{silent}': its topics matching /vrpn_client_node/{{body}}/pose hold no message",
        ),
        (["--replay", str(tmp_path / "missing")], "--replay: no bag or replay log at"),
        (["--replay", str(strings)], "--replay: '" + str(strings) + "' has no geometry_msgs/msg/PoseStamped topic"),
        (
            ["--replay", bag, "--replay-topics", "/mocap/pose"],
            "--replay-topics: expected a topic pattern with one {body}",
        ),
        (["--replay", bag, "--fake"], "--replay: replays its motion capture"),
        (["--replay", bag, "--trials", "2"], "--trials: a replay runs its recording's one trial"),
        (["--replay-topics", "/mocap/{body}/pose", "--fake"], "--replay-topics: applies to --replay only"),
        (["--fake", "--bag", str(session["bags"])], "--bag: " + bag + " exists already"),  # seed 0's bag is there
        (["--fake", "--bag", str(session["scenario"])], "--bag: '" + scenario + "' is a file"),
    ]
    for flags, message in cases:
        code, out, err = _run(["lab", "run", scenario, "--db", str(tmp_path / "x.sqlite"), *flags])
        assert code == 2, (flags, err)
        assert err.startswith("pushr: error: " + message) and err.count("\n") == 1, (flags, err)
    code, _, err = _run(["lab", "run", "S2.a", "--replay", bag, "--db", str(tmp_path / "x.sqlite")])
    assert code == 2 and err == f"pushr: error: --replay: '{bag}' records a trial of T1, not S2.a\n"
    assert not (tmp_path / "x.sqlite").exists() or _count(tmp_path / "x.sqlite") == 0  # nothing ran


def _count(db: Path) -> int:
    from experiments.store import ResultsStore

    with ResultsStore(db) as store:
        return len(store.rows())


def test_bag_without_rosbags_says_which_extra_has_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = tmp_path / "t1.yaml"
    scenario.write_text(SCENARIO)
    monkeypatch.setitem(sys.modules, "rosbags", None)  # as if not installed
    code, _, err = _run(
        ["lab", "run", str(scenario), "--fake", "--bag", str(tmp_path / "bags"), "--db", str(tmp_path / "x.sqlite")]
    )
    assert (
        code == 2
        and err
        == "pushr: error: this command needs rosbags, which is not installed: the 'lab' extra: pip install '.[lab]' (in the pushr checkout)\n"
    )
    assert not (tmp_path / "bags").exists() and not (tmp_path / "x.sqlite").exists()  # before anything ran


def test_recorded_frames_read_back_exactly_and_unchanged_frames_are_left_out(tmp_path: Path) -> None:
    recorder = SessionRecorder({"scenario": "T1"})
    t0 = 1000.0
    a = {"car1": planar_body("car1", 1.0, 2.0, 0.3), "block1": planar_body("block1", -1.0, 0.5, -2.0, z=0.05)}
    moved = {**a, "car1": planar_body("car1", 1.000001, 2.0, 0.3)}
    frames = [
        MocapFrame(t0, a),
        MocapFrame(t0 + 0.005, a),  # unchanged, 5 ms later: left out
        MocapFrame(t0 + 0.010, moved),  # changed: kept
        MocapFrame(t0 + 0.010, a),  # not newer: left out
        MocapFrame(t0 + 0.040, moved),  # unchanged but a period later: kept (a still world is still captured)
        MocapFrame(t0 + 0.050, {"block1": a["block1"]}),  # car1 missing from this capture: kept so
    ]
    for frame in frames:
        recorder.frame(frame)
    recorder.sent("start", {"trial": "t", "start_at": t0 + 0.01 + recorder.offset})
    recorder.write(tmp_path / "bag")
    with pytest.raises(FieldError, match="--bag: '.*' exists already"):
        recorder.write(tmp_path / "bag")
    recording = read_bag(tmp_path / "bag")
    kept = [frames[0], frames[2], frames[4], frames[5]]
    assert [f.bodies for f in recording.frames] == [f.bodies for f in kept]  # positions, quaternions exactly
    offset = recorder.offset
    for got, want in zip(recording.frames, kept, strict=True):
        assert got.stamp == pytest.approx(want.stamp + offset, abs=2e-6)  # ns stamps of the wall clock
    assert recording.start == pytest.approx(t0 + 0.01 + offset, abs=1e-6)
    assert recording.session == {"kind": "session", "scenario": "T1"} and recording.outcome is None


class _Clock:
    def __init__(self) -> None:
        self.t = 50.0

    def __call__(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += seconds


def test_a_held_replay_waits_for_the_trial_then_plays_at_its_recorded_pace() -> None:
    # A foreign bag's captures, one body per message: car1 at 0.00, block1 at 0.01, then car1 moving.
    car = [planar_body("car1", 0.1 * k, 0.0, 0.0) for k in range(5)]
    block = planar_body("block1", 2.0, 0.0, 0.0)
    frames = [MocapFrame(10.00, {"car1": car[0]}), MocapFrame(10.01, {"block1": block})]
    frames += [MocapFrame(10.01 + 0.02 * k, {"car1": car[k]}) for k in range(1, 5)]  # 10.03 .. 10.09
    clock = _Clock()
    replay = Replay(Recording(frames), hold=True, clock=clock, sleep=clock.sleep)
    coordinator, node = replay.source(), replay.source(fresh=True)
    # before the trial: the first complete picture (both bodies), stamped when read
    for _ in range(2):
        frame = coordinator.next_frame(0.05)
        assert frame is not None and frame.stamp == clock.t and frame.bodies == {"car1": car[0], "block1": block}
        clock.t += 1.0
    # the trial starts at 60.0: the recorded start (the first complete picture's time, 10.01) is due then
    replay.align(60.0)
    replay.align(99.0)  # (the first alignment holds)
    clock.t = 60.0 + 0.035  # 10.03 is due (at 60.02), 10.05 not yet (60.04)
    frame = coordinator.next_frame(0.0)
    assert frame is not None and frame.stamp == pytest.approx(60.02) and frame.bodies == {"car1": car[1]}
    assert coordinator.next_frame(0.0) is None  # nothing new came due
    frame = coordinator.next_frame(0.1)  # waits for the next one: due at 60.04
    assert frame is not None and frame.bodies == {"car1": car[2]} and clock.t == pytest.approx(60.04, abs=1e-3)
    clock.t = 60.5  # past the end: what came due since (the last two), then the last picture, stamped when read
    frame = coordinator.next_frame(0.0)
    assert frame is not None and frame.stamp == pytest.approx(60.08) and frame.bodies == {"car1": car[4]}
    frame = coordinator.next_frame(0.0)
    assert frame is not None and frame.stamp == 60.5 and frame.bodies == {"car1": car[4], "block1": block}
    # the stand-in robot's view: every body's newest pose, stamped when read, at every read
    frame = node.next_frame(0.0)
    assert frame is not None and frame.stamp == 60.5 and frame.bodies == {"car1": car[4], "block1": block}


def test_a_replay_log_plays_from_its_opening_and_ends() -> None:
    frames = [MocapFrame(3.0 + 0.5 * k, {"car1": planar_body("car1", float(k), 0.0, 0.0)}) for k in range(3)]
    clock = _Clock()
    source = Replay(frames, clock=clock, sleep=clock.sleep).source()
    got = [source.next_frame(1.0) for _ in range(4)]
    assert [f.stamp if f else None for f in got] == [50.0, 50.5, 51.0, None]  # at their pace, then over
    assert [f.bodies["car1"].position[0] for f in got if f] == [0.0, 1.0, 2.0]
