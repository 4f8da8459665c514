"""Sources of motion-capture frames: a real system (the ``motioncapture`` package), a simulated one, a replay.

Every source yields :class:`MocapFrame`: the rigid bodies seen in one capture, stamped with the source's
monotonic clock (s).  :func:`open_source` makes one from a URL:

- ``optitrack://HOST``, ``vicon://HOST``, ``qualisys://HOST``, ``vrpn://HOST[:PORT]``: the ``motioncapture``
  package (``pip install '.[lab]'``).  Its ``connect()`` blocks forever when no server answers, so it runs in a
  worker thread and a connection that takes longer than ``timeout`` s is an error naming the URL; frames are
  then read by a background thread and :meth:`MotionCaptureSource.next_frame` returns the newest;
- ``replay:PATH``: a log written by :func:`record` (CSV: ``stamp, body, x, y, z, qw, qx, qy, qz``), frame by
  frame in time order.

:class:`SimulatedSource` (no URL: it is built from a function giving the true poses, e.g. a plant's) is the
fake lab's and the tests' motion capture, z-up, with optional dropouts.
"""

from __future__ import annotations

import csv
import math
import threading
import time
from collections.abc import Callable, Iterable, Iterator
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


class ReplaySource:
    """The frames of a :func:`record` log, in time order; None once it is exhausted."""

    def __init__(self, path: str | Path) -> None:
        self._frames: Iterator[MocapFrame] = iter(read_log(path))

    def next_frame(self, timeout: float = 0.0) -> MocapFrame | None:
        return next(self._frames, None)

    def close(self) -> None:
        """Nothing to release (no socket or file is held open)."""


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


def read_log(path: str | Path) -> list[MocapFrame]:
    """The frames of a replay log, sorted by stamp; a malformed row is an error naming its line."""
    try:
        f = open(path, newline="")  # noqa: SIM115 -- closed below
    except OSError as exc:
        raise MocapError("--mocap", f"cannot read replay log {str(path)!r}: {exc.strerror or exc}") from None
    frames: dict[float, dict[str, RigidBody]] = {}
    with f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None or tuple(header) != LOG_COLUMNS:
            raise MocapError("--mocap", f"{str(path)!r}: expected the header {','.join(LOG_COLUMNS)}")
        for line, row in enumerate(reader, start=2):
            try:
                if len(row) != len(LOG_COLUMNS):
                    raise ValueError(f"{len(row)} columns")
                stamp, *numbers = (float(v) for v in (row[0], *row[2:]))
                if not all(math.isfinite(v) for v in (stamp, *numbers)):
                    raise ValueError("a non-finite number")
            except ValueError as exc:
                raise MocapError("--mocap", f"{str(path)!r} line {line}: {exc}") from None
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
        return ReplaySource(url[len("replay:") :])
    kind, sep, host = url.partition("://")
    if not sep or not host:
        raise MocapError("--mocap", f"expected KIND://HOST or replay:PATH, got {url!r}")
    return MotionCaptureSource(kind, host, timeout)
