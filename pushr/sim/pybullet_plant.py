"""The pybullet plant: the same cars as :class:`~pushr.sim.plant.KinematicPlant`, pushing physically simulated cubes.

Cars.  Each car is one dynamic box with the MuSHR footprint (``[-rear_overhang, front] x [-width/2, width/2]`` in
its rear-axle frame) whose front face is the flat bumper, *driven kinematically*: its motion (command delay,
actuation and measurement noise, saturation) is a :class:`KinematicPlant` without blocks, and at every physics
substep its base is reset to the exact rear-axle arc pose and given the chord velocity to the next one.  Why not
pybullet_data's ``racecar`` URDF: its wheels, tyre friction and steering PID add a vehicle model the planner and
the controllers do not share (the car would skid and lag differently from the model everything else assumes), its
footprint is not the MuSHR's and it has no flat bumper; and a constraint-driven body (``JOINT_FIXED`` moved by
``changeConstraint``) was measured in :mod:`pushing_mechanics.pybullet_validation` to add 1.5-2 mm of false slip.
With the car's motion fixed, the physics engine decides only what the study is about: what the blocks do.

Blocks. Cubes of side ``block_size`` (one for all, or one per block) and ``block_mass`` (0.6 kg), at rest at their
poses until a car touches them. Friction as validated in :mod:`pushing_mechanics.pybullet_validation`: pybullet
multiplies the two bodies' coefficients, so the car gets ``lateralFriction = mu`` (the simulator's bumper-block
friction, :class:`~pushr.sim.blocks.BlockPhysics`) and the cubes 1.0; the floor is a frictionless static box and
Coulomb floor friction (``floor_mu``, 0.3) is applied by hand at a 5 x 5 grid of support points (a uniform pressure
distribution), because pybullet's own floor friction pushes a turned cube sideways. The car's weight is cancelled
every substep and it never touches the floor: its box spans 10-90 % of the smallest block's height, so its bumper
meets every block's face, whatever their sizes. Physics runs at ``substep`` (about 1/240 s: an integer number of
substeps per control period).

Contact is read back from pybullet: a block is *picked up* (a ``contact`` event) when pybullet reports a contact
point on a car's bumper face (or the bumper has just reached it: the solver answers one substep late); it stays
on that bumper while it is within ``CONTACT_GAP`` of the face and within the bumper's reach; when it leaves, the
event is ``lost`` if it went past a bumper end or turned by more than ``BlockPhysics.tilt_loss`` against the
bumper, and ``release`` otherwise (the car backed or turned away, or stopped and the block slid on a little).

Optional: ``gui`` (pybullet's window, paced to real time) and ``video`` (an .mp4 rendered with pybullet's
TinyRenderer and encoded by ffmpeg, which must be installed, e.g. ``apt-get install ffmpeg``).
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushing_mechanics.pybullet_validation import (
    FLOOR_HALF_EXTENTS_M,
    GRAVITY_M_S2,
    apply_grid_friction,
    import_pybullet_quietly,
    set_contact_dynamics,
    support_points,
)
from pushr.models.kinematics import step
from pushr.models.pose import wrap_angle
from pushr.sim.blocks import FREE, BlockEvent, BlockPhysics
from pushr.sim.plant import CarSettings, KinematicPlant, Measurement
from pushr.util.atomic import atomic_path
from pushr.util.errors import FieldError

if TYPE_CHECKING:
    from typing_extensions import Unpack

p = import_pybullet_quietly()

DEFAULT_MU = 0.3  # bumper-block friction when none is given: see pushr.trial.run.SIM_DEFAULT_MU
CAR_MASS_KG = 1000.0  # heavy compared with a cube: the contact barely perturbs the car between pose resets
BODY_Z = (0.1, 0.9)  # the car box's vertical extent as fractions of the block size: never touches the floor
CONTACT_GAP = 0.005  # m: a block farther than this from the bumper face has left it
FACE_TOL = 0.002  # m: a contact point this close to the bumper plane is on the bumper
SUPPORT_GRID = 5
VIDEO_FPS = 10
VIDEO_SIZE = (640, 480)


class PybulletPlant:
    """Cars driven kinematically, blocks simulated by pybullet (see the module docstring).

    Arguments as :class:`~pushr.sim.plant.KinematicPlant` (the cars' as ``**cars``:
    :class:`~pushr.sim.plant.CarSettings`), plus ``floor_mu`` (block-floor friction), ``block_mass`` (kg),
    ``substep`` (s), ``gui``, ``video`` (an .mp4 path) and ``view`` (the arena ``[x_min, y_min, x_max, y_max]``
    the camera shows; default: around the starts and blocks).
    """

    def __init__(
        self,
        starts: ArrayLike,
        *,
        blocks: ArrayLike | None = None,
        block_size: float | ArrayLike = 0.1,
        block_physics: BlockPhysics | None = None,
        gui: bool = False,
        video: str | os.PathLike[str] | None = None,
        floor_mu: float = 0.3,
        block_mass: float = 0.6,
        substep: float = 1.0 / 240.0,
        view: ArrayLike | None = None,
        **cars: Unpack[CarSettings],
    ) -> None:
        self.physics = block_physics or BlockPhysics(mu=DEFAULT_MU)
        if self.physics.pressure != "uniform-square":
            raise FieldError("block_physics.pressure", "the pybullet plant models a uniform pressure only")
        self._ffmpeg = shutil.which("ffmpeg") if video is not None else None
        if video is not None:
            if self._ffmpeg is None:
                raise FieldError("video", "ffmpeg is not installed (apt-get install ffmpeg), so no video can be made")
            if Path(video).suffix.lower() != ".mp4":
                raise FieldError("video", f"{str(video)!r} must end in .mp4")
        self.cars = KinematicPlant(starts, **cars)  # the cars: the kinematic plant's, without its blocks
        self.car = self.cars.car
        self.dt = self.cars.dt
        self.t = 0.0
        self.n_sub = max(1, round(self.dt / substep))
        self.h = self.dt / self.n_sub
        self.floor_mu = float(floor_mu)
        self.block_mass = float(block_mass)
        poses0 = np.zeros((0, 3)) if blocks is None else np.asarray(blocks, dtype=float).reshape(-1, 3)
        m = len(poses0)
        self.sizes = np.broadcast_to(np.asarray(block_size, dtype=float), (m,)).copy()  # (m,) m, per block
        self._body_size = float(self.sizes.min()) if m else 0.1  # m: the car box's height scale (no blocks: any)
        self._block_poses = poses0.copy()
        self._contact = np.full(m, FREE, dtype=np.int64)
        self.events: list[BlockEvent] = []
        self._reach = 0.5 * self.car.width + 0.5 * self.sizes  # (m,): |y| beyond this, off the bumper
        self._centre = 0.5 * (self.car.front - self.car.rear_overhang)  # car box centre ahead of the rear axle
        self._z = 0.5 * (BODY_Z[0] + BODY_Z[1]) * self._body_size
        self._closed = False
        self._gui = gui
        self.cid = p.connect(p.GUI if gui else p.DIRECT)
        try:
            self._build(poses0, view)
            self._video = _VideoWriter(self, Path(video), self._ffmpeg) if video is not None else None
        except BaseException:
            p.disconnect(self.cid)
            raise
        self._wall0 = time.perf_counter()

    # ---- world ------------------------------------------------------------------------------------------
    def _build(self, blocks: NDArray[np.float64], view: ArrayLike | None) -> None:
        cid, s, car = self.cid, self._body_size, self.car
        p.setGravity(0.0, 0.0, -GRAVITY_M_S2, physicsClientId=cid)
        p.setTimeStep(self.h, physicsClientId=cid)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=cid)
        floor_shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=FLOOR_HALF_EXTENTS_M, physicsClientId=cid)
        floor_look = p.createVisualShape(
            p.GEOM_BOX, halfExtents=FLOOR_HALF_EXTENTS_M, rgbaColor=[0.92, 0.92, 0.9, 1], physicsClientId=cid
        )
        self.floor = p.createMultiBody(
            0.0, floor_shape, floor_look, basePosition=[0, 0, -FLOOR_HALF_EXTENTS_M[2]], physicsClientId=cid
        )
        set_contact_dynamics(self.floor, 0.0, cid)  # frictionless: Coulomb friction is applied by hand
        half = [0.5 * (car.front + car.rear_overhang), 0.5 * car.width, 0.5 * (BODY_Z[1] - BODY_Z[0]) * s]
        car_shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        car_look = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.2, 0.3, 0.6, 1], physicsClientId=cid)
        self.car_ids = []
        for pose in self.cars.true_poses:
            body = p.createMultiBody(
                CAR_MASS_KG, car_shape, car_look, basePosition=self._car_position(pose), physicsClientId=cid
            )
            p.setCollisionFilterPair(self.floor, body, -1, -1, 0, physicsClientId=cid)
            set_contact_dynamics(body, self.physics.mu, cid)  # car * cube = mu
            self.car_ids.append(body)
        for i, a in enumerate(self.car_ids):  # cars are driven; their overlaps are the collision checker's business
            for b in self.car_ids[i + 1 :]:
                p.setCollisionFilterPair(a, b, -1, -1, 0, physicsClientId=cid)
        shapes: dict[float, tuple[int, int]] = {}  # one collision and visual shape per block size
        for size in np.unique(self.sizes):
            half = [0.5 * float(size)] * 3
            shapes[float(size)] = (
                p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid),
                p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.9, 0.5, 0.1, 1], physicsClientId=cid),
            )
        self.block_ids = []
        for (x, y, yaw), size in zip(blocks, self.sizes, strict=True):
            cube_shape, cube_look = shapes[float(size)]
            body = p.createMultiBody(
                self.block_mass,
                cube_shape,
                cube_look,
                basePosition=[x, y, 0.5 * size],
                baseOrientation=p.getQuaternionFromEuler([0.0, 0.0, yaw]),
                physicsClientId=cid,
            )
            set_contact_dynamics(body, 1.0, cid)
            self.block_ids.append(body)
        self._points = [support_points(float(size), SUPPORT_GRID) for size in self.sizes]
        self._index = {body: i for i, body in enumerate(self.car_ids)}
        pts = np.vstack([self.cars.true_poses[:, :2], blocks[:, :2]]) if len(blocks) else self.cars.true_poses[:, :2]
        if view is None:
            lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
        else:
            v = np.asarray(view, dtype=float)
            lo, hi = v[:2], v[2:]
        self.view = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
        if self._gui:
            cx, cy = 0.5 * (lo + hi)
            span = float(max(hi - lo))
            p.resetDebugVisualizerCamera(span * 1.1, 0.0, -89.0, [cx, cy, 0.0], physicsClientId=self.cid)

    def _car_position(self, pose: NDArray[np.float64]) -> list[float]:
        return [pose[0] + self._centre * math.cos(pose[2]), pose[1] + self._centre * math.sin(pose[2]), self._z]

    # ---- the Plant protocol -----------------------------------------------------------------------------
    @property
    def true_poses(self) -> NDArray[np.float64]:
        return self.cars.true_poses

    @property
    def block_poses(self) -> NDArray[np.float64]:
        return self._block_poses.copy()

    @property
    def block_contact(self) -> NDArray[np.int64]:
        return self._contact.copy()

    @property
    def block_events(self) -> list[BlockEvent]:
        return list(self.events)

    def measure(self) -> Measurement:
        return replace(self.cars.measure(), block_poses=self._block_poses.copy())

    def move_block(self, index: int, pose: ArrayLike, detail: str = "nudged") -> None:
        """Put block ``index`` at ``pose`` ``(3,)``, at rest (a disturbance: :mod:`pushr.sim.faults`); the bumper
        pushing it, if any, loses it (a ``lost`` event with ``detail``); pybullet's contacts may pick it up again
        from the next period on."""
        x, y, yaw = np.asarray(pose, dtype=float).reshape(3)
        cube, cid = self.block_ids[index], self.cid
        orn = p.getQuaternionFromEuler([0.0, 0.0, yaw])
        p.resetBasePositionAndOrientation(cube, [x, y, 0.5 * float(self.sizes[index])], orn, physicsClientId=cid)
        p.resetBaseVelocity(cube, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=cid)
        self._block_poses[index] = (x, y, yaw)
        i = int(self._contact[index])
        if i != FREE:
            self._leave(index, i, "lost", detail)

    def apply(self, commands: ArrayLike) -> None:
        if self._closed:
            raise RuntimeError("the pybullet plant is closed")
        before = self.cars.true_poses
        self.cars.apply(commands)
        v, steer = self.cars.applied[:, 0], self.cars.applied[:, 1]
        cid, h = self.cid, self.h
        lift = [0.0, 0.0, CAR_MASS_KG * GRAVITY_M_S2]
        prev = before
        for k in range(1, self.n_sub + 1):
            nxt = step(before, v, steer, k * h, self.car.wheelbase)
            for body, a, b in zip(self.car_ids, prev, nxt, strict=True):
                pa, pb = self._car_position(a), self._car_position(b)
                p.resetBasePositionAndOrientation(
                    body, pa, p.getQuaternionFromEuler([0.0, 0.0, a[2]]), physicsClientId=cid
                )
                p.resetBaseVelocity(
                    body,
                    [(pb[0] - pa[0]) / h, (pb[1] - pa[1]) / h, 0.0],
                    [0.0, 0.0, float(wrap_angle(b[2] - a[2])) / h],
                    physicsClientId=cid,
                )
                p.applyExternalForce(body, -1, lift, pa, flags=p.WORLD_FRAME, physicsClientId=cid)
            for cube, points in zip(self.block_ids, self._points, strict=True):
                apply_grid_friction(cube, points, self.block_mass, self.floor_mu, h, cid)
            p.stepSimulation(physicsClientId=cid)
            prev = nxt
        self.t += self.dt
        self._read_blocks()
        self._update_contacts()
        if self._video is not None:
            self._video.maybe_frame(self.t)
        if self._gui:  # pace to real time so it can be watched
            lag = self.t - (time.perf_counter() - self._wall0)
            if lag > 0:
                time.sleep(lag)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            if self._video is not None:
                if sys.exc_info()[0] is None:
                    self._video.finish()
                else:  # closed while an error (or Ctrl-C) propagates: no half-made video
                    self._video.abort()
        finally:
            p.disconnect(self.cid)

    # ---- blocks -----------------------------------------------------------------------------------------
    def _read_blocks(self) -> None:
        for j, cube in enumerate(self.block_ids):
            pos, orn = p.getBasePositionAndOrientation(cube, physicsClientId=self.cid)
            self._block_poses[j] = (pos[0], pos[1], p.getEulerFromQuaternion(orn)[2])

    def _in_car_frame(self, j: int, i: int) -> tuple[float, float, float]:
        """Block ``j``'s centre (x, y) and yaw relative to car ``i``, its yaw folded into [-pi/4, pi/4)."""
        cx, cy, cyaw = self.cars.true_poses[i]
        bx, by, byaw = self._block_poses[j]
        c, s = math.cos(cyaw), math.sin(cyaw)
        dx, dy = bx - cx, by - cy
        rel = (float(wrap_angle(byaw - cyaw)) + math.pi / 4) % (math.pi / 2) - math.pi / 4
        return c * dx + s * dy, -s * dx + c * dy, rel

    def _bumper_touch(self, j: int) -> int:
        """The car whose bumper face pybullet reports touching block ``j`` (most normal force), or FREE."""
        best, force = FREE, 0.0
        for pt in p.getContactPoints(bodyA=self.block_ids[j], physicsClientId=self.cid):
            i = self._index.get(pt[2])
            if i is None or pt[9] <= 0.0:
                continue
            cx, cy, cyaw = self.cars.true_poses[i]
            on_car = pt[6]  # position on the car, world frame
            x = math.cos(cyaw) * (on_car[0] - cx) + math.sin(cyaw) * (on_car[1] - cy)
            if x >= self.car.front - FACE_TOL and pt[9] > force:
                best, force = i, pt[9]
        if best == FREE:
            # The solver answers a touch one substep late: a bumper that has just reached the block at the end of
            # the period (the car moves 1.6 mm per substep) has no contact point yet.  Count it as touching.
            a = 0.5 * float(self.sizes[j])
            for i in range(len(self.car_ids)):
                x, y, rel = self._in_car_frame(j, i)
                extent = a * (abs(math.cos(rel)) + abs(math.sin(rel)))
                if x > self.car.front and x - extent <= self.car.front + FACE_TOL and abs(y) < self._reach[j]:
                    return i
        return best

    def _update_contacts(self) -> None:
        for j in range(len(self.block_ids)):
            a = 0.5 * float(self.sizes[j])
            i = int(self._contact[j])
            if i == FREE:
                touch = self._bumper_touch(j)
                if touch != FREE:
                    self._contact[j] = touch
                    self.events.append(BlockEvent(self.t, "contact", j, touch))
                continue
            x, y, rel = self._in_car_frame(j, i)
            extent = a * (abs(math.cos(rel)) + abs(math.sin(rel)))
            gap = x - extent - self.car.front
            if abs(y) > self._reach[j]:
                self._leave(j, i, "lost", f"slid off the bumper (offset {y:+.3f} m)")
            elif abs(rel) > self.physics.tilt_loss:
                self._leave(j, i, "lost", f"turned {rel:+.2f} rad against the bumper")
            elif gap > CONTACT_GAP and self._bumper_touch(j) != i:
                self._leave(j, i, "release", "")

    def _leave(self, j: int, i: int, kind: str, detail: str) -> None:
        self._contact[j] = FREE
        self.events.append(BlockEvent(self.t, kind, j, i, detail))


