"""MuSHR's VESC calibration: rear-axle speed <-> electrical RPM, steering angle <-> servo position, with clamps.

    erpm  = speed_to_erpm_gain * v + speed_to_erpm_offset,        clamped to [erpm_min, erpm_max]
    servo = steering_to_servo_gain * steer + steering_to_servo_offset, clamped to [servo_min, servo_max]

``v`` in m/s (rear axle, positive forward), ``steer`` in rad (front wheels, positive left).  Defaults: the
MuSHR nano's ``vesc.yaml`` (docs/lab.md, "Calibration"): gain -3500 ERPM per m/s (the motor is mounted
reversed), limits +-3250 ERPM; servo gain 0.8 per rad, offset 0.5 (straight), clipped to [0.15, 0.85].

File format (YAML, ``pushr-vesc-calibration/1``): the fields of :class:`VescCalibration`, all optional but
``format``; every mistake is one error naming the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

from pushr.util.errors import FieldError
from pushr.util.strict_yaml import check_keys, load_yaml_mapping_file, number

FORMAT = "pushr-vesc-calibration/1"


class CalibrationError(FieldError):
    """A calibration file or value that cannot be used (exit code 2)."""


@dataclass(frozen=True)
class VescCalibration:
    """One car's conversion between commands and VESC units (see the module docstring)."""

    speed_to_erpm_gain: float = -3500.0
    speed_to_erpm_offset: float = 0.0
    erpm_min: float = -3250.0
    erpm_max: float = 3250.0
    steering_to_servo_gain: float = 0.8
    steering_to_servo_offset: float = 0.5
    servo_min: float = 0.15
    servo_max: float = 0.85

    def __post_init__(self) -> None:
        for f in fields(self):
            if not math.isfinite(getattr(self, f.name)):
                raise CalibrationError(f.name, f"must be finite, got {getattr(self, f.name)!r}")
        if self.speed_to_erpm_gain == 0.0:
            raise CalibrationError("speed_to_erpm_gain", "must not be 0")
        if self.steering_to_servo_gain == 0.0:
            raise CalibrationError("steering_to_servo_gain", "must not be 0")
        if not self.erpm_min < self.erpm_max:
            raise CalibrationError("erpm_min", f"must be below erpm_max ({self.erpm_min:g} >= {self.erpm_max:g})")
        if not 0.0 <= self.servo_min < self.servo_max <= 1.0:
            raise CalibrationError("servo_min", "servo_min < servo_max must lie within [0, 1]")

    def erpm(self, v: float) -> int:
        """Electrical RPM for rear-axle speed ``v`` (m/s), clamped."""
        value = self.speed_to_erpm_gain * v + self.speed_to_erpm_offset
        return int(round(min(max(value, self.erpm_min), self.erpm_max)))

    def servo(self, steer: float) -> float:
        """Servo position (0..1) for front-wheel angle ``steer`` (rad), clamped."""
        value = self.steering_to_servo_gain * steer + self.steering_to_servo_offset
        return min(max(value, self.servo_min), self.servo_max)

    def speed(self, erpm: float) -> float:
        """Rear-axle speed (m/s) the VESC's ``erpm`` corresponds to (telemetry)."""
        return (erpm - self.speed_to_erpm_offset) / self.speed_to_erpm_gain

    def steering(self, servo: float) -> float:
        """Front-wheel angle (rad) of a servo position."""
        return (servo - self.steering_to_servo_offset) / self.steering_to_servo_gain

    @property
    def neutral_servo(self) -> float:
        """The servo position of straight wheels."""
        return self.servo(0.0)


def load_calibration(path: str | Path) -> VescCalibration:
    """Read a ``pushr-vesc-calibration/1`` YAML file."""
    data = load_yaml_mapping_file(path, "--calibration", CalibrationError)
    names = [f.name for f in fields(VescCalibration)]
    check_keys(data, "", ["format"], names, CalibrationError)
    if data["format"] != FORMAT:
        raise CalibrationError("format", f"expected {FORMAT!r}, got {data['format']!r}")
    values = {name: number(data[name], name, CalibrationError) for name in names if name in data}
    return VescCalibration(**values)
