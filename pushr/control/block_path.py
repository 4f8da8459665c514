"""Block-path tracking: a controller wrapper that tracks the pushed block's planned path, not the car's.

A plan pushes a block at a fixed spot on the bumper: the car's path is the block's path shifted back by the
axle-to-block distance.  On a curved push the block slides along the bumper, outwards of the turn, and a tracker
that keeps the *car* on its path delivers the block as far beside its goal as it slid (measured in the physics
plant: 4-8 cm on S3.c's push into its corner goal by the wall, where no re-push has room).

While the plan pushes, the wrapper tells the wrapped controller the car's observed pose shifted along its left
normal by the block's slide since the push began, ``e - e0`` (``e`` the block's lateral offset along the bumper
now, ``e0`` at the push's first period; car frame, +y left, m).  Steering that shifted pose onto the car's path
puts the car ``e - e0`` beside its path, away from the side the block slid to, and the block -- that much farther
out on the bumper -- on the block's path: the bumper turns away from the slide and pushes the block back.  Any
tracker does it without knowing.  A push continued from mid-push (a repair) starts with the block where it
sits, so ``e0`` is the offset the repair planned for.  A block that jumped rather than slid (knocked sideways,
more than ``MAX_SHIFT_M`` off) or sits near the bumper's end (beyond ``MAX_OFFSET_M``) is the supervisor's: the
observation is passed on unchanged.

It needs the observation's ``lateral_offset``, which the simulators give from their contact state and the lab's
onboard loop from motion capture (:mod:`hardware_io.onboard`); where it is None (no block on the bumper) the
observation is passed on unchanged.
Frames and units: world frame, metres, seconds, radians; poses rear-axle ``(x, y, yaw)``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pushr.control.base import Command, Controller, Diagnostics, Observation, warm_up
from pushr.control.reference import push_runs
from pushr.planning.plan import RobotPlan

MAX_SHIFT_M = 0.06  # m: the largest slide compensated (farther, the block was knocked: the supervisor's)
MAX_OFFSET_M = 0.1  # m from the bumper's centre: a block farther out is near its end (the supervisor's)


class BlockPathTracking:
    """``controller`` told the car's pose shifted by its block's slide along the bumper while ``plan`` pushes
    (module docstring).  ``shift_m``: the last shift applied (m, +left; 0 outside pushes)."""

    def __init__(self, controller: Controller, plan: RobotPlan) -> None:
        self.controller = controller
        self.plan = plan
        self.name = controller.name
        self.diagnostics: Diagnostics = controller.diagnostics
        self._pushes = push_runs(plan)
        self._start_offsets: dict[int, float] = {}  # push index -> the block's offset at its first period
        self.shift_m = 0.0

    def warm_up(self, obs: Observation) -> None:
        """Warm the wrapped controller (the executor's warm-up reaches it through this)."""
        warm_up(self.controller, obs)

    def __call__(self, obs: Observation) -> Command:
        self.shift_m = 0.0
        push = self._push_at(obs.t)
        if push is not None and obs.lateral_offset is not None:
            e = float(obs.lateral_offset)
            e0 = self._start_offsets.setdefault(push, e)
            if abs(e - e0) <= MAX_SHIFT_M and abs(e) <= MAX_OFFSET_M:
                self.shift_m = e - e0
                c, s = math.cos(obs.pose[2]), math.sin(obs.pose[2])
                obs = replace(obs, pose=obs.pose + np.array([-s * self.shift_m, c * self.shift_m, 0.0]))
        command = self.controller(obs)
        self.diagnostics = self.controller.diagnostics  # a controller may make a new one per call
        return command

    def _push_at(self, t: float) -> int | None:
        """The index of the push the plan's clock is in at ``t`` (s), or None."""
        k = self.plan.step_at(t)
        for i, seg in enumerate(self._pushes):
            if seg.block is not None and seg.start <= k < seg.end:
                return i
        return None


__all__ = ["MAX_OFFSET_M", "MAX_SHIFT_M", "BlockPathTracking"]
