"""The lab bag's conventions: its topics, their message types, and the conversions to and from motion capture.

Topics (docs/lab.md, "Recording a session as a ROS bag"):

- ``/vrpn_client_node/<body>/pose`` (``geometry_msgs/msg/PoseStamped``): each rigid body's pose as the motion
  capture gave it (m; orientation a unit quaternion), ``header.stamp`` the capture time, ``header.frame_id``
  ``world`` for a z-up capture system (the fake lab's; a planar pose (x, y, yaw) is the quaternion
  (cos(yaw/2), 0, 0, sin(yaw/2))) or ``mocap_y_up`` for a y-up one.  The names ``vrpn_client_ros`` publishes,
  which MuSHR labs record; :data:`POSE_TOPIC` is the pattern, ``{body}`` the rigid body's name;
- ``/<robot>/ackermann_cmd`` (``ackermann_msgs/msg/AckermannDriveStamped``, registered here from its message
  definition: it is not in rosbags' stores): what the robot's onboard loop sent its VESC (``speed`` m/s,
  ``steering_angle`` rad, after the car's limits), as the robot reported it;
- ``/pushr/plan`` (``std_msgs/msg/String``): each plan document the coordinator sent (``pushr-plan/1`` JSON,
  :mod:`pushr.planning.plan`: the trial's plan, then each repair's);
- ``/pushr/trial`` (``std_msgs/msg/String``): JSON records ``{"kind": "session", ...}`` (scenario, system,
  robots, seed, ...), ``{"kind": "start", "trial", "start_at"}`` (the common start, s on the bag's clock) and
  ``{"kind": "outcome", "row"}`` (the trial's row, as stored);
- ``/rosout`` (``rcl_interfaces/msg/Log``): events in words: the plan sent, the start, repairs, robots' state
  changes, the abort.

Time: every stamp and log time is the coordinator's wall clock (ns since the Unix epoch).
"""

from __future__ import annotations

import re
from functools import cache
from typing import Any

from hardware_io.mocap.sources import RigidBody
from pushr.util.errors import FieldError

POSE_TOPIC = "/vrpn_client_node/{body}/pose"
COMMAND_TOPIC = "/{robot}/ackermann_cmd"
PLAN_TOPIC = "/pushr/plan"
TRIAL_TOPIC = "/pushr/trial"
LOG_TOPIC = "/rosout"
BAG_FORMAT = "pushr-lab-bag/1"  # the ``format`` of the session record

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
STRING = "std_msgs/msg/String"
LOG = "rcl_interfaces/msg/Log"
ACKERMANN_STAMPED = "ackermann_msgs/msg/AckermannDriveStamped"

# ackermann_msgs' definitions (ROS 1 and ROS 2 alike), registered in the typestore: rosbags ships no such type
_ACKERMANN_DRIVE = """\
float32 steering_angle
float32 steering_angle_velocity
float32 speed
float32 acceleration
float32 jerk
"""
_ACKERMANN_DRIVE_STAMPED = """\
std_msgs/Header header
ackermann_msgs/AckermannDrive drive
"""

LOG_INFO, LOG_WARN = 20, 30  # rcl_interfaces/msg/Log levels


@cache
def typestore() -> Any:
    """ROS 2 Humble's message types (the same definitions as Jazzy's for those used here), with
    ``ackermann_msgs/msg/AckermannDrive`` and ``AckermannDriveStamped`` registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = get_types_from_msg(_ACKERMANN_DRIVE, "ackermann_msgs/msg/AckermannDrive")
    types.update(get_types_from_msg(_ACKERMANN_DRIVE_STAMPED, ACKERMANN_STAMPED))
    store.register(types)
    return store


def topic_pattern(pattern: str, field: str = "--replay-topics") -> re.Pattern[str]:
    """The regular expression of a topic pattern with one ``{body}`` (the rigid body's name: one topic level)."""
    if pattern.count("{body}") != 1:
        raise FieldError(field, f"expected a topic pattern with one {{body}}, e.g. {POSE_TOPIC}, got {pattern!r}")
    before, after = pattern.split("{body}")
    return re.compile(re.escape(before) + r"(?P<body>[^/]+)" + re.escape(after))


def stamp_ns(seconds: float) -> int:
    """Seconds (float) as integer nanoseconds."""
    return round(seconds * 1e9)


def header(stamp: int, frame_id: str) -> Any:
    """A ``std_msgs/msg/Header`` at ``stamp`` (ns)."""
    store = typestore()
    time = store.types["builtin_interfaces/msg/Time"](sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
    return store.types["std_msgs/msg/Header"](stamp=time, frame_id=frame_id)


def header_ns(message: Any) -> int:
    """A message's ``header.stamp`` in ns."""
    return int(message.header.stamp.sec) * 1_000_000_000 + int(message.header.stamp.nanosec)


def pose_message(body: RigidBody, stamp: int, frame_id: str) -> Any:
    """A rigid body as a ``geometry_msgs/msg/PoseStamped`` at ``stamp`` (ns)."""
    types = typestore().types
    (x, y, z), (qw, qx, qy, qz) = body.position, body.quaternion
    pose = types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=x, y=y, z=z),
        orientation=types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
    )
    return types[POSE_STAMPED](header=header(stamp, frame_id), pose=pose)


def rigid_body(name: str, message: Any) -> RigidBody:
    """A ``PoseStamped`` (ROS 1 or ROS 2) as the rigid body ``name``."""
    p, q = message.pose.position, message.pose.orientation
    return RigidBody(name, (float(p.x), float(p.y), float(p.z)), (float(q.w), float(q.x), float(q.y), float(q.z)))


def command_message(robot: str, stamp: int, speed: float, steering: float) -> Any:
    """A VESC command (m/s, rad) as an ``ackermann_msgs/msg/AckermannDriveStamped``."""
    types = typestore().types
    drive = types["ackermann_msgs/msg/AckermannDrive"](
        steering_angle=steering, steering_angle_velocity=0.0, speed=speed, acceleration=0.0, jerk=0.0
    )
    return types[ACKERMANN_STAMPED](header=header(stamp, robot), drive=drive)


def string_message(text: str) -> Any:
    return typestore().types[STRING](data=text)


def log_message(stamp: int, name: str, text: str, level: int = LOG_INFO) -> Any:
    """An event as an ``rcl_interfaces/msg/Log`` (``name``: who it is about: ``pushr.lab`` or a robot)."""
    store = typestore()
    time = store.types["builtin_interfaces/msg/Time"](sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
    return store.types[LOG](stamp=time, level=level, name=name, msg=text, file="", function="", line=0)
