"""Kinematics-aware assignment cost: each leg's length for the car, not its grid distance.

The paper's stated future work.  For a robot and a block the cost is

    approach: shortest path for the car (turning radius R_approach = L / tan(phi_max))
              from the robot's pose to the pose ``standoff`` behind the block on its push heading,
    push:     shortest forward path with the pushing radius R_push = L / tan(phi_push)
              from there to the pose ``standoff`` behind the goal on the delivery heading,

in metres.  The approach is a Dubins path (forward only, as the upstream approach
profile), or Reeds-Shepp when reversing is allowed -- always when the robot
starts from a delivered block it must back away from (:mod:`pushr.models.curves`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pushr.models.car import CarParams
from pushr.models.curves import curve_length
from pushr.models.pose import Pose
from pushr.models.scenario import Task

UPSTREAM_STANDOFF = 0.45  # m, rear axle to block centre at the upstream planner's targets


@dataclass(frozen=True)
class KinematicCost:
    """Leg lengths for a car with approach radius L/tan(steer_max) and pushing radius L/tan(steer_push)."""

    car: CarParams = CarParams()
    steer_push: float | None = None  # rad; default car.steer_push (the paper's 0.17)
    standoff: float = UPSTREAM_STANDOFF
    approach_reverse: bool = False

    @property
    def approach_radius(self) -> float:
        return self.car.turning_radius(self.car.steer_max)

    @property
    def push_radius(self) -> float:
        return self.car.turning_radius(self.steer_push if self.steer_push is not None else self.car.steer_push)

    def contact_pose(self, task: Task) -> Pose:
        return task.contact_pose(self.standoff)

    def delivery_pose(self, task: Task) -> Pose:
        """The car's pose with the block on its goal: ``standoff`` behind it on the delivery heading."""
        heading = task.goal_heading
        if heading is None:
            heading = math.atan2(task.goal[1] - task.start[1], task.goal[0] - task.start[0])
        return Pose(task.goal[0], task.goal[1], heading).forward(-self.standoff)

    def leg_cost(self, start: Pose, task: Task, after_delivery: bool = False) -> float:
        """Approach plus push length (m) for a robot at ``start`` doing ``task``."""
        reverse = self.approach_reverse or after_delivery
        approach = curve_length(start, self.contact_pose(task), self.approach_radius, reverse)
        push = curve_length(self.contact_pose(task), self.delivery_pose(task), self.push_radius, False)
        return approach + push
