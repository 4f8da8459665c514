"""A robot's planned trajectory on the time grid, and what it occupies over time.

States are rear-axle poses at t = k * dt; ``subs`` are the poses at the
quarter steps in between (on the step's path), so collisions are checked at
every quarter step -- the points the plan checker checks.  ``phases[k]`` is
the phase of the motion from state k to k + 1 (the plan file's convention);
a block is on the bumper during that motion, and at state k, iff
``phases[k] == "push"``.  A delivered block rests where it was delivered from
its delivery state on and belongs to the robot's occupancy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pushr.models.footprint import Footprint
from pushr.planning.model import BlockGeometry, block_box

SAMPLES_PER_STEP = 4  # collision samples per time step: the state and three interior points

# Padding for absent boxes: NaN compares false everywhere, so it overlaps nothing (not even another pad).
ABSENT_BOX = np.full(6, np.nan)


@dataclass(frozen=True, eq=False)
class Trajectory:
    robot: str
    poses: NDArray[np.float64]  # (K + 1, 3)
    subs: NDArray[np.float64]  # (K, SAMPLES_PER_STEP - 1, 3): interior sample poses of each step
    phases: tuple[str, ...]  # K + 1
    blocks: tuple[int, ...]  # K + 1: the block each state's phase refers to, -1 for none
    deliveries: tuple[tuple[int, int, tuple[float, float, float]], ...]  # (block, delivery state index, block pose)
    finish: int  # index of the final delivery state (0 for a robot without blocks)
    cost: float

    @property
    def length(self) -> int:
        """Number of states."""
        return len(self.poses)

    def padded(self, n_states: int) -> Trajectory:
        """The same trajectory held at its last state until ``n_states`` states."""
        extra = n_states - self.length
        if extra <= 0:
            return self
        last = self.poses[-1]
        return Trajectory(
            self.robot,
            np.vstack([self.poses, np.repeat(last[None], extra, axis=0)]),
            np.concatenate([self.subs, np.broadcast_to(last, (extra, SAMPLES_PER_STEP - 1, 3))]),
            self.phases + (self.phases[-1],) * extra,
            self.blocks + (self.blocks[-1],) * extra,
            self.deliveries,
            self.finish,
            self.cost,
        )

    def sample_poses(self, n_samples: int) -> NDArray[np.float64]:
        """Poses at samples q = 0 .. n_samples - 1 (time q * dt / SAMPLES_PER_STEP), held after the end."""
        per = SAMPLES_PER_STEP
        steps = len(self.subs)
        table = np.concatenate([self.poses[:-1, None, :], self.subs], axis=1).reshape(steps * per, 3)
        table = np.vstack([table, self.poses[-1:]])  # sample q of the trajectory, q = 0 .. steps * per
        return table[np.minimum(np.arange(n_samples), len(table) - 1)]

    def attached(self, n_samples: int) -> NDArray[np.int64]:
        """Per sample, the block on the bumper or -1 (a sample inside step k belongs to state k's phase)."""
        on = np.array([b if p == "push" else -1 for p, b in zip(self.phases, self.blocks, strict=True)])
        q = np.arange(n_samples) // SAMPLES_PER_STEP
        return on[np.minimum(q, len(on) - 1)]

    def occupancy(self, n_samples: int, car: Footprint, blocks: list[BlockGeometry]) -> NDArray[np.float64]:
        """Placed boxes ``(n_samples, 2 + n_delivered, 6)``: car, pushed block, delivered blocks (NaN when absent)."""
        poses = self.sample_poses(n_samples)
        car_boxes = car.place(poses)  # (Q, 1, 6)
        attached = self.attached(n_samples)
        block_boxes = np.broadcast_to(ABSENT_BOX, (n_samples, 1, 6)).copy()
        for b in np.unique(attached[attached >= 0]):
            rows = attached == b
            block_boxes[rows] = blocks[b].on_bumper.place(poses[rows])[:, 1:2]
        parts = [car_boxes, block_boxes]
        for b, k_d, pose in self.deliveries:
            rest = np.broadcast_to(ABSENT_BOX, (n_samples, 1, 6)).copy()
            rest[SAMPLES_PER_STEP * k_d :] = block_box(pose, blocks[b].square)
            parts.append(rest)
        return np.concatenate(parts, axis=1)
