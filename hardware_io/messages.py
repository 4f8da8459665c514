"""Authenticated messages between the lab coordinator and the robots, over ZeroMQ (pyzmq).

A message is two frames: an HMAC-SHA256 tag (32 bytes) keyed with the lab's shared secret, and the JSON payload
``{"kind", "sender", "session", "seq", "sent_at", "body"}`` (``session``: random per codec, so a restarted robot
or coordinator, whose ``seq`` starts again at 1, is not taken for a replay).  :meth:`MessageCodec.decode` drops,
and logs, anything that is not exactly that: a wrong or missing tag (an unauthenticated sender), malformed JSON
or fields, a message older than ``max_age_s`` by the sender's wall clock, or a sequence number not above the
last one seen from that sender's session (a replay).  The secret comes from the ``PUSHR_LAB_SECRET``
environment variable (or is generated for a fake lab); it never travels on the wire.

Sockets (:class:`CoordinatorBus`, :class:`RobotBus`): the coordinator binds a PUB socket for commands and a
PULL socket for the robots' status; robots connect a SUB and a PUSH socket.  The coordinator binds to the
loopback interface unless told otherwise (``tcp://127.0.0.1:*``: ephemeral ports, see ``endpoints``).
Kinds: ``plan`` (to one robot: its plan and controller; with a ``revision`` >= 1 and ``plan_start``, a repaired
plan of the running trial), ``start`` (the common start time), ``abort`` (stop
now), and from robots ``status`` (loaded, waiting, driving, stopped with a reason, finished).
"""

from __future__ import annotations

import hashlib
import hmac
import json
import logging
import os
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from pushr.util.errors import FieldError

log = logging.getLogger("pushr.lab")
SECRET_ENV = "PUSHR_LAB_SECRET"
KINDS = ("plan", "start", "abort", "status")


def lab_secret(generate: bool = False) -> bytes:
    """The shared secret from ``PUSHR_LAB_SECRET`` (at least 16 characters); a fresh random one if ``generate``."""
    value = os.environ.get(SECRET_ENV)
    if value is None:
        if generate:
            return secrets.token_bytes(32)
        raise FieldError(SECRET_ENV, "not set: every lab machine needs the same shared secret (16+ characters)")
    if len(value) < 16:
        raise FieldError(SECRET_ENV, f"too short ({len(value)} characters; use at least 16)")
    return value.encode()


@dataclass(frozen=True)
class Message:
    kind: str
    sender: str
    session: str
    seq: int
    sent_at: float  # s, the sender's wall clock (time.time)
    body: dict[str, Any]


class MessageCodec:
    """Signs and checks messages (module docstring); ``rejected`` counts the dropped ones by reason."""

    def __init__(self, secret: bytes, sender: str, max_age_s: float = 5.0, clock: Callable[[], float] = time.time):
        if len(secret) < 16:
            raise ValueError("the shared secret must be at least 16 bytes")
        self._secret, self.sender, self.max_age_s, self.clock = secret, sender, max_age_s, clock
        self._seq = 0
        self.session = secrets.token_hex(8)
        self._last_seen: dict[tuple[str, str], int] = {}
        self.rejected: dict[str, int] = {}

    def encode(self, kind: str, body: dict[str, Any]) -> list[bytes]:
        self._seq += 1
        payload = json.dumps(
            {
                "kind": kind,
                "sender": self.sender,
                "session": self.session,
                "seq": self._seq,
                "sent_at": self.clock(),
                "body": body,
            },
            separators=(",", ":"),
            sort_keys=True,
        ).encode()
        return [hmac.new(self._secret, payload, hashlib.sha256).digest(), payload]

    def _reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
        log.warning("dropped a message: %s", reason)

    def decode(self, frames: list[bytes]) -> Message | None:
        """The message, or None (dropped and logged) unless it is authentic, well-formed, fresh and new."""
        if len(frames) != 2:
            self._reject(f"{len(frames)} frames instead of 2")
            return None
        tag, payload = frames
        if not hmac.compare_digest(tag, hmac.new(self._secret, payload, hashlib.sha256).digest()):
            self._reject("bad authentication tag")
            return None
        try:
            data = json.loads(payload)
            message = Message(
                str(data["kind"]),
                str(data["sender"]),
                str(data["session"]),
                int(data["seq"]),
                float(data["sent_at"]),
                dict(data["body"]),
            )
        except (ValueError, KeyError, TypeError):
            self._reject("malformed payload")
            return None
        if message.kind not in KINDS:
            self._reject(f"unknown kind {message.kind!r}")
            return None
        if abs(self.clock() - message.sent_at) > self.max_age_s:
            self._reject(f"stale (sent {self.clock() - message.sent_at:.1f} s ago)")
            return None
        key = (message.sender, message.session)
        if message.seq <= self._last_seen.get(key, 0):
            self._reject(f"replayed sequence number {message.seq} from {message.sender}")
            return None
        self._last_seen[key] = message.seq
        return message


