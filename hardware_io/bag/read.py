"""A recorded session's motion capture from a ROS 1 (``.bag``) or ROS 2 bag (a directory), with rosbags'
``AnyReader``: the ``geometry_msgs/PoseStamped`` messages on the topics matching a pattern (``{body}`` the
rigid body's name, default :data:`.types.POSE_TOPIC`), grouped into frames by their ``header.stamp`` (the
log time where the header has none), and what a lab bag adds on ``/pushr/trial`` (:mod:`.write`): the
recorded start, the session record and the trial's row.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hardware_io.bag import types as bt
from hardware_io.mocap.sources import MocapError, MocapFrame, Recording, RigidBody, frames_digest


def read_bag(path: str | Path, topics: str | None = None, field: str = "--replay") -> Recording:
    """The recording in the bag at ``path`` (module docstring); a missing or unreadable bag, or one without a
    pose topic matching ``topics``, is an error naming ``field``."""
    from rosbags.highlevel import AnyReader, AnyReaderError

    path = Path(path)
    pattern = topics or bt.POSE_TOPIC
    regex = bt.topic_pattern(pattern)
    if not path.exists():
        raise MocapError(field, f"no bag at '{path}'")
    frames: dict[int, dict[str, RigidBody]] = {}
    records: list[dict[str, Any]] = []
    try:
        with AnyReader([path], default_typestore=bt.typestore()) as reader:
            poses = {}
            for c in reader.connections:
                match = regex.fullmatch(c.topic)
                if match and c.msgtype == bt.POSE_STAMPED:
                    poses[c.id] = match["body"]
            if not poses:
                found = ", ".join(sorted(f"{c.topic} ({c.msgtype})" for c in reader.connections)) or "none"
                raise MocapError(
                    field, f"'{path}' has no {bt.POSE_STAMPED} topic matching {pattern} (its topics: {found})"
                )
            trial = [c for c in reader.connections if c.topic == bt.TRIAL_TOPIC and c.msgtype == bt.STRING]
            wanted = [c for c in reader.connections if c.id in poses] + trial
            for connection, logged, raw in reader.messages(connections=wanted):
                message: Any = reader.deserialize(raw, connection.msgtype)
                if connection.id in poses:
                    name = poses[connection.id]
                    stamp = bt.header_ns(message) or logged
                    frames.setdefault(stamp, {})[name] = bt.rigid_body(name, message)
                else:
                    records.append(_record(message.data, path, field))
    except (AnyReaderError, OSError) as exc:  # (rosbags' reader errors are AnyReaderError; a bad file, OSError)
        raise MocapError(field, f"cannot read the bag '{path}': {exc}") from None
    ordered = [MocapFrame(stamp / 1e9, bodies) for stamp, bodies in sorted(frames.items())]
    if not ordered:
        raise MocapError(field, f"'{path}': its topics matching {pattern} hold no message")
    start = next((float(r["start_at"]) for r in records if r.get("kind") == "start"), None)
    session = next((r for r in records if r.get("kind") == "session"), None)
    outcome = next((r["row"] for r in records if r.get("kind") == "outcome"), None)
    return Recording(ordered, start, session, outcome, frames_digest(ordered))


def _record(text: str, path: Path, field: str) -> dict[str, Any]:
    try:
        record = json.loads(text)
    except ValueError:
        record = None
    if not isinstance(record, dict):
        raise MocapError(field, f"'{path}': a {bt.TRIAL_TOPIC} message is not a JSON object")
    return record
