"""The VESC serial protocol: frames, a streaming decoder that resynchronizes, and the commands MuSHR uses.

Frames (bldc firmware ``packet.c``):

- short: ``0x02, len (1 byte), payload, crc16 (2 bytes, big-endian), 0x03`` for payloads of 1..255 bytes;
- long: ``0x03, len (2 bytes, big-endian), payload, crc16, 0x03`` for longer payloads (up to 65,535 bytes).

The CRC is CRC-16/XMODEM (CCITT polynomial 0x1021, initial value 0) of the payload, equal to
``binascii.crc_hqx(payload, 0)``.  A payload's first byte is the command id.  Integers are big-endian; the
firmware scales floats to integers (``buffer_append_float32(value, scale)`` sends ``int32(value * scale)``).

Commands (``COMM_PACKET_ID``): ``COMM_GET_VALUES`` (4) asks for telemetry, ``COMM_SET_RPM`` (8) sets the
electrical RPM (int32), ``COMM_SET_SERVO_POS`` (12) the servo position (int16 of position x 1000, 0..1).
Example: ``encode_frame(set_rpm(3000))`` = ``02 05 08 00 00 0b b8 f8 04 03``.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass, fields

COMM_GET_VALUES = 4
COMM_SET_RPM = 8
COMM_SET_SERVO_POS = 12

SHORT_START, LONG_START, END = 0x02, 0x03, 0x03
MAX_SHORT = 255
MAX_PAYLOAD = 65_535


class VescProtocolError(ValueError):
    """A payload that cannot be encoded, or a reply that does not decode."""


def crc16(payload: bytes) -> int:
    """CRC-16/XMODEM of ``payload`` (the VESC's checksum)."""
    return binascii.crc_hqx(payload, 0)


def encode_frame(payload: bytes) -> bytes:
    """``payload`` framed for the wire (short frame up to 255 bytes, long frame beyond)."""
    n = len(payload)
    if not 1 <= n <= MAX_PAYLOAD:
        raise VescProtocolError(f"payload length must be 1..{MAX_PAYLOAD} bytes, got {n}")
    head = bytes([SHORT_START, n]) if n <= MAX_SHORT else bytes([LONG_START]) + struct.pack(">H", n)
    return head + payload + struct.pack(">H", crc16(payload)) + bytes([END])


class FrameDecoder:
    """Turns a byte stream into payloads: feed it whatever the port gives, collect the complete, valid frames.

    Bytes that cannot start a frame are skipped (counted in ``garbage_bytes``); a frame whose CRC or end byte
    is wrong is dropped (``bad_frames``) and the search resumes one byte after its start, so a corrupted frame
    or a spurious start byte never hides the good frames behind it.  A spurious start byte whose "length" runs
    past the data received so far would make the decoder wait; when a complete valid frame already follows it
    in the buffer, the spurious start is skipped at once (frames never overlap; a genuine frame still arriving
    is lost that way only if its payload itself holds a complete valid frame, CRC and end byte included).
    """

    def __init__(self, max_payload: int = 4096) -> None:
        self.max_payload = max_payload
        self._buffer = bytearray()
        self.garbage_bytes = 0
        self.bad_frames = 0
        self.frames = 0

    def _frame_at(self, i: int) -> tuple[str, int]:
        """What starts at ``i``: ("frame", total length), ("bad", 0), ("partial", 0) or ("none", 0)."""
        buf = self._buffer
        start = buf[i]
        if start not in (SHORT_START, LONG_START):
            return "none", 0
        header = 2 if start == SHORT_START else 3
        if len(buf) - i < header:
            return "partial", 0
        n = buf[i + 1] if start == SHORT_START else (buf[i + 1] << 8) | buf[i + 2]
        if n == 0 or n > self.max_payload:
            return "none", 0
        total = header + n + 3
        if len(buf) - i < total:
            return "partial", 0
        payload = buf[i + header : i + header + n]
        crc = (buf[i + header + n] << 8) | buf[i + header + n + 1]
        if buf[i + total - 1] != END or crc != crc16(bytes(payload)):
            return "bad", 0
        return "frame", total

    def feed(self, data: bytes) -> list[bytes]:
        """The payloads completed by ``data`` (in order)."""
        self._buffer += data
        out: list[bytes] = []
        buf = self._buffer
        i = 0
        while i < len(buf):
            kind, total = self._frame_at(i)
            if kind == "frame":
                header = 2 if buf[i] == SHORT_START else 3
                out.append(bytes(buf[i + header : i + total - 3]))
                self.frames += 1
                i += total
            elif kind == "none":
                self.garbage_bytes += 1
                i += 1
            elif kind == "bad":
                self.bad_frames += 1
                i += 1  # resynchronize from the next byte
            else:  # partial: wait for more data, unless a complete frame already follows
                later = next((j for j in range(i + 1, len(buf)) if self._frame_at(j)[0] == "frame"), None)
                if later is None:
                    break
                self.garbage_bytes += later - i
                i = later
        del buf[:i]
        return out


def set_rpm(erpm: int) -> bytes:
    """The COMM_SET_RPM payload for ``erpm`` electrical RPM (int32)."""
    return struct.pack(">Bi", COMM_SET_RPM, int(erpm))


def set_servo_pos(position: float) -> bytes:
    """The COMM_SET_SERVO_POS payload for a servo ``position`` in [0, 1] (sent as int16 of position x 1000)."""
    if not 0.0 <= position <= 1.0:
        raise VescProtocolError(f"servo position must be within [0, 1], got {position!r}")
    return struct.pack(">Bh", COMM_SET_SERVO_POS, int(round(position * 1000.0)))


def get_values() -> bytes:
    """The COMM_GET_VALUES request payload."""
    return bytes([COMM_GET_VALUES])


@dataclass(frozen=True)
class VescValues:
    """Telemetry of COMM_GET_VALUES (firmware 5 and 6): temperatures degC, currents A, duty 0..1, ``rpm``
    electrical RPM, voltage V, charge Ah, energy Wh, tachometer counts, PID position deg, voltages V;
    ``status`` only from firmware 6 (None before)."""

    temp_fet: float
    temp_motor: float
    avg_motor_current: float
    avg_input_current: float
    avg_id: float
    avg_iq: float
    duty_now: float
    rpm: float
    v_in: float
    amp_hours: float
    amp_hours_charged: float
    watt_hours: float
    watt_hours_charged: float
    tachometer: int
    tachometer_abs: int
    fault_code: int
    pid_pos_now: float
    controller_id: int
    temp_mos1: float
    temp_mos2: float
    temp_mos3: float
    avg_vd: float
    avg_vq: float
    status: int | None = None


# (struct code, scale) per field of VescValues, in the firmware's order (commands.c, COMM_GET_VALUES).
_VALUES_LAYOUT = (
    ("h", 1e1), ("h", 1e1), ("i", 1e2), ("i", 1e2), ("i", 1e2), ("i", 1e2), ("h", 1e3), ("i", 1e0), ("h", 1e1),
    ("i", 1e4), ("i", 1e4), ("i", 1e4), ("i", 1e4), ("i", None), ("i", None), ("B", None), ("i", 1e6),
    ("B", None), ("h", 1e1), ("h", 1e1), ("h", 1e1), ("i", 1e3), ("i", 1e3),
)  # fmt: skip
_VALUES_STRUCT = struct.Struct(">" + "".join(code for code, _ in _VALUES_LAYOUT))


def encode_values(values: VescValues) -> bytes:
    """The COMM_GET_VALUES reply payload carrying ``values`` (what a VESC sends; the fake VESC's encoder)."""
    names = [f.name for f in fields(VescValues)][: len(_VALUES_LAYOUT)]
    raw = [
        int(round(getattr(values, name) * scale)) if scale is not None else int(getattr(values, name))
        for name, (_, scale) in zip(names, _VALUES_LAYOUT, strict=True)
    ]
    tail = b"" if values.status is None else bytes([values.status])
    return bytes([COMM_GET_VALUES]) + _VALUES_STRUCT.pack(*raw) + tail


def decode_values(payload: bytes) -> VescValues:
    """Decode a COMM_GET_VALUES reply (firmware 5: 73 bytes with the id; firmware 6 adds a status byte)."""
    if not payload or payload[0] != COMM_GET_VALUES:
        raise VescProtocolError(f"not a COMM_GET_VALUES reply (command id {payload[0] if payload else None})")
    body = payload[1:]
    if len(body) < _VALUES_STRUCT.size:
        raise VescProtocolError(
            f"COMM_GET_VALUES reply of {len(payload)} bytes is too short for firmware >= 5 "
            f"(needs {_VALUES_STRUCT.size + 1}); older firmware is not supported"
        )
    raw = _VALUES_STRUCT.unpack_from(body)
    values = [r / scale if scale is not None else int(r) for r, (_, scale) in zip(raw, _VALUES_LAYOUT, strict=True)]
    status = body[_VALUES_STRUCT.size] if len(body) > _VALUES_STRUCT.size else None
    names = [f.name for f in fields(VescValues)][: len(_VALUES_LAYOUT)]
    return VescValues(**dict(zip(names, values, strict=True)), status=status)
