"""From a motion-capture rigid body to the car's planar pose: frame conversion, marker offset, yaw offset.

Input: a rigid body's position (m) and orientation (unit quaternion w, x, y, z) in the capture system's frame,
which is y-up (OptiTrack's default) or z-up (Vicon, Qualisys).  A y-up frame is turned into the project's
z-up world frame by the rotation of +90 degrees about x: (x, y, z) -> (x, -z, y), as MuSHR's mocap bridge
did.  The car's pose is then its rear-axle centre: the body's origin moved by ``marker_offset`` (m, in the
car's frame: ahead, left) after turning its yaw by ``yaw_offset`` (rad), the angle between the rigid body's x
axis and the car's heading.

File format (YAML, ``pushr-mocap-calibration/1``)::

    format: pushr-mocap-calibration/1
    up_axis: y                 # y or z
    bodies:
      car1: {marker_offset: [-0.05, 0.0], yaw_offset: 0.0, rigid_body: car1}   # rigid_body: its name there
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushr.util.errors import FieldError
from pushr.util.strict_yaml import check_keys, identifier, load_yaml_mapping_file, mapping, number, text, vector

FORMAT = "pushr-mocap-calibration/1"
_Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


class MocapCalibrationError(FieldError):
    """A calibration file that cannot be used (exit code 2)."""


def rotation_matrix(quaternion: ArrayLike) -> NDArray[np.float64]:
    """The rotation matrix of a quaternion (w, x, y, z); normalized first."""
    w, x, y, z = np.asarray(quaternion, dtype=float) / np.linalg.norm(quaternion)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class BodyCalibration:
    """One robot's rigid body: its name in the capture system, the marker offset (m, car frame: ahead, left) of
    the rear axle from the body's origin, and the yaw offset (rad) of the car's heading from the body's x axis."""

    rigid_body: str
    marker_offset: tuple[float, float] = (0.0, 0.0)
    yaw_offset: float = 0.0


@dataclass(frozen=True)
class MocapCalibration:
    """The capture system's up axis and every robot's :class:`BodyCalibration` (by robot id)."""

    up_axis: str = "z"
    bodies: dict[str, BodyCalibration] | None = None

    def body(self, robot: str) -> BodyCalibration:
        """The robot's calibration (a body of the robot's name with no offsets when none is configured)."""
        return (self.bodies or {}).get(robot, BodyCalibration(robot))

    def planar_pose(self, robot: str, position: ArrayLike, quaternion: ArrayLike) -> tuple[float, float, float]:
        """The robot's rear-axle pose (x m, y m, yaw rad in (-pi, pi]) in the z-up world frame."""
        p = np.asarray(position, dtype=float).reshape(3)
        r = rotation_matrix(quaternion)
        if self.up_axis == "y":
            p = _Y_UP_TO_Z_UP @ p
            r = _Y_UP_TO_Z_UP @ r
        cal = self.body(robot)
        yaw = math.atan2(r[1, 0], r[0, 0]) + cal.yaw_offset
        ahead, left = cal.marker_offset
        x = p[0] + ahead * math.cos(yaw) - left * math.sin(yaw)
        y = p[1] + ahead * math.sin(yaw) + left * math.cos(yaw)
        return float(x), float(y), math.remainder(yaw, 2.0 * math.pi)


def load_mocap_calibration(path: str | Path) -> MocapCalibration:
    """Read a ``pushr-mocap-calibration/1`` file (module docstring)."""
    data = load_yaml_mapping_file(path, "--mocap-calibration", MocapCalibrationError)
    check_keys(data, "", ["format"], ["up_axis", "bodies"], MocapCalibrationError)
    if data["format"] != FORMAT:
        raise MocapCalibrationError("format", f"expected {FORMAT!r}, got {data['format']!r}")
    up = data.get("up_axis", "z")
    if up not in ("y", "z"):
        raise MocapCalibrationError("up_axis", f"expected y or z, got {up!r}")
    bodies: dict[str, BodyCalibration] = {}
    for robot, spec in mapping(data.get("bodies", {}), "bodies", MocapCalibrationError).items():
        where_robot = f"bodies.{robot}"
        rid = identifier(robot, where_robot, MocapCalibrationError)
        fields: Any = mapping(spec, where_robot, MocapCalibrationError)
        check_keys(fields, where_robot, [], ["rigid_body", "marker_offset", "yaw_offset"], MocapCalibrationError)
        offset = vector(fields.get("marker_offset", [0.0, 0.0]), f"{where_robot}.marker_offset", 2, "[ahead, left]",
                        MocapCalibrationError)  # fmt: skip
        bodies[rid] = BodyCalibration(
            rigid_body=text(fields.get("rigid_body", rid), f"{where_robot}.rigid_body", MocapCalibrationError),
            marker_offset=(offset[0], offset[1]),
            yaw_offset=number(fields.get("yaw_offset", 0.0), f"{where_robot}.yaw_offset", MocapCalibrationError),
        )
    return MocapCalibration(up, bodies)
