"""Sources of motion-capture frames: a real system (the ``motioncapture`` package), a simulated one, a replay.

Every source yields :class:`MocapFrame`: the rigid bodies seen in one capture, stamped with the source's
monotonic clock (s).  :func:`open_source` makes one from a URL:

- ``optitrack://HOST``, ``vicon://HOST``, ``qualisys://HOST``, ``vrpn://HOST[:PORT]``: the ``motioncapture``
  package (``pip install '.[lab]'``).  Its ``connect()`` blocks forever when no server answers, so it runs in a
  worker thread and a connection that takes longer than ``timeout`` s is an error naming the URL; frames are
  then read by a background thread and :meth:`MotionCaptureSource.next_frame` returns the newest;
- ``replay:PATH``: recorded motion capture (:func:`read_recording`): a ROS 1 or ROS 2 bag of
  ``geometry_msgs/PoseStamped`` poses (:mod:`hardware_io.bag`), or a log written by :func:`record` (CSV:
  ``stamp, body, x, y, z, qw, qx, qy, qz``), played on this machine's clock at its recorded pace
  (:class:`Replay`, which ``pushr lab run --replay`` also aligns on the replayed trial's start).

:class:`SimulatedSource` (no URL: it is built from a function giving the true poses, e.g. a plant's) is the
fake lab's and the tests' motion capture, z-up, with optional dropouts.
"""

from __future__ import annotations

import bisect
import csv
import math
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from pushr.util.errors import FieldError


class MocapError(FieldError):
    """A motion-capture source that cannot be opened or read (exit code 2)."""


@dataclass(frozen=True)
class RigidBody:
    """A rigid body: ``position`` (m) and ``quaternion`` (w, x, y, z) in the capture system's frame."""

    name: str
    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]


@dataclass(frozen=True)
class MocapFrame:
    """The bodies of one capture, by name, and its time stamp (s, the source's monotonic clock)."""

    stamp: float
    bodies: dict[str, RigidBody] = field(default_factory=dict)


class MocapSource(Protocol):
    def next_frame(self, timeout: float) -> MocapFrame | None:
        """The next (newest) frame, or None if none came within ``timeout`` s."""
        ...

    def close(self) -> None: ...


def planar_body(name: str, x: float, y: float, yaw: float, z: float = 0.0) -> RigidBody:
    """A z-up rigid body at planar pose (x, y, yaw)."""
    return RigidBody(name, (x, y, z), (math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)))


class SimulatedSource:
    """Frames from ``poses()`` -> {body name: (x, y, yaw)} (z-up), stamped with ``clock()`` read once the poses
    are in, one per call.

    ``dropout(name, stamp)`` -> True leaves a body out of that frame (fault injection)."""

    def __init__(
        self,
        poses: Callable[[], dict[str, tuple[float, float, float]]],
        clock: Callable[[], float] = time.monotonic,
        dropout: Callable[[str, float], bool] | None = None,
    ) -> None:
        self.poses, self.clock, self.dropout = poses, clock, dropout

    def next_frame(self, timeout: float = 0.0) -> MocapFrame | None:
        poses = self.poses()
        stamp = self.clock()  # when the poses were taken (after any wait for them, e.g. for a plant's lock)
        bodies = {
            name: planar_body(name, *pose)
            for name, pose in poses.items()
            if self.dropout is None or not self.dropout(name, stamp)
        }
        return MocapFrame(stamp, bodies)

    def close(self) -> None:
        """Nothing to release (no socket or file is held open)."""


@dataclass(frozen=True)
class Recording:
    """Recorded motion capture: ``frames`` in time order (stamps s on the recording's clock), and what a lab bag
    adds (:mod:`hardware_io.bag`): ``start``, the recorded trial's common start (s, the same clock; None: not
    recorded), ``session`` and ``outcome`` (its session record and its trial's row; None: not recorded);
    ``digest``, a SHA-256 of the frames (the recording's identity)."""

    frames: list[MocapFrame]
    start: float | None = None
    session: dict[str, Any] | None = None
    outcome: dict[str, Any] | None = None
    digest: str = ""


