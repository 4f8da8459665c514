"""Motion capture (hardware_io.mocap): frame conversion and offsets, the tracker's age and velocity, replay
logs, and a connection that never answers."""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hardware_io.mocap.calibration import (
    BodyCalibration,
    MocapCalibration,
    MocapCalibrationError,
    load_mocap_calibration,
)
from hardware_io.mocap.sources import (
    MocapError,
    MocapFrame,
    MotionCaptureSource,
    RigidBody,
    SimulatedSource,
    open_source,
    planar_body,
    read_log,
    record,
)
from hardware_io.mocap.tracker import PoseTracker, PoseUnavailable

ANGLES = st.floats(min_value=-3.1, max_value=3.1)
COORDS = st.floats(min_value=-5.0, max_value=5.0)


@settings(max_examples=100, deadline=None)
@given(x=COORDS, y=COORDS, yaw=ANGLES, ahead=st.floats(-0.3, 0.3), left=st.floats(-0.1, 0.1), off=ANGLES)
def test_z_up_bodies_give_their_planar_pose_with_offsets(
    x: float, y: float, yaw: float, ahead: float, left: float, off: float
) -> None:
    body = planar_body("b", x, y, yaw, z=0.2)
    cal = MocapCalibration("z", {"car1": BodyCalibration("b", (ahead, left), off)})
    px, py, pyaw = cal.planar_pose("car1", body.position, body.quaternion)
    heading = yaw + off
    assert px == pytest.approx(x + ahead * math.cos(heading) - left * math.sin(heading), abs=1e-9)
    assert py == pytest.approx(y + ahead * math.sin(heading) + left * math.cos(heading), abs=1e-9)
    assert math.remainder(pyaw - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert -math.pi <= pyaw <= math.pi


@settings(max_examples=100, deadline=None)
@given(x=COORDS, y=COORDS, yaw=ANGLES)
def test_y_up_frames_are_turned_to_z_up(x: float, y: float, yaw: float) -> None:
    # The same body seen by a y-up system: world (x, y, z) is (x, z, -y) there, and the yaw about world z is a
    # rotation about the system's y axis (by the same angle: +90 deg about x maps y-up onto z-up).
    position = (x, 0.15, -y)
    quaternion = (math.cos(yaw / 2.0), 0.0, math.sin(yaw / 2.0), 0.0)
    px, py, pyaw = MocapCalibration("y").planar_pose("car1", position, quaternion)
    assert (px, py) == (pytest.approx(x, abs=1e-9), pytest.approx(y, abs=1e-9))
    assert math.remainder(pyaw - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_tracker_reports_age_staleness_and_a_filtered_velocity() -> None:
    tracker = PoseTracker(["car1", "car2"], max_age=0.1, velocity_tau=0.05)
    with pytest.raises(PoseUnavailable, match="missing"):
        tracker.latest("car1", 0.0)
    dt = 1.0 / 120.0
    for k in range(120):  # 1 s at 0.4 m/s along +45 deg; car2 only at first
        t = k * dt
        bodies = {"car1": planar_body("car1", 0.4 * t / math.sqrt(2), 0.4 * t / math.sqrt(2), math.pi / 4)}
        if k < 3:
            bodies["car2"] = planar_body("car2", 1.0, 1.0, 0.0)
        tracker.update(MocapFrame(t, bodies))
    now = 119 * dt + 0.02
    p = tracker.latest("car1", now)
    assert p.age == pytest.approx(0.02) and p.pose[2] == pytest.approx(math.pi / 4)
    assert p.speed == pytest.approx(0.4, abs=1e-6)  # the filter has converged on a constant velocity
    with pytest.raises(PoseUnavailable, match="stale") as info:
        tracker.latest("car2", now)  # never reused silently
    assert info.value.age == pytest.approx(now - 2 * dt)
    # A repeated (same-stamp) frame changes nothing.
    tracker.update(MocapFrame(119 * dt, {"car1": planar_body("car1", 9.0, 9.0, 0.0)}))
    assert tracker.latest("car1", now).pose[0] == pytest.approx(p.pose[0])


def test_simulated_source_drops_bodies_on_request() -> None:
    clock = iter([0.0, 0.01, 0.02])
    source = SimulatedSource(
        lambda: {"car1": (1.0, 2.0, 0.5)}, clock=lambda: next(clock), dropout=lambda name, t: 0.005 < t < 0.015
    )
    frames = [source.next_frame() for _ in range(3)]
    assert [sorted(f.bodies) for f in frames if f is not None] == [["car1"], [], ["car1"]]


def test_a_simulated_frame_is_stamped_when_its_poses_were_taken() -> None:
    # poses() that waits 300 ms (e.g. for the fake lab's plant lock): the stamp is the time after the wait, not
    # before it, or the frame would be 300 ms old on arrival and the robot's pose taken for stale.
    now = [10.0]

    def poses() -> dict[str, tuple[float, float, float]]:
        now[0] += 0.3
        return {"car1": (1.0, 2.0, 0.5)}

    frame = SimulatedSource(poses, clock=lambda: now[0]).next_frame()
    assert frame is not None and frame.stamp == pytest.approx(10.3) and set(frame.bodies) == {"car1"}


def test_replay_log_round_trip_and_errors(tmp_path: Path) -> None:
    frames = [
        MocapFrame(0.0, {"a": planar_body("a", 1.0, 2.0, 0.3), "b": planar_body("b", -1.0, 0.5, -2.0)}),
        MocapFrame(0.01, {"a": planar_body("a", 1.1, 2.0, 0.3)}),
    ]
    log = tmp_path / "mocap.csv"
    record(frames, log)
    assert read_log(log) == frames
    # played on this machine's clock from its opening, at the recorded pace, then over
    source = open_source(f"replay:{log}")
    first, second = source.next_frame(0.0), source.next_frame(5.0)
    assert first is not None and second is not None
    assert [first.bodies, second.bodies] == [frames[0].bodies, frames[1].bodies]
    assert second.stamp - first.stamp == pytest.approx(0.01, abs=1e-9)
    assert source.next_frame(0.0) is None
    with pytest.raises(MocapError, match="--mocap: no bag or replay log at"):
        open_source(f"replay:{tmp_path / 'missing.csv'}")
    log.write_text("stamp,body,x,y,z,qw,qx,qy,qz\n0.0,a,1,2,3,1,0,0\n")
    with pytest.raises(MocapError, match="line 2"):
        read_log(log)
    with pytest.raises(MocapError):
        open_source("optitrack")


def test_a_connection_that_never_answers_times_out() -> None:
    release, returned = threading.Event(), threading.Event()

    def blocking_connect(kind: str, options: dict[str, str]) -> object:
        release.wait(5.0)  # like motioncapture.connect without a server
        returned.set()
        raise RuntimeError("gave up")

    with pytest.raises(MocapError, match=r"no answer from optitrack://10\.0\.0\.9 within 0\.2 s"):
        MotionCaptureSource("optitrack", "10.0.0.9", timeout=0.2, connect=blocking_connect)
    # Given up on, not waited for: the connection attempt is still blocked when the error is raised.
    assert not returned.is_set()
    release.set()


def test_motioncapture_backend_delivers_the_newest_frame() -> None:
    class Rotation:
        w, x, y, z = 1.0, 0.0, 0.0, 0.0

    class Body:
        def __init__(self, x: float) -> None:
            self.position = (x, 0.0, 0.0)
            self.rotation = Rotation()

    class Fake:
        def __init__(self) -> None:
            self.k = 0

        def waitForNextFrame(self) -> None:  # noqa: N802 -- the package's name
            time.sleep(0.005)
            self.k += 1

        @property
        def rigidBodies(self) -> dict[str, Body]:  # noqa: N802
            return {"car1": Body(0.01 * self.k)}

    source = MotionCaptureSource("vicon", "host", timeout=1.0, connect=lambda kind, options: Fake())
    try:
        first = source.next_frame(1.0)
        assert first is not None and isinstance(first.bodies["car1"], RigidBody)
        second = source.next_frame(1.0)
        assert second is not None and second.stamp > first.stamp
        assert second.bodies["car1"].position[0] > first.bodies["car1"].position[0]
    finally:
        source.close()


def test_calibration_file(tmp_path: Path) -> None:
    path = tmp_path / "mocap.yaml"
    path.write_text(
        "format: pushr-mocap-calibration/1\nup_axis: y\nbodies:\n"
        "  car1: {rigid_body: mushr1, marker_offset: [-0.05, 0.01], yaw_offset: 0.02}\n"
    )
    cal = load_mocap_calibration(path)
    assert cal.up_axis == "y" and cal.body("car1") == BodyCalibration("mushr1", (-0.05, 0.01), 0.02)
    assert cal.body("car2") == BodyCalibration("car2")
    for text, field in (
        ("format: pushr-mocap-calibration/1\nup_axis: x\n", "up_axis"),
        ("format: pushr-mocap-calibration/1\nbodies: {car1: {marker_offset: [1]}}\n", "bodies.car1.marker_offset"),
        ("format: pushr-mocap-calibration/1\nbodies: {car1: {offset: 1}}\n", "bodies.car1.offset"),
        ("format: nope\n", "format"),
    ):
        path.write_text(text)
        with pytest.raises(MocapCalibrationError) as info:
            load_mocap_calibration(path)
        assert str(info.value).startswith(field), str(info.value)
