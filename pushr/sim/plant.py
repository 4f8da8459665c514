"""Plants: what the executor drives.  A plant advances the robots under commands and reports measurements.

The executor (:mod:`pushr.sim.executor`) only uses the :class:`Plant` protocol, so the same loop runs a
kinematic model with quasistatic blocks (:class:`KinematicPlant`), a physics engine
(:mod:`pushr.sim.pybullet_plant`), or (in ``hardware_io``) the lab.  Frames and units: world frame, metres,
seconds, radians; a robot's pose is its rear-axle centre ``(x, y, yaw)``, a block's its centre; a command is
``(v, steer)``.  Controllers see only :meth:`Plant.measure`: the robots (as in the paper, the trackers do not
close the loop on block positions) and the blocks as motion capture sees them (``Measurement.block_poses``, for a
supervisor that watches the pushes); the true state is for logs and metrics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushr.models.car import CarParams
from pushr.models.kinematics import step
from pushr.sim.blocks import BlockEvent, BlockPhysics, QuasistaticBlocks


@dataclass(frozen=True)
class Measurement:
    """What the robots' sensors (or motion capture) report at one instant.

    ``poses`` ``(n, 3)``; ``speeds`` ``(n,)`` signed rear-axle speeds (m/s); ``velocities`` ``(n, 2)``
    world-frame rear-axle velocities (m/s); ``block_poses`` ``(m, 3)`` the blocks' centres and yaws as motion
    capture reports them (the simulated plants: the true poses, without noise, so no random draw; empty when the
    source reports no blocks).
    """

    poses: NDArray[np.float64]
    speeds: NDArray[np.float64]
    velocities: NDArray[np.float64]
    block_poses: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))


class Plant(Protocol):
    """The robots' world as the executor sees it."""

    dt: float  # s per apply()

    @property
    def true_poses(self) -> NDArray[np.float64]: ...  # (n, 3) robots, for logging and metrics (not for controllers)

    @property
    def block_poses(self) -> NDArray[np.float64]: ...  # (m, 3) blocks' centres and yaws

    @property
    def block_contact(self) -> NDArray[np.int64]: ...  # (m,) index of the robot pushing each block, -1 = none

    @property
    def block_events(self) -> list[BlockEvent]: ...  # every contact / release / lost event so far

    def measure(self) -> Measurement: ...

    def apply(self, commands: NDArray[np.float64]) -> None: ...  # (n, 2) commands; advance by dt

    def close(self) -> None: ...  # release what the plant holds (a physics server); idempotent


@dataclass(frozen=True)
class PlantNoise:
    """Gaussian noise of the kinematic plant (standard deviations; all zero = a perfect plant).

    Actuation noise is drawn per robot and step and added to the applied command (the wheels never do
    exactly what was asked); measurement noise is added to what the controllers are told.
    """

    speed: float = 0.01  # m/s on the applied speed
    steer: float = 0.005  # rad on the applied steering
    position: float = 0.001  # m on measured x and y (motion capture is ~1 mm)
    yaw: float = 0.002  # rad on the measured heading
    velocity: float = 0.01  # m/s on measured world-frame velocities

    @classmethod
    def none(cls) -> PlantNoise:
        return cls(0.0, 0.0, 0.0, 0.0, 0.0)

    @classmethod
    def scaled(cls, scale: float) -> PlantNoise:
        """Every default standard deviation times ``scale`` (0: a perfect plant)."""
        base = cls()
        return cls(*(scale * getattr(base, f) for f in base.__dataclass_fields__))


class CarSettings(TypedDict, total=False):
    """The cars' part of :class:`KinematicPlant`'s arguments, which the pybullet plant passes on as ``**cars``."""

    car: CarParams | None
    dt: float
    delay_steps: int
    noise: PlantNoise | None
    seed: int


