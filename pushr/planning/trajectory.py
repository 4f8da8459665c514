"""A robot's planned trajectory on the time grid, and what it occupies over time.

States are rear-axle poses at t = k * dt; ``mids`` are the poses half-way
through each step (on the step's arc), so collisions are checked at half
steps.  ``phases[k]`` is the phase of the motion from state k to k + 1 (the
plan file's convention); a block is on the bumper during that motion, and at
state k, iff ``phases[k] == "push"``.  A delivered block rests at its delivered
centre from its delivery state on and belongs to the robot's occupancy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..footprint import Footprint
from .model import BlockGeometry, block_box

# Padding for absent boxes: NaN compares false everywhere, so it overlaps nothing (not even another pad).
ABSENT_BOX = np.full(6, np.nan)


@dataclass(frozen=True, eq=False)
class Trajectory:
    robot: str
    poses: NDArray[np.float64]  # (K + 1, 3)
    mids: NDArray[np.float64]  # (K, 3)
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
            np.vstack([self.mids, np.repeat(last[None], extra, axis=0)]),
            self.phases + (self.phases[-1],) * extra,
            self.blocks + (self.blocks[-1],) * extra,
            self.deliveries,
            self.finish,
            self.cost,
        )

    def sample_poses(self, n_samples: int) -> NDArray[np.float64]:
        """Poses at half-step samples q = 0 .. n_samples - 1 (time q * dt / 2), held after the end."""
        k = self.length
        out = np.empty((n_samples, 3))
        states = np.minimum(np.arange(0, n_samples, 2) // 2, k - 1)
        out[0::2] = self.poses[states]
        mids = np.arange(1, n_samples, 2) // 2
        inside = mids < k - 1
        out[1::2][inside] = self.mids[mids[inside]]
        out[1::2][~inside] = self.poses[-1]
        return out

    def attached(self, n_samples: int) -> NDArray[np.int64]:
        """Per half-step sample, the block on the bumper or -1."""
        on = np.array([b if p == "push" else -1 for p, b in zip(self.phases, self.blocks, strict=True)])
        q = np.arange(n_samples) // 2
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
            rest[2 * k_d :] = block_box(pose, blocks[b].square)
            parts.append(rest)
        return np.concatenate(parts, axis=1)
