"""SE(2) poses in the world frame.

Conventions (docs/conventions.md): metres and radians; yaw is counter-clockwise from +x,
wrapped to the half-open interval (-pi, pi].  A robot's pose is its rear-axle
centre.  The array helpers work on ``(..., 3)`` arrays ``[x, y, yaw]`` and
broadcast, so planners and controllers can transform many poses at once.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

TWO_PI = 2.0 * math.pi


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles (rad) to (-pi, pi]; works elementwise on arrays.

    ``pi`` maps to ``pi`` and ``-pi`` maps to ``pi``.
    """
    a = np.asarray(angle, dtype=float)
    # Angles already in range are returned bit for bit (the formula would round them).
    return np.where((a > -math.pi) & (a <= math.pi), a, math.pi - np.mod(math.pi - a, TWO_PI))


def wrap_scalar(angle: float) -> float:
    """Scalar :func:`wrap_angle` without numpy overhead."""
    if -math.pi < angle <= math.pi:
        return angle
    wrapped = math.pi - math.fmod(math.pi - angle, TWO_PI)
    if wrapped > math.pi:  # fmod keeps the sign of its argument
        wrapped -= TWO_PI
    elif wrapped <= -math.pi:
        wrapped += TWO_PI
    return wrapped


def compose(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Compose poses ``a ⊕ b``: ``b`` expressed in frame ``a`` mapped to the world.

    Both are ``(..., 3)`` arrays and broadcast against each other.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return np.stack([x, y, wrap_angle(a[..., 2] + b[..., 2])], axis=-1)


def inverse(a: ArrayLike) -> NDArray[np.float64]:
    """Inverse pose, so that ``compose(a, inverse(a))`` is the identity."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = -c * a[..., 0] - s * a[..., 1]
    y = s * a[..., 0] - c * a[..., 1]
    return np.stack([x, y, wrap_angle(-a[..., 2])], axis=-1)


@dataclass(frozen=True, slots=True)
class Pose:
    """A planar pose: position (m) and CCW yaw (rad), yaw wrapped to (-pi, pi]."""

    x: float
    y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", float(self.x))
        object.__setattr__(self, "y", float(self.y))
        object.__setattr__(self, "yaw", wrap_scalar(float(self.yaw)))

    @classmethod
    def from_array(cls, values: ArrayLike) -> Pose:
        x, y, yaw = np.asarray(values, dtype=float).reshape(3)
        return cls(float(x), float(y), float(yaw))

    def as_array(self) -> NDArray[np.float64]:
        return np.array([self.x, self.y, self.yaw])

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.yaw)

    def __iter__(self) -> Iterator[float]:
        return iter((self.x, self.y, self.yaw))

    @property
    def position(self) -> tuple[float, float]:
        return (self.x, self.y)

    def compose(self, other: Pose) -> Pose:
        """``self ⊕ other``: ``other`` given in this pose's frame, returned in the world."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            self.yaw + other.yaw,
        )

    def inverse(self) -> Pose:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose(-c * self.x - s * self.y, s * self.x - c * self.y, -self.yaw)

    def forward(self, distance: float) -> Pose:
        """The pose ``distance`` metres ahead along the heading (negative: behind)."""
        return Pose(
            self.x + distance * math.cos(self.yaw),
            self.y + distance * math.sin(self.yaw),
            self.yaw,
        )
