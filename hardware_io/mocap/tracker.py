"""The latest pose of each robot from motion-capture frames, with its age and a filtered velocity.

A pose is never reused silently: :meth:`PoseTracker.latest` raises :class:`PoseUnavailable` when a robot's
body has not been seen, or was last seen more than ``max_age`` s ago (the onboard loop then stops the car).
Velocity: finite differences of successive poses, smoothed by a first-order filter with time constant
``velocity_tau`` s (the gain per update is ``1 - exp(-dt / tau)``), in the world frame (m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hardware_io.mocap.calibration import MocapCalibration
from hardware_io.mocap.sources import MocapFrame
from pushr.util.errors import PushrError

DEFAULT_MAX_AGE = 0.1  # s: the onboard loop's staleness limit


class PoseUnavailable(PushrError):
    """A robot's pose is missing or too old; ``reason`` is ``missing`` or ``stale``."""

    def __init__(self, robot: str, reason: str, age: float | None = None) -> None:
        self.robot, self.reason, self.age = robot, reason, age
        detail = "never seen" if age is None else f"last seen {age * 1000:.0f} ms ago"
        super().__init__(f"{robot}: pose {reason} ({detail})")


@dataclass(frozen=True)
class TrackedPose:
    """A robot's rear-axle pose (x m, y m, yaw rad), velocity (vx, vy m/s, world frame), the capture time of the
    frame it came from (s, the source's clock) and its age when asked for (s)."""

    robot: str
    pose: tuple[float, float, float]
    velocity: tuple[float, float]
    stamp: float
    age: float

    @property
    def speed(self) -> float:
        """Signed speed along the heading (m/s; negative when reversing)."""
        return self.velocity[0] * math.cos(self.pose[2]) + self.velocity[1] * math.sin(self.pose[2])


class PoseTracker:
    """Keeps each robot's latest calibrated pose; see the module docstring."""

    def __init__(
        self,
        robots: list[str],
        calibration: MocapCalibration | None = None,
        max_age: float = DEFAULT_MAX_AGE,
        velocity_tau: float = 0.05,
    ) -> None:
        if not (max_age > 0.0 and velocity_tau > 0.0):
            raise ValueError("max_age and velocity_tau must be > 0")
        self.robots = list(robots)
        self.calibration = calibration or MocapCalibration()
        self.max_age = max_age
        self.velocity_tau = velocity_tau
        self._state: dict[str, tuple[tuple[float, float, float], tuple[float, float], float]] = {}

    def update(self, frame: MocapFrame) -> None:
        """Take in a frame; robots whose bodies it lacks keep their old pose (and age)."""
        for robot in self.robots:
            body = frame.bodies.get(self.calibration.body(robot).rigid_body)
            if body is None:
                continue
            pose = self.calibration.planar_pose(robot, body.position, body.quaternion)
            old = self._state.get(robot)
            velocity = (0.0, 0.0)
            if old is not None:
                (ox, oy, _), (ovx, ovy), ostamp = old
                dt = frame.stamp - ostamp
                if dt <= 0.0:
                    continue  # an old or repeated frame
                gain = 1.0 - math.exp(-dt / self.velocity_tau)
                velocity = (ovx + gain * ((pose[0] - ox) / dt - ovx), ovy + gain * ((pose[1] - oy) / dt - ovy))
            self._state[robot] = (pose, velocity, frame.stamp)

    def latest(self, robot: str, now: float) -> TrackedPose:
        """The robot's pose at time ``now`` (the source's clock); :class:`PoseUnavailable` if missing or stale."""
        state = self._state.get(robot)
        if state is None:
            raise PoseUnavailable(robot, "missing")
        pose, velocity, stamp = state
        age = now - stamp
        if age > self.max_age:
            raise PoseUnavailable(robot, "stale", age)
        return TrackedPose(robot, pose, velocity, stamp, age)