def is_bag(path: str | Path) -> bool:
    """Whether ``path`` is a ROS bag: a ROS 1 ``.bag`` file or a ROS 2 bag directory (with ``metadata.yaml``)."""
    path = Path(path)
    return path.suffix == ".bag" or (path.is_dir() and (path / "metadata.yaml").exists())


def read_recording(path: str | Path, topics: str | None = None, field: str = "--mocap") -> Recording:
    """The motion capture recorded at ``path``: a ROS 1 or ROS 2 bag (:func:`hardware_io.bag.read.read_bag`:
    ``geometry_msgs/PoseStamped`` on the topics matching ``topics``, default
    :data:`hardware_io.bag.types.POSE_TOPIC`) or a :func:`record` log; errors name ``field``."""
    if is_bag(path):
        from hardware_io.bag.read import read_bag  # (only for a bag: rosbags is the 'lab' extra's)

        return read_bag(path, topics, field)
    if not Path(path).exists():
        raise MocapError(field, f"no bag or replay log at {str(path)!r}")
    frames = read_log(path, field)
    if not frames:
        raise MocapError(field, f"{str(path)!r} holds no frame")
    return Recording(frames, digest=frames_digest(frames))


def frames_digest(frames: Iterable[MocapFrame]) -> str:
    """A SHA-256 (hex) of the frames' stamps, names, positions and orientations."""
    import hashlib

    digest = hashlib.sha256()
    for frame in frames:
        for body in frame.bodies.values():
            digest.update(repr((frame.stamp, body.name, body.position, body.quaternion)).encode())
    return digest.hexdigest()


