"""Record one lab trial as a ROS 2 bag (MCAP storage): what the coordinator saw, on the topics of :mod:`.types`.

The recorder sits at the coordinator's two seams, so the coordinator itself is unchanged: its motion-capture
source (:meth:`SessionRecorder.source`: every frame the coordinator reads), its bus (:meth:`sent` and
:meth:`received`, through :class:`hardware_io.messages.TappedBus`: the plans, the start, the abort, the robots'
status with the commands they sent their VESCs) and its log (:meth:`event`: repairs).  Messages are kept in
memory (a trial's bag is a few MB) and written, sorted by time, when the trial is over (:meth:`write`): into a
temporary directory beside the target, renamed into place once complete, so a bag is there whole or not at all.

What is left out: a frame identical to the last one recorded less than one 50 Hz period before it (the fake
lab's simulated capture gives a frame per read, and the coordinator reads in a loop while it waits for the
robots); nothing else.  VESC telemetry is not recorded: no robot reports it to the coordinator.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hardware_io.bag import types as bt
from hardware_io.messages import Message
from hardware_io.mocap.sources import MocapFrame, MocapSource
from pushr.util.errors import FieldError

SAME_FRAME_S = 0.02  # s: an unchanged frame within this of the last one recorded is left out (one 50 Hz period)


class SessionRecorder:
    """One trial's bag (module docstring).  ``session``: the ``session`` record (scenario, system, robots, seed,
    ...); ``frame_id``: the poses' frame (``world`` for a z-up capture, :mod:`.types`)."""

    def __init__(self, session: Mapping[str, Any], frame_id: str = "world") -> None:
        # the sources stamp frames with the monotonic clock; the bag's clock is the wall clock
        self.offset = time.time() - time.monotonic()
        self.frame_id = frame_id
        self._lock = threading.Lock()  # the coordinator's thread and its supervisor's (its log) both record
        self._messages: list[tuple[int, int, str, str, Any]] = []  # (time ns, order, topic, type, message)
        self._last: MocapFrame | None = None
        self._plans: set[str] = set()
        self._states: dict[str, tuple[Any, ...]] = {}  # each robot's last reported state
        self._noted: set[tuple[Any, ...]] = set()  # repairs and aborts already noted (their messages are resent)
        self._started: set[float] = set()
        self.counts: dict[str, int] = {}
        self._add(bt.TRIAL_TOPIC, bt.STRING, bt.string_message(_json({"kind": "session", **session})))

    def _now(self) -> int:
        return bt.stamp_ns(time.time())

    def _add(self, topic: str, msgtype: str, message: Any, stamp: int | None = None) -> None:
        with self._lock:
            when = self._now() if stamp is None else stamp
            self._messages.append((when, len(self._messages), topic, msgtype, message))
            self.counts[topic] = self.counts.get(topic, 0) + 1

    # ---- the seams ----
    def source(self, inner: MocapSource) -> RecordingSource:
        """``inner`` with every frame it gives recorded."""
        return RecordingSource(inner, self)

    def frame(self, frame: MocapFrame) -> None:
        """A frame the coordinator read: one ``PoseStamped`` per body, stamped with its capture time."""
        last = self._last
        if last is not None and (
            frame.stamp <= last.stamp or (frame.stamp - last.stamp < SAME_FRAME_S and frame.bodies == last.bodies)
        ):
            return
        self._last = frame
        stamp = bt.stamp_ns(frame.stamp + self.offset)
        for name, body in frame.bodies.items():
            topic = bt.POSE_TOPIC.format(body=name)
            self._add(topic, bt.POSE_STAMPED, bt.pose_message(body, stamp, self.frame_id), stamp)

    def sent(self, kind: str, body: Mapping[str, Any]) -> None:
        """A message the coordinator sent (:mod:`hardware_io.messages`): a plan, the start, an abort."""
        if kind == "plan":
            text = _json(body.get("plan"))
            if text not in self._plans:  # the same document goes to every robot, and again until loaded
                self._plans.add(text)
                self._add(bt.PLAN_TOPIC, bt.STRING, bt.string_message(text))
            revision = body.get("revision")
            if revision and (body["robot"], revision) not in self._noted:
                self._noted.add((body["robot"], revision))
                self.event(f"repaired plan (revision {revision}) from {body.get('plan_start'):.2f} s", body["robot"])
        elif kind == "start":
            start = float(body["start_at"])
            if start not in self._started:  # (sent again until every robot has echoed it)
                self._started.add(start)
                record = {"kind": "start", "trial": body.get("trial"), "start_at": start}
                self._add(bt.TRIAL_TOPIC, bt.STRING, bt.string_message(_json(record)))
                self.event(f"trial {body.get('trial')} starts at {start:.3f} s (wall clock)")
        elif kind == "abort" and ("abort", body.get("reason")) not in self._noted:  # (sent five times)
            self._noted.add(("abort", body.get("reason")))
            reason = str(body.get("reason"))
            self.event(f"stop every robot: {reason}", level=bt.LOG_INFO if reason == "trial over" else bt.LOG_WARN)

    def received(self, messages: list[Message]) -> None:
        """The robots' status: their state changes as events, the commands they sent their VESCs."""
        for message in messages:
            if message.kind != "status":
                continue
            body, robot = message.body, message.sender
            state = (body.get("trial"), body.get("state"), body.get("reason"), bool(body.get("finished")))
            if self._states.get(robot) != state:
                self._states[robot] = state
                words = str(body.get("state")) + (f": {body['reason']}" if body.get("reason") else "")
                words += " (finished)" if body.get("finished") else ""
                self.event(words, robot, bt.LOG_WARN if body.get("failure") else bt.LOG_INFO)
            start = body.get("start_at")
            for t, speed, steering in body.get("commands") or ():
                if start is None:
                    break
                stamp = bt.stamp_ns(float(start) + float(t))
                message_ = bt.command_message(robot, stamp, float(speed), float(steering))
                self._add(bt.COMMAND_TOPIC.format(robot=robot), bt.ACKERMANN_STAMPED, message_, stamp)

    def event(self, text: str, name: str = "pushr.lab", level: int = bt.LOG_INFO) -> None:
        """An event in words (``name``: who it is about)."""
        stamp = self._now()
        self._add(bt.LOG_TOPIC, bt.LOG, bt.log_message(stamp, name, text, level), stamp)

    def outcome(self, row: Mapping[str, Any]) -> None:
        """The trial's row (the results store's, as ``pushr lab run --json`` prints it)."""
        self._add(bt.TRIAL_TOPIC, bt.STRING, bt.string_message(_json({"kind": "outcome", "row": row})))

    # ---- the bag ----
    def write(self, path: str | os.PathLike[str], field: str = "--bag") -> Path:
        """Write the bag (a rosbag2 directory: ``metadata.yaml`` and one ``.mcap`` file) at ``path``, which must
        not exist; whole or not at all (module docstring)."""
        from rosbags.rosbag2 import StoragePlugin, Writer

        target = Path(path)
        if target.exists():
            raise FieldError(field, f"'{target}' exists already; a bag is never overwritten")
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            scratch = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
        except OSError as exc:
            raise FieldError(field, f"cannot write in '{target.parent}': {exc.strerror or exc}") from None
        store = bt.typestore()
        try:
            bag = scratch / target.name  # (the storage file is named after the bag's directory)
            with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
                writer.set_custom_data("pushr.format", bt.BAG_FORMAT)
                connections: dict[str, Any] = {}
                with self._lock:
                    messages = sorted(self._messages, key=lambda m: (m[0], m[1]))
                for stamp, _, topic, msgtype, message in messages:
                    if topic not in connections:
                        connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
                    writer.write(connections[topic], stamp, store.serialize_cdr(message, msgtype))
            for file in bag.iterdir():  # on the disk before the rename makes the bag visible
                fd = os.open(file, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
            os.rename(bag, target)
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
        return target


class RecordingSource:
    """A motion-capture source whose frames are also handed to a :class:`SessionRecorder`."""

    def __init__(self, inner: MocapSource, recorder: SessionRecorder) -> None:
        self.inner, self.recorder = inner, recorder

    def next_frame(self, timeout: float) -> MocapFrame | None:
        frame = self.inner.next_frame(timeout)
        if frame is not None:
            self.recorder.frame(frame)
        return frame

    def close(self) -> None:
        self.inner.close()


def _json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"))
