"""Blocks pushed by bumpers, quasistatically: the kinematic plant's block model.

A block is a cube of side ``s`` (its own: blocks of one simulation may differ in size) lying on the floor at a
pose ``(x, y, yaw)`` (world frame, m, rad; its centre).
It is at rest until a bumper touches it.  Each control period, after the cars have moved:

1. **Contact begins** when a free block's rear extent reaches the bumper plane (car frame ``x = front``) of a car
   driving forward, with its centre ahead of that plane and within the bumper's lateral reach
   (``|y| < width/2 + s/2``); a block released this period is not picked up again in the same period.  The block
   is then laid flush on the bumper (its yaw rounded to the car's heading modulo 90 degrees -- a cube is four-fold
   symmetric -- and pushed out of the bumper), keeping its lateral offset ``e`` along the bumper.  This
   replaces the short impact in which a real cube hit at an angle turns flush; the planner's approaches arrive
   within a few degrees of flush.
2. **While in contact** the block moves by the quasistatic sliding model of
   :func:`pushing_mechanics.sliding.quasistatic_contact` for the simulator's own friction ``mu`` and pressure
   distribution: the bumper's twist at the block (:func:`~pushing_mechanics.sliding.car_pusher_twist`, from
   the car's applied speed and steering) gives the contact mode -- ``stick`` (the block moves with the car),
   ``slide+/-`` (the bumper slides along the face: ``e`` changes by the slip velocity), a ``pivot`` mode (the
   block turns relative to the bumper: its relative yaw ``tilt`` grows), or ``separate`` (the car backs away or
   turns off: the block stays).  The contact segment is the part of the face the bumper covers.  The block's
   pose is integrated in the car's frame (relative motion over one period, then placed on the car's new pose).
   A line contact (stick or slide) presses the face flat again (``tilt`` back to 0).
3. **Contact is lost** -- a ``lost`` event is recorded and the block comes to rest just clear of the bumper's
   end it left by -- when the block slides off the bumper (``|e| > width/2 + s/2``) or turns by more than
   ``tilt_loss`` relative to it (the model's pivot modes: the contact has shrunk to one end of the bumper).

Frames and units: world frame, metres, seconds, radians, CCW yaw.  Block-frame twists follow
:mod:`pushing_mechanics.sliding` (+x along the bumper's normal into the block, +y along the bumper to the left).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushing_mechanics.geometry import pressure_c
from pushing_mechanics.sliding import car_pusher_twist, quasistatic_contact
from pushr.models.car import CarParams
from pushr.models.pose import wrap_angle

FREE = -1  # contact index of a block no bumper touches


@dataclass(frozen=True)
class BlockPhysics:
    """The simulator's block model: bumper-block friction ``mu`` (default 0.25: the ellipsoid model's 1.64 m
    minimum radius, about the paper's 1.6 m), the block's pressure distribution on the floor (``pressure``, a
    name of :data:`pushing_mechanics.geometry.PRESSURE_DISTRIBUTIONS` or the moment arm c in m), and the relative
    rotation (rad) beyond which a pivoting block is lost.  Independent of the planner's mu, so model mismatch
    can be studied."""

    mu: float = 0.25
    pressure: str | float = "uniform-square"
    tilt_loss: float = 0.35

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mu) and self.mu > 0.0):
            raise ValueError(f"mu must be > 0, got {self.mu!r}")
        if not (math.isfinite(self.tilt_loss) and self.tilt_loss > 0.0):
            raise ValueError(f"tilt_loss must be > 0 rad, got {self.tilt_loss!r}")


@dataclass(frozen=True)
class BlockEvent:
    """Something that happened to a block: ``kind`` is ``contact`` (a bumper picked it up), ``release`` (the car
    moved away), or ``lost`` (it slid off the bumper or turned away: ``detail`` says which)."""

    t: float
    kind: str
    block: int
    robot: int
    detail: str = ""


@dataclass
class QuasistaticBlocks:
    """The blocks of one simulation: poses ``(m, 3)``, their sides ``size`` (m: one for all, or ``(m,)`` one per
    block), which robot pushes each (``contact``, -1 = free), the offset along the bumper ``e`` (m) and the
    relative yaw ``tilt`` (rad) of pushed blocks, and the events."""

    poses: NDArray[np.float64]
    size: float | NDArray[np.float64]
    car: CarParams
    physics: BlockPhysics = field(default_factory=BlockPhysics)
    contact: NDArray[np.int64] = field(init=False)
    offset: NDArray[np.float64] = field(init=False)
    tilt: NDArray[np.float64] = field(init=False)
    events: list[BlockEvent] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.poses = np.array(self.poses, dtype=float).reshape(-1, 3)
        m = len(self.poses)
        self.contact = np.full(m, FREE, dtype=np.int64)
        self.offset = np.zeros(m)
        self.tilt = np.zeros(m)
        self.sizes = np.broadcast_to(np.asarray(self.size, dtype=float), (m,)).copy()  # (m,) m
        self._a = 0.5 * self.sizes  # (m,) half sides
        self._c = np.array([pressure_c(self.physics.pressure, float(s)) for s in self.sizes])
        self._reach = 0.5 * self.car.width + self._a  # (m,): |e| beyond this, off the bumper
        self._touch_range2 = (self.car.front + self._a * math.sqrt(2.0) + 1e-6) ** 2 + self._reach**2
        self.modes: list[str] = ["free"] * m  # the last contact mode of each block (for logs)

    def flush_offset(self, j: int) -> float:
        """D: rear axle to the centre of block ``j`` flush on the bumper (m): the car's front + half its side."""
        return self.car.front + float(self._a[j])

    def _place(self, j: int, car_pose: NDArray[np.float64], e: float, tilt: float) -> NDArray[np.float64]:
        c, s = math.cos(car_pose[2]), math.sin(car_pose[2])
        d = self.flush_offset(j)
        return np.array([car_pose[0] + c * d - s * e, car_pose[1] + s * d + c * e, wrap_angle(car_pose[2] + tilt)])

    def update(self, t: float, car_poses: NDArray[np.float64], applied: NDArray[np.float64], dt: float) -> None:
        """Advance the blocks over one period in which the cars moved to ``car_poses`` ``(n, 3)`` under the
        ``applied`` controls ``(n, 2)`` (v m/s, steer rad) for ``dt`` s."""
        was_free = self.contact == FREE
        for j in np.flatnonzero(~was_free):
            self._push(t, int(j), car_poses, applied, dt)
        driving = applied[:, 0] > 0.0  # only a bumper moving forward can start a contact
        if driving.any() and was_free.any():
            # Only blocks within touching range of a driving car can start a contact (a cheap exact prefilter:
            # touching needs front < x < front + a sqrt(2) and |y| < reach in the car's frame).
            free = np.flatnonzero(was_free)
            gap = self.poses[free, None, :2] - car_poses[None, driving, :2]
            near = ((gap * gap).sum(axis=-1) <= self._touch_range2[free, None]).any(axis=1)
            for j in free[near]:
                self._touch(t, int(j), car_poses, driving)

    def _push(self, t: float, j: int, car_poses: NDArray[np.float64], applied: NDArray[np.float64], dt: float) -> None:
        i = int(self.contact[j])
        v, steer = float(applied[i, 0]), float(applied[i, 1])
        e, a = float(self.offset[j]), float(self._a[j])
        twist = car_pusher_twist(v, steer, self.car.wheelbase, self.flush_offset(j), e)
        lo = max(-a, -0.5 * self.car.width - e)
        hi = min(a, 0.5 * self.car.width - e)
        result = quasistatic_contact(twist, self.physics.mu, a, float(self._c[j]), lo, hi)
        self.modes[j] = result.mode
        if result.mode == "separate":
            self.contact[j] = FREE
            self.events.append(BlockEvent(t, "release", j, i))
            return
        e += result.slip_velocity * dt
        if result.mode.startswith("pivot"):
            self.tilt[j] += result.relative_rotation_rate * dt
        else:
            self.tilt[j] = 0.0
        self.offset[j] = e
        self.poses[j] = self._place(j, car_poses[i], e, float(self.tilt[j]))
        if abs(e) > self._reach[j]:
            self._lose(t, j, i, car_poses[i], f"slid off the bumper (offset {e:+.3f} m)", math.copysign(1.0, e))
        elif abs(self.tilt[j]) > self.physics.tilt_loss:
            side = 1.0 if result.mode.startswith("pivot1") else -1.0  # pivot1: about the +y end of the contact
            self._lose(t, j, i, car_poses[i], f"turned {self.tilt[j]:+.2f} rad against the bumper", side)

    def _lose(self, t: float, j: int, i: int, car_pose: NDArray[np.float64], why: str, side: float) -> None:
        """Block ``j`` leaves robot ``i``'s bumper over the end on ``side`` (+1 left): it is put just clear of the
        bumper's end (a cube turning about that end falls off there) and comes to rest."""
        clear = self._reach[j] + self._a[j] * (math.sqrt(2.0) - 1.0) + 1e-3  # clear of the bumper even when turned
        if abs(self.offset[j]) < clear:
            self.poses[j] = self._place(j, car_pose, side * clear, float(self.tilt[j]))
        self.contact[j] = FREE
        self.modes[j] = "lost"
        self.events.append(BlockEvent(t, "lost", j, i, why))

    def move(self, t: float, j: int, pose: NDArray[np.float64], detail: str) -> None:
        """Block ``j`` put at ``pose`` ``(3,)`` by a disturbance at ``t`` s; the bumper pushing it, if any, loses
        it (a ``lost`` event with ``detail``).  It may be picked up again from the next period on."""
        self.poses[j] = np.asarray(pose, dtype=float).reshape(3)
        i = int(self.contact[j])
        if i != FREE:
            self.contact[j] = FREE
            self.offset[j] = 0.0
            self.tilt[j] = 0.0
            self.modes[j] = "lost"
            self.events.append(BlockEvent(t, "lost", j, i, detail))

    def _touch(self, t: float, j: int, car_poses: NDArray[np.float64], driving: NDArray[np.bool_]) -> None:
        """Start a contact if a forward-driving car's bumper has reached free block ``j`` (the nearest wins)."""
        bx, by, byaw = self.poses[j]
        rel = np.array([bx, by]) - car_poses[:, :2]
        c, s = np.cos(car_poses[:, 2]), np.sin(car_poses[:, 2])
        x = c * rel[:, 0] + s * rel[:, 1]  # block centre in each car's frame
        y = -s * rel[:, 0] + c * rel[:, 1]
        delta = wrap_angle(byaw - car_poses[:, 2])
        square = (delta + math.pi / 4) % (math.pi / 2) - math.pi / 4  # relative yaw modulo 90 degrees
        extent = self._a[j] * (np.abs(np.cos(square)) + np.abs(np.sin(square)))  # half-extent along car x
        front = self.car.front
        touching = driving & (x > front) & (x - extent < front + 1e-9) & (np.abs(y) < self._reach[j])
        if not touching.any():
            return
        i = int(np.flatnonzero(touching)[np.argmin(x[touching])])
        self.contact[j] = i
        self.offset[j] = float(y[i])
        self.tilt[j] = 0.0
        self.modes[j] = "contact"
        self.poses[j] = self._place(j, car_poses[i], float(y[i]), 0.0)
        self.events.append(BlockEvent(t, "contact", j, i))