class Replay:
    """Recorded frames played on this machine's monotonic clock: a frame recorded at ``s`` is due at
    ``s + offset``.  Each consumer reads it through its own :meth:`source` (as every computer of the lab reads the
    capture system itself).

    Without ``hold`` (``replay:PATH``) it plays from its creation (its first frame due at once) and its sources
    give None once it is over.  With ``hold`` (``pushr lab run --replay``) it waits for the trial: until
    :meth:`align` is told when the replayed trial starts, its sources give the first complete picture (every
    body's first pose: what the recorded coordinator measured the starts from), stamped when read; from then on
    the frame recorded at ``start`` (the recorded trial's start, default that first picture's time) is due at
    the replayed start and the rest follow at their recorded intervals; after the last frame, the last picture
    (every body's last pose), stamped when read: the world as the recording left it."""

    def __init__(
        self,
        recording: Recording | list[MocapFrame],
        hold: bool = False,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if isinstance(recording, list):
            recording = Recording(recording)
        self.frames = sorted(recording.frames, key=lambda f: f.stamp)
        if not self.frames:
            raise ValueError("a replay needs at least one frame")
        self.stamps = [f.stamp for f in self.frames]
        self.clock, self.sleep, self.hold = clock, sleep, hold
        names = {n for f in self.frames for n in f.bodies}
        self.first: dict[str, RigidBody] = {}
        self.first_index = 0  # the frames the first picture is made of (recorded before the others)
        for frame in self.frames:
            self.first_index += 1
            self.first.update(frame.bodies)
            if len(self.first) == len(names):
                break
        self.last: dict[str, RigidBody] = {}
        for frame in self.frames:
            self.last.update(frame.bodies)
        if not hold:
            self.start = self.stamps[0]
            self.offset: float | None = clock() - self.start
        else:
            self.start = recording.start if recording.start is not None else self.stamps[self.first_index - 1]
            self.offset = None

    def align(self, local_start: float) -> None:
        """The replayed trial starts at ``local_start`` (this clock): the recorded start is due then.  The first
        alignment holds (a start signal is sent again until every robot has echoed it)."""
        if self.offset is None:
            self.offset = local_start - self.start

    def due(self, now: float) -> int:
        """How many frames are due at ``now`` (0 before :meth:`align`)."""
        if self.offset is None:
            return 0
        return bisect.bisect_right(self.stamps, now - self.offset)

    def local(self, index: int) -> float:
        """When frame ``index`` is due (this clock); only once aligned."""
        assert self.offset is not None
        return self.stamps[index] + self.offset

    def source(self, fresh: bool = False) -> ReplaySource:
        """A consumer's source; ``fresh``: every read gives every body's newest pose stamped when read (the
        replay's stand-in robots, whose own capture it is not: a gap in the recording must not stop them)."""
        return ReplaySource(self, fresh)


class ReplaySource:
    """One consumer's frames of a :class:`Replay`: each read gives what came due since the previous one (every
    body's newest pose among those frames, stamped with the newest frame's due time), waiting up to ``timeout`` s
    for a frame to come due; None if none did (see :class:`Replay` for before and after)."""

    def __init__(self, replay: Replay, fresh: bool = False) -> None:
        self.replay, self.fresh = replay, fresh
        self._next = replay.first_index if replay.hold else 0  # the first frame not given yet
        self._bodies: dict[str, RigidBody] = dict(replay.first) if replay.hold else {}

    def next_frame(self, timeout: float = 0.0) -> MocapFrame | None:
        replay = self.replay
        deadline = replay.clock() + timeout
        while True:
            now = replay.clock()
            frame = self._take(now)
            if frame is not None or now >= deadline:
                return frame
            wait = deadline - now
            if replay.offset is not None and self._next < len(replay.frames):
                wait = min(wait, max(replay.local(self._next) - now, 1e-4))
            replay.sleep(wait)

    def _take(self, now: float) -> MocapFrame | None:
        replay = self.replay
        due = replay.due(now)
        if due > self._next:
            bodies: dict[str, RigidBody] = {}
            for frame in replay.frames[self._next : due]:
                bodies.update(frame.bodies)
            self._next = due
            self._bodies.update(bodies)
            return MocapFrame(now, dict(self._bodies)) if self.fresh else MocapFrame(replay.local(due - 1), bodies)
        if self.fresh and self._bodies and (replay.hold or due < len(replay.frames)):
            return MocapFrame(now, dict(self._bodies))
        if replay.hold and self._next <= replay.first_index:
            return MocapFrame(now, dict(replay.first))
        if replay.hold and self._next == len(replay.frames):
            return MocapFrame(now, dict(replay.last))
        return None

    def close(self) -> None:
        """Nothing to release (the frames are in memory)."""


LOG_COLUMNS = ("stamp", "body", "x", "y", "z", "qw", "qx", "qy", "qz")


def record(frames: Iterable[MocapFrame], path: str | Path) -> None:
    """Write frames as a replay log (atomically)."""
    from pushr.util.atomic import atomic_path

    with atomic_path(path, "--log") as tmp, open(tmp, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(LOG_COLUMNS)
        for frame in frames:
            for body in frame.bodies.values():
                writer.writerow([repr(frame.stamp), body.name, *map(repr, body.position), *map(repr, body.quaternion)])


def read_log(path: str | Path, field: str = "--mocap") -> list[MocapFrame]:
    """The frames of a replay log, sorted by stamp; a malformed row is an error naming its line (and ``field``)."""
    try:
        f = open(path, newline="")  # noqa: SIM115 -- closed below
    except OSError as exc:
        raise MocapError(field, f"cannot read replay log {str(path)!r}: {exc.strerror or exc}") from None
    frames: dict[float, dict[str, RigidBody]] = {}
    with f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None or tuple(header) != LOG_COLUMNS:
            raise MocapError(field, f"{str(path)!r}: expected the header {','.join(LOG_COLUMNS)}")
        for line, row in enumerate(reader, start=2):
            try:
                if len(row) != len(LOG_COLUMNS):
                    raise ValueError(f"{len(row)} columns")
                stamp, *numbers = (float(v) for v in (row[0], *row[2:]))
                if not all(math.isfinite(v) for v in (stamp, *numbers)):
                    raise ValueError("a non-finite number")
            except ValueError as exc:
                raise MocapError(field, f"{str(path)!r} line {line}: {exc}") from None
            frames.setdefault(stamp, {})[row[1]] = RigidBody(row[1], tuple(numbers[:3]), tuple(numbers[3:]))  # type: ignore[arg-type]
    return [MocapFrame(stamp, bodies) for stamp, bodies in sorted(frames.items())]


class MotionCaptureSource:
    """A real motion-capture system through the ``motioncapture`` package (module docstring)."""

    KINDS = ("optitrack", "vicon", "qualisys", "vrpn")

    def __init__(
        self,
        kind: str,
        hostname: str,
        timeout: float = 5.0,
        connect: Callable[[str, dict[str, str]], Any] | None = None,
    ) -> None:
        if kind not in self.KINDS:
            raise MocapError("--mocap", f"unknown motion capture {kind!r}; choose from {', '.join(self.KINDS)}")
        if connect is None:
            try:
                import motioncapture
            except ImportError:
                raise MocapError(
                    "--mocap",
                    "the motioncapture package is missing: install the 'lab' extra, pip install '.[lab]' "
                    "(in the pushr checkout)",
                ) from None
            connect = motioncapture.connect
        result: dict[str, Any] = {}

        def attempt() -> None:
            try:
                result["mocap"] = connect(kind, {"hostname": hostname})
            except Exception as exc:  # noqa: BLE001 -- reported below, with the URL
                result["error"] = exc

        worker = threading.Thread(target=attempt, name=f"mocap-connect-{kind}", daemon=True)
        worker.start()
        worker.join(timeout)
        if worker.is_alive():  # connect() blocks forever without a server; the daemon thread is abandoned
            raise MocapError("--mocap", f"no answer from {kind}://{hostname} within {timeout:g} s")
        if "error" in result:
            raise MocapError("--mocap", f"cannot connect to {kind}://{hostname}: {result['error']}")
        self._mocap = result["mocap"]
        self._latest: MocapFrame | None = None
        self._seen: float | None = None
        self._changed = threading.Condition()
        self._running = True
        self._reader = threading.Thread(target=self._read, name=f"mocap-read-{kind}", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while self._running:
            try:
                self._mocap.waitForNextFrame()
                stamp = time.monotonic()
                bodies = {
                    name: RigidBody(
                        name,
                        tuple(float(v) for v in body.position),  # type: ignore[arg-type]
                        (
                            float(body.rotation.w),
                            float(body.rotation.x),
                            float(body.rotation.y),
                            float(body.rotation.z),
                        ),
                    )
                    for name, body in self._mocap.rigidBodies.items()
                }
            except Exception:  # noqa: BLE001 -- a failing reader leaves the frames to go stale, which stops the cars
                time.sleep(0.01)
                continue
            with self._changed:
                self._latest = MocapFrame(stamp, bodies)
                self._changed.notify_all()

    def next_frame(self, timeout: float) -> MocapFrame | None:
        with self._changed:
            if self._latest is None or self._latest.stamp == self._seen:
                self._changed.wait(timeout)
            frame = self._latest
            if frame is None or frame.stamp == self._seen:
                return None
            self._seen = frame.stamp
            return frame

    def close(self) -> None:
        self._running = False


def open_source(url: str, timeout: float = 5.0) -> MocapSource:
    """A source from a URL (module docstring)."""
    if url.startswith("replay:"):
        return Replay(read_recording(url[len("replay:") :])).source()
    kind, sep, host = url.partition("://")
    if not sep or not host:
        raise MocapError("--mocap", f"expected KIND://HOST or replay:PATH, got {url!r}")
    return MotionCaptureSource(kind, host, timeout)