def _drain(sock: Any, codec: MessageCodec, timeout: float) -> list[Message]:
    """Every message waiting on ``sock`` (after up to ``timeout`` s for the first), decoded; forgeries dropped."""
    import zmq

    out = []
    if sock.poll(int(timeout * 1000)):
        while True:
            try:
                frames = sock.recv_multipart(zmq.NOBLOCK)
            except zmq.Again:
                break
            message = codec.decode(frames)
            if message is not None:
                out.append(message)
    return out


class CoordinatorBus:
    """The coordinator's sockets: PUB for commands, PULL for status (module docstring)."""

    def __init__(self, secret: bytes, bind: str = "tcp://127.0.0.1", ports: tuple[int, int] | None = None) -> None:
        """``ports``: (commands, status); None picks free ephemeral ports (see ``endpoints``)."""
        import zmq

        self._zmq = zmq
        self.codec = MessageCodec(secret, "coordinator")
        self._context: Any = zmq.Context.instance()
        self._pub = self._context.socket(zmq.PUB)
        self._pull = self._context.socket(zmq.PULL)
        for sock in (self._pub, self._pull):
            sock.setsockopt(zmq.LINGER, 0)
        try:
            self._pub.bind(f"{bind}:{ports[0] if ports else '*'}")
            self._pull.bind(f"{bind}:{ports[1] if ports else '*'}")
        except zmq.ZMQError as exc:
            self.close()
            raise FieldError("--bind", f"cannot bind {bind!r}: {exc}") from None
        self.endpoints = (
            self._pub.getsockopt_string(zmq.LAST_ENDPOINT),
            self._pull.getsockopt_string(zmq.LAST_ENDPOINT),
        )

    def send(self, kind: str, body: dict[str, Any]) -> None:
        self._pub.send_multipart(self.codec.encode(kind, body))

    def receive(self, timeout: float = 0.0) -> list[Message]:
        """The authentic messages that have arrived (waiting up to ``timeout`` s for the first)."""
        return _drain(self._pull, self.codec, timeout)

    def close(self) -> None:
        self._pub.close()
        self._pull.close()


class CommandBus(Protocol):
    """What the coordinator talks to the robots through: :class:`CoordinatorBus`, or a :class:`TappedBus`."""

    def send(self, kind: str, body: dict[str, Any]) -> None: ...

    def receive(self, timeout: float = 0.0) -> list[Message]: ...


class TappedBus:
    """A bus whose traffic is also handed to listeners: ``sent(kind, body)`` for each message sent and
    ``received(messages)`` for each batch received (e.g. a session recorder, :mod:`hardware_io.bag.write`, or a
    replay aligned on the start, ``pushr lab run --replay``).  Listeners only watch: the messages go on unchanged."""

    def __init__(
        self,
        bus: CommandBus,
        sent: Callable[[str, dict[str, Any]], None] | None = None,
        received: Callable[[list[Message]], None] | None = None,
    ) -> None:
        self.bus, self._sent, self._received = bus, sent, received

    def send(self, kind: str, body: dict[str, Any]) -> None:
        self.bus.send(kind, body)
        if self._sent is not None:
            self._sent(kind, body)

    def receive(self, timeout: float = 0.0) -> list[Message]:
        messages = self.bus.receive(timeout)
        if self._received is not None and messages:
            self._received(messages)
        return messages


class RobotBus:
    """A robot's sockets: SUB to the coordinator's commands (those for this robot or for all), PUSH for status."""

    def __init__(self, secret: bytes, robot: str, commands: str, status: str) -> None:
        import zmq

        self._zmq = zmq
        self.robot = robot
        self.codec = MessageCodec(secret, robot)
        self._context: Any = zmq.Context.instance()
        self._sub = self._context.socket(zmq.SUB)
        self._push = self._context.socket(zmq.PUSH)
        for sock in (self._sub, self._push):
            sock.setsockopt(zmq.LINGER, 0)
        self._sub.setsockopt(zmq.SUBSCRIBE, b"")
        self._sub.connect(commands)
        self._push.connect(status)

    def receive(self, timeout: float = 0.0) -> list[Message]:
        """The authentic commands for this robot (or for all) that have arrived (waiting up to ``timeout`` s)."""
        return [m for m in _drain(self._sub, self.codec, timeout) if m.body.get("robot", "*") in ("*", self.robot)]

    def send_status(self, body: dict[str, Any]) -> None:
        self._push.send_multipart(self.codec.encode("status", {"robot": self.robot, **body}))

    def close(self) -> None:
        self._sub.close()
        self._push.close()