def bumper_offsets(
    car_poses: NDArray[np.float64], block_poses: NDArray[np.float64], contact: NDArray[np.int64]
) -> NDArray[np.float64]:
    """Per robot ``(n,)``: the lateral offset (m, positive left, car frame) of the block its bumper pushes, NaN
    for a robot pushing none; ``contact`` ``(m,)`` the pushing robot of each block (-1: free)."""
    out = np.full(len(car_poses), np.nan)
    pushed = np.flatnonzero(contact >= 0)
    pushers = contact[pushed]
    out[pushers] = lateral_offsets(car_poses[pushers], block_poses[pushed])
    return out


def lateral_offsets(car_poses: NDArray[np.float64], block_poses: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(k,)``: each block's lateral offset (m, positive left) in the frame of the car paired with it, both
    ``(k, 3)`` (only the blocks' x, y are used)."""
    dx, dy = block_poses[:, 0] - car_poses[:, 0], block_poses[:, 1] - car_poses[:, 1]
    return -np.sin(car_poses[:, 2]) * dx + np.cos(car_poses[:, 2]) * dy


def initial_block_poses(starts: ArrayLike, headings: ArrayLike) -> NDArray[np.float64]:
    """Block poses ``(m, 3)`` at their starts ``(m, 2)``, each turned to its push heading (a face towards the
    bumper that will push it, as the planner assumes)."""
    xy = np.asarray(starts, dtype=float).reshape(-1, 2)
    yaw = np.asarray(headings, dtype=float).reshape(-1)
    return np.column_stack([xy, wrap_angle(yaw)])
