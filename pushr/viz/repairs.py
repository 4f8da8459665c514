"""A trial's repairs as things to draw (:mod:`pushr.viz.trial`): the repaired legs and the moment of each repair.

From :attr:`pushr.trial.run.TrialResult.plan_history` (every plan a robot was given, with its start) and
:attr:`~pushr.trial.run.TrialResult.repairs` (the supervisor's records, :class:`pushr.control.supervisor.Repair`):

- :func:`repaired_legs`: each plan a repair gave a robot, from the repair's time (its ``t = 0``) -- the whole plan,
  and how much of it was in force before the robot's next repair replaced it (all of it for a robot's last plan);
- :func:`repair_marks`: per repair and robot it was for, the robot's executed position at the repair's time and a
  short label, ``R1 block_lost`` (numbered in time order; ``R3 block_missed (no plan)`` for a repair that found no
  plan, whose old plans stayed).

Trials without repairs have neither, and their pictures are drawn exactly as before recovery.  Times in s since
the first plan's publication; positions world frame, m (rear axle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from pushr.trial.run import TrialResult


@dataclass(frozen=True)
class RepairedLeg:
    """One plan a repair gave robot ``robot`` (its index in the scenario's robot order), from ``start`` s on;
    ``poses`` ``(K+1, 3)`` the whole plan, ``used`` how many of its first poses were in force until ``end`` (s:
    when the robot's next repair replaced it; ``inf`` for its last plan, then ``used`` is all of them)."""

    robot: int
    start: float
    end: float
    poses: NDArray[np.float64]
    used: int

    @property
    def in_force(self) -> NDArray[np.float64]:
        """The poses of the plan the robot was given before it was replaced (all of a last plan's)."""
        return self.poses[: self.used]


@dataclass(frozen=True)
class RepairMark:
    """Repair number ``number`` (1-based, time order) at ``time`` s, for robot ``robot`` (scenario index), drawn at
    ``xy`` (the robot's executed rear-axle position then, m) with ``label``; ``ok`` False: no plan was found."""

    number: int
    time: float
    robot: int
    xy: tuple[float, float]
    label: str
    ok: bool


def repaired_legs(result: TrialResult) -> list[RepairedLeg]:
    """The repaired plans of ``result`` in the order they were given (module docstring); none without repairs."""
    robots = list(result.perturbed.robot_ids)
    history = sorted(result.plan_history, key=lambda entry: entry[0])  # stable: the first plans stay first
    legs = []
    for i, (start, robot, plan) in enumerate(history):
        if start <= 0.0:  # a first plan: drawn as the planned paths are
            continue
        end = next((s for s, r, _ in history[i + 1 :] if r == robot and s > start), math.inf)
        k = len(plan.times)
        if math.isfinite(end):  # up to the first pose at or after the switch, so the leg reaches where it ended
            k = min(k, int(np.searchsorted(plan.times, end - start - 1e-9)) + 1)
        legs.append(RepairedLeg(robots.index(robot), float(start), float(end), np.asarray(plan.poses), max(k, 1)))
    return legs


def repair_marks(result: TrialResult) -> list[RepairMark]:
    """Where and when each repair happened (module docstring); none without repairs or without a log."""
    log = result.log
    if log is None or not result.repairs or not len(log.times):
        return []
    robots = list(result.perturbed.robot_ids)
    times, poses = log.all_times, log.all_poses
    marks = []
    for number, rep in enumerate(result.repairs, start=1):
        k = min(int(np.searchsorted(times, rep.time - 1e-9)), len(times) - 1)  # the period the repair was made in
        label = f"R{number} {rep.cause}" + ("" if rep.ok else " (no plan)")
        for robot in rep.robots:
            i = robots.index(robot)
            marks.append(
                RepairMark(number, float(rep.time), i, (float(poses[k, i, 0]), float(poses[k, i, 1])), label, rep.ok)
            )
    return marks


__all__ = ["RepairMark", "RepairedLeg", "repair_marks", "repaired_legs"]
