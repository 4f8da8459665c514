"""A VESC on a serial port (pyserial): commands out, telemetry in, timeouts and reconnection.

:class:`VescLink` sends framed payloads and collects decoded replies (:class:`~.protocol.FrameDecoder`).  When
the port fails (the USB cable is pulled, the device disappears) the link closes it, reports the error in
``last_error`` and tries to reopen it every ``reconnect_s`` s on the next calls; sends while disconnected are
dropped and return False, so the caller (the onboard loop) can stop the car or carry on as the link comes back.

:class:`VescDriver` speaks in car units through a :class:`~.calibration.VescCalibration`: ``command(v, steer)``
sends COMM_SET_RPM and COMM_SET_SERVO_POS, ``stop()`` zero speed and neutral steering, ``request_values()``
asks for telemetry and ``values`` holds the newest reply.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

from hardware_io.vesc.calibration import VescCalibration
from hardware_io.vesc.protocol import (
    COMM_GET_VALUES,
    FrameDecoder,
    VescProtocolError,
    VescValues,
    decode_values,
    encode_frame,
    get_values,
    set_rpm,
    set_servo_pos,
)

BAUD = 115_200


class VescLink:
    """One serial port (see the module docstring); ``port`` is a device path (or a pseudo-terminal's)."""

    def __init__(self, port: str, baud: int = BAUD, timeout: float = 0.02, reconnect_s: float = 0.5) -> None:
        self.port, self.baud, self.timeout, self.reconnect_s = port, baud, timeout, reconnect_s
        self.decoder = FrameDecoder()
        self.last_error: str | None = None
        self.reconnects = 0
        self._serial: Any = None
        self._next_try = 0.0
        self._open()

    @property
    def connected(self) -> bool:
        return self._serial is not None

    def _open(self) -> bool:
        import serial  # pyserial: imported here so that the rest of the project does not need it

        try:
            self._serial = serial.Serial(self.port, self.baud, timeout=self.timeout, write_timeout=self.timeout)
        except (serial.SerialException, OSError, ValueError) as exc:
            self._serial = None
            self.last_error = f"cannot open {self.port}: {exc}"
            self._next_try = time.monotonic() + self.reconnect_s
            return False
        self.decoder = FrameDecoder()  # a fresh stream
        return True

    def _fail(self, exc: Exception) -> None:
        self.last_error = f"{self.port}: {exc}"
        with contextlib.suppress(Exception):  # the port is gone either way
            self._serial.close()
        self._serial = None
        self._next_try = time.monotonic() + self.reconnect_s

    def _ensure(self) -> bool:
        if self._serial is not None:
            return True
        if time.monotonic() < self._next_try:
            return False
        if self._open():
            self.reconnects += 1
            return True
        return False

    def send(self, payload: bytes) -> bool:
        """Send one framed payload; False when the port is down (the payload is dropped)."""
        if not self._ensure():
            return False
        try:
            self._serial.write(encode_frame(payload))
            return True
        except Exception as exc:  # noqa: BLE001 -- serial.SerialException, OSError, write timeouts
            self._fail(exc)
            return False

    def receive(self) -> list[bytes]:
        """The payloads that have arrived (reads what is waiting, without blocking longer than ``timeout``)."""
        if not self._ensure():
            return []
        try:
            waiting = self._serial.in_waiting
            data = self._serial.read(waiting or 1)
        except Exception as exc:  # noqa: BLE001
            self._fail(exc)
            return []
        return self.decoder.feed(data) if data else []

    def close(self) -> None:
        if self._serial is not None:
            try:
                self._serial.close()
            finally:
                self._serial = None


class VescDriver:
    """Car-unit commands and telemetry over a :class:`VescLink` (module docstring)."""

    def __init__(self, link: VescLink, calibration: VescCalibration | None = None) -> None:
        self.link = link
        self.calibration = calibration or VescCalibration()
        self.values: VescValues | None = None
        self.values_at: float | None = None
        self.bad_replies = 0

    def command(self, v: float, steer: float) -> bool:
        """Send speed ``v`` (m/s) and steering ``steer`` (rad), both through the calibration's clamps."""
        ok = self.link.send(set_rpm(self.calibration.erpm(v)))
        return self.link.send(set_servo_pos(self.calibration.servo(steer))) and ok

    def stop(self) -> bool:
        """Zero speed and neutral steering."""
        ok = self.link.send(set_rpm(self.calibration.erpm(0.0)))
        return self.link.send(set_servo_pos(self.calibration.neutral_servo)) and ok

    def request_values(self) -> bool:
        return self.link.send(get_values())

    def poll(self) -> VescValues | None:
        """Read what has arrived; the newest telemetry (also kept in ``values``)."""
        for payload in self.link.receive():
            if payload[:1] == bytes([COMM_GET_VALUES]):
                try:
                    self.values = decode_values(payload)
                    self.values_at = time.monotonic()
                except VescProtocolError:
                    self.bad_replies += 1
        return self.values
