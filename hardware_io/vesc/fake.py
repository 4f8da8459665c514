"""A fake VESC on a pseudo-terminal: it decodes the real byte stream and exposes the commanded speed and
steering (through the inverse of the calibration), and answers COMM_GET_VALUES with its ERPM.

The onboard loop opens :attr:`FakeVesc.port` (the terminal's slave side, or ``link_path``: a symlink to it)
exactly as it would open ``/dev/ttyACM0``.  :meth:`unplug` closes the terminal (the device "disappears": the
link's reads and writes fail) and :meth:`replug` opens a new one (re-pointing ``link_path``, as udev does for a
re-enumerated USB device); ``inject`` writes raw bytes towards the link (garbage, corrupted frames) for fault
tests.
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import tty

from hardware_io.vesc.calibration import VescCalibration
from hardware_io.vesc.protocol import (
    COMM_GET_VALUES,
    COMM_SET_RPM,
    COMM_SET_SERVO_POS,
    FrameDecoder,
    VescValues,
    encode_frame,
    encode_values,
)


class FakeVesc:
    """See the module docstring; ``command`` is the latest (v m/s, steer rad) the link sent."""

    def __init__(self, calibration: VescCalibration | None = None, link_path: str | None = None) -> None:
        self.calibration = calibration or VescCalibration()
        # A stable name for the current terminal (as udev's /dev/serial/by-id links are): replugging changes the
        # terminal, not this path.
        self.link_path = link_path
        self.erpm = 0
        self.servo = self.calibration.neutral_servo
        self.frames = 0
        self.decoder = FrameDecoder()
        self._lock = threading.Lock()
        self._master: int | None = None
        self._slave: int | None = None
        self.port = ""
        self._running = False
        self._thread: threading.Thread | None = None
        self.replug()

    @property
    def command(self) -> tuple[float, float]:
        with self._lock:
            return self.calibration.speed(self.erpm), self.calibration.steering(self.servo)

    def replug(self) -> None:
        """(Re)create the terminal and start serving it."""
        self.unplug()
        master, slave = os.openpty()
        tty.setraw(slave)
        self._master, self._slave = master, slave
        self.port = os.ttyname(slave)
        if self.link_path is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.link_path)
            os.symlink(self.port, self.link_path)
            self.port = self.link_path
        self.decoder = FrameDecoder()
        self._running = True
        self._thread = threading.Thread(target=self._serve, name="fake-vesc", daemon=True)
        self._thread.start()

    def unplug(self) -> None:
        """Close the terminal: the link's port is gone."""
        self._running = False
        if self._thread is not None:
            self._thread.join(1.0)
            self._thread = None
        for fd in (self._master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = None

    def inject(self, data: bytes) -> None:
        """Raw bytes to the link (as if from the VESC)."""
        if self._master is not None:
            os.write(self._master, data)

    def _serve(self) -> None:
        master = self._master
        while self._running and master is not None:
            try:
                ready, _, _ = select.select([master], [], [], 0.02)
                if not ready:
                    continue
                data = os.read(master, 4096)
            except OSError:
                return
            for payload in self.decoder.feed(data):
                self._handle(payload, master)

    def _handle(self, payload: bytes, master: int) -> None:
        command = payload[0]
        with self._lock:
            self.frames += 1
            if command == COMM_SET_RPM and len(payload) == 5:
                self.erpm = int.from_bytes(payload[1:5], "big", signed=True)
            elif command == COMM_SET_SERVO_POS and len(payload) == 3:
                self.servo = int.from_bytes(payload[1:3], "big", signed=True) / 1000.0
            elif command == COMM_GET_VALUES:
                reply = encode_values(_telemetry(self.erpm))
                with contextlib.suppress(OSError):  # the terminal was just closed: nobody to answer
                    os.write(master, encode_frame(reply))


def _telemetry(erpm: int) -> VescValues:
    return VescValues(
        temp_fet=30.0, temp_motor=30.0, avg_motor_current=0.0, avg_input_current=0.0, avg_id=0.0, avg_iq=0.0,
        duty_now=0.0, rpm=float(erpm), v_in=12.0, amp_hours=0.0, amp_hours_charged=0.0, watt_hours=0.0,
        watt_hours_charged=0.0, tachometer=0, tachometer_abs=0, fault_code=0, pid_pos_now=0.0, controller_id=0,
        temp_mos1=30.0, temp_mos2=30.0, temp_mos3=30.0, avg_vd=0.0, avg_vq=0.0, status=0,
    )  # fmt: skip