class KinematicPlant:
    """Rear-axle simple cars integrated exactly (constant control per step), with actuation delay and noise,
    pushing quasistatic blocks (:mod:`pushr.sim.blocks`).

    ``starts`` ``(n, 3)`` initial poses; ``dt`` the control period (s); ``delay_steps`` how many periods a
    command waits before it acts (default 1: the command computed now acts from the next period on, as on the
    MuSHR's VESC); ``seed`` makes the noise reproducible.  Applied commands are clipped to the car's limits
    (``v_max``, ``steer_max``) after the noise, as the hardware would saturate.  ``blocks`` ``(m, 3)``: the
    blocks' initial poses (none by default), cubes of side ``block_size`` (m: one for all, or ``(m,)`` one per
    block) with the simulator's own
    ``block_physics``.
    """

    def __init__(
        self,
        starts: ArrayLike,
        car: CarParams | None = None,
        dt: float = 1.0 / 50.0,
        delay_steps: int = 1,
        noise: PlantNoise | None = None,
        seed: int = 0,
        blocks: ArrayLike | None = None,
        block_size: float | ArrayLike = 0.1,
        block_physics: BlockPhysics | None = None,
    ) -> None:
        if dt <= 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        if delay_steps < 0:
            raise ValueError(f"delay_steps must be >= 0, got {delay_steps}")
        self.car = car or CarParams()
        self.dt = float(dt)
        self.noise = noise if noise is not None else PlantNoise()
        self.rng = np.random.default_rng(seed)
        self._poses = np.array(starts, dtype=float).reshape(-1, 3)
        n = len(self._poses)
        self._pending = np.zeros((delay_steps, n, 2))  # commands waiting, oldest first
        self._speeds = np.zeros(n)
        self.applied = np.zeros((n, 2))  # the (noisy, clipped) controls of the last step
        self.t = 0.0  # s since the start
        self.blocks = QuasistaticBlocks(
            np.zeros((0, 3)) if blocks is None else np.asarray(blocks, dtype=float),
            np.asarray(block_size, dtype=float),
            self.car,
            block_physics or BlockPhysics(),
        )

    @property
    def true_poses(self) -> NDArray[np.float64]:
        return self._poses.copy()

    @property
    def block_poses(self) -> NDArray[np.float64]:
        return self.blocks.poses.copy()

    @property
    def block_contact(self) -> NDArray[np.int64]:
        return self.blocks.contact.copy()

    @property
    def block_events(self) -> list[BlockEvent]:
        return list(self.blocks.events)

    def close(self) -> None:
        """Nothing to release."""

    def move_block(self, index: int, pose: ArrayLike, detail: str = "nudged") -> None:
        """Put block ``index`` at ``pose`` ``(3,)`` (a disturbance: :mod:`pushr.sim.faults`); a bumper pushing it
        loses it (a ``lost`` event with ``detail``)."""
        self.blocks.move(self.t, index, np.asarray(pose, dtype=float), detail)

    def measure(self) -> Measurement:
        n, nz = len(self._poses), self.noise
        poses = self._poses.copy()
        if nz.position or nz.yaw:
            poses[:, :2] += self.rng.normal(0.0, nz.position, (n, 2))
            poses[:, 2] = np.angle(np.exp(1j * (poses[:, 2] + self.rng.normal(0.0, nz.yaw, n))))
        yaw = self._poses[:, 2]
        velocities = self._speeds[:, None] * np.stack([np.cos(yaw), np.sin(yaw)], axis=-1)
        if nz.velocity:
            velocities = velocities + self.rng.normal(0.0, nz.velocity, (n, 2))
        return Measurement(poses, self._speeds.copy(), velocities, self.blocks.poses.copy())

    def apply(self, commands: ArrayLike) -> None:
        commands = np.asarray(commands, dtype=float).reshape(-1, 2)
        if len(self._pending):
            acting = self._pending[0].copy()
            self._pending = np.concatenate([self._pending[1:], commands[None]], axis=0)
        else:
            acting = commands.copy()
        n, nz = len(self._poses), self.noise
        if nz.speed or nz.steer:
            draw = self.rng.normal(0.0, 1.0, (n, 2)) * np.array([nz.speed, nz.steer])
            draw[:, 0] *= acting[:, 0] != 0.0  # a commanded stop is a stop (the motor holds; no creep)
            acting = acting + draw
        v = np.clip(acting[:, 0], -self.car.v_max, self.car.v_max)
        steer = np.clip(acting[:, 1], -self.car.steer_max, self.car.steer_max)
        self._poses = step(self._poses, v, steer, self.dt, self.car.wheelbase)
        self._speeds = v
        self.applied = np.stack([v, steer], axis=-1)
        self.t += self.dt
        self.blocks.update(self.t, self._poses, self.applied, self.dt)