class _VideoWriter:
    """Frames from pybullet's TinyRenderer, top-down over the plant's view, piped into ffmpeg; the .mp4 is written
    to a temporary file beside the target and renamed when complete."""

    def __init__(self, plant: PybulletPlant, path: Path, ffmpeg: str | None) -> None:
        assert ffmpeg is not None
        self.plant, self.path = plant, path
        self._output = contextlib.ExitStack()  # pushr.util.atomic: a temporary file, renamed onto path when complete
        self.tmp = self._output.enter_context(atomic_path(path, "video"))
        w, h = VIDEO_SIZE
        self.proc: subprocess.Popen[bytes] | None = subprocess.Popen(
            [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{w}x{h}"]
            + ["-r", str(VIDEO_FPS), "-i", "-", "-pix_fmt", "yuv420p", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"]
            + [str(self.tmp)],
            stdin=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        x0, y0, x1, y1 = plant.view
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        span = max(x1 - x0, (y1 - y0) * w / h)
        height = 0.5 * span / math.tan(math.radians(30.0)) + 0.2
        cid = plant.cid
        self.view_m = p.computeViewMatrix([cx, cy, height], [cx, cy, 0.0], [0.0, 1.0, 0.0], physicsClientId=cid)
        self.proj_m = p.computeProjectionMatrixFOV(60.0 * 1.0, w / h, 0.1, height + 1.0, physicsClientId=cid)
        self.next_t = 0.0
        self.maybe_frame(0.0)

    def maybe_frame(self, t: float) -> None:
        if t + 1e-9 < self.next_t or self.proc is None or self.proc.stdin is None:
            return
        self.next_t += 1.0 / VIDEO_FPS
        w, h = VIDEO_SIZE
        img: Any = p.getCameraImage(
            w, h, self.view_m, self.proj_m, renderer=p.ER_TINY_RENDERER, physicsClientId=self.plant.cid
        )
        rgba = np.asarray(img[2], dtype=np.uint8).reshape(h, w, 4)
        self.proc.stdin.write(rgba.tobytes())

    def abort(self) -> None:
        """Stop ffmpeg and remove the partial file."""
        proc, self.proc = self.proc, None
        if proc is not None:
            proc.kill()
            proc.communicate()
        self._output.__exit__(RuntimeError, RuntimeError("aborted"), None)

    def finish(self) -> None:
        proc, self.proc = self.proc, None
        if proc is None:
            return
        with self._output:  # renames the file onto the target, or (on an error) removes it
            _, err = proc.communicate()  # closes ffmpeg's stdin: the end of the stream
            if proc.returncode != 0:
                message = err.decode(errors="replace").strip().splitlines()[-1:] or ["unknown error"]
                raise FieldError("video", f"ffmpeg failed: {message[0]}")


__all__ = ["PybulletPlant"]
