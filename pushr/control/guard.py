"""The collision guard: a controller wrapper that brakes a car about to drive into another, or out of the arena.

A plan keeps the cars apart only while each follows its own clock.  Once a repair has re-timed one robot (or a
robot has yielded, stalled or slipped) the others' plans assume it elsewhere, and a car that tracks its plan
faithfully -- a pushing car above all, whose tracking cost dwarfs the sampling MPC's collision term -- drives
into it.  The guard is the last line: every call it rolls the wrapped controller's command out over
``horizon_s`` (the command held, the car's kinematics) and the other robots at their measured velocity, and if
its footprint (with the block on its bumper while its plan pushes) would come within ``margin_m`` of another's
footprint (theirs with a block-sized allowance in front: a neighbour's block is not observed) *and* the gap is
closing, it commands a stop instead.  Motion that opens the gap is never stopped, so a guarded car can always
back out.  Two cars that stop for each other stand until the supervisor, seeing them behind schedule, re-plans
them from where they are (:mod:`pushr.control.supervisor`).

Given the arena, it also stops a command whose rollout over ``arena_horizon_s`` would take the car's footprint
(with its block while pushing) out of the arena (``arena_margin_m``) while the gap to the edge narrows: a plan may
run along a wall at no clearance, and a car tracked a few centimetres off it by a wall -- reversing at full
steer, above all -- leaves the arena, which ends the trial.  Motion away from the edge is never stopped.

It sees only the :class:`~pushr.control.base.Observation` (own pose, the others' poses and velocities) and the
arena it is given (the plan's), so it runs the same in simulation and on a robot.  Frames and units: world frame,
metres, seconds, radians; poses rear-axle ``(x, y, yaw)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pushr.control.base import Command, Controller, Diagnostics, Observation, warm_up
from pushr.models.footprint import Footprint, arena_clearance, footprints_overlap, inflate
from pushr.models.kinematics import rollout
from pushr.planning.plan import RobotPlan


@dataclass(frozen=True)
class GuardSettings:
    """``horizon_s`` (s) looked ahead in steps of ``step_s``; ``margin_m`` (m) kept between footprints."""

    horizon_s: float = 0.4
    step_s: float = 0.1
    margin_m: float = 0.03
    on_plan_m: float = 0.2  # m: a car this close to its plan's pose pushes its block when the plan does
    arena_margin_m: float = 0.0  # m kept from the arena's edge (a plan may touch it) ...
    arena_horizon_s: float = 0.1  # ... over this much of the horizon: about the distance to stop in (a plan may
    # drive at the edge up to a cusp, and the command held for the whole horizon would run past it)


class CollisionGuard:
    """``controller``, but stopped when its command would close on another robot (module docstring).

    ``plan``: the wrapped controller's plan (its phases say when a block rides on the bumper; its times are the
    controller's clock); ``arena``: ``[x_min, y_min, x_max, y_max]`` (m) to keep the car inside (None: not
    guarded).  ``stops`` counts the calls the guard stopped."""

    def __init__(
        self,
        controller: Controller,
        plan: RobotPlan,
        settings: GuardSettings | None = None,
        arena: Sequence[float] | None = None,
    ) -> None:
        self.controller = controller
        self.plan = plan
        self.settings = settings or GuardSettings()
        self.arena = None if arena is None else np.asarray(arena, dtype=np.float64).reshape(4)
        self.name = controller.name
        self.diagnostics: Diagnostics = controller.diagnostics
        self.stops = 0
        car = plan.car
        self._bare = Footprint.car(car)
        self._pushing = Footprint.car_pushing(car, plan.largest_block)
        # A neighbour is drawn as if it pushed a block: whether it does is not observed.
        self._neighbour = self._pushing
        steps = max(1, int(round(self.settings.horizon_s / self.settings.step_s)))
        self._steps = np.arange(0, steps + 1) * self.settings.step_s  # (K+1,) s, from now

    def warm_up(self, obs: Observation) -> None:
        """Warm the wrapped controller (the executor's warm-up reaches it through this)."""
        warm_up(self.controller, obs)

    def __call__(self, obs: Observation) -> Command:
        command = self.controller(obs)
        self.diagnostics = self.controller.diagnostics  # a controller may make a new one per call
        if command.v == 0.0 or (len(obs.others) == 0 and self.arena is None):
            return command
        if self._closing(obs, command):
            self.stops += 1
            self.diagnostics = Diagnostics(
                solve_ms=self.diagnostics.solve_ms,
                status="guard",
                cost_terms=self.diagnostics.cost_terms,
                extra={**self.diagnostics.extra, "guard": True},
            )
            return Command(0.0, command.steer)
        return command

    def _pushes(self, obs: Observation) -> bool:
        """Whether a block rides on the bumper: the plan pushes now, and the car is where the plan has it (within
        ``on_plan_m``; a car late on its plan is still on its way to the block)."""
        plan = self.plan
        if not plan.phases:
            return False
        k = int(np.searchsorted(plan.times, obs.t, side="right")) - 1
        k = min(max(k, 0), len(plan.phases) - 1)
        if plan.phases[k] != "push":
            return False
        t = min(max(obs.t, float(plan.times[0])), float(plan.times[-1]))
        planned = (np.interp(t, plan.times, plan.poses[:, 0]), np.interp(t, plan.times, plan.poses[:, 1]))
        return bool(np.hypot(obs.pose[0] - planned[0], obs.pose[1] - planned[1]) <= self.settings.on_plan_m)

    def _closing(self, obs: Observation, command: Command) -> bool:
        """Whether holding ``command`` brings this car within the margin of a neighbour, or of the arena's edge,
        the gap closing."""
        s = self.settings
        n = len(self._steps) - 1
        controls = np.tile([command.v, command.steer], (n, 1))
        own = rollout(obs.pose, controls, s.step_s, self.plan.car.wheelbase)  # (K+1, 3)
        footprint = self._pushing if command.v > 0 and self._pushes(obs) else self._bare
        placed = footprint.place(own)  # (K+1, nb, 6)
        if self.arena is not None:
            k = int(np.searchsorted(self._steps, s.arena_horizon_s + 1e-9))
            inside = arena_clearance(placed[:k], self.arena)  # (k,)
            if bool(((inside[1:] < s.arena_margin_m) & (inside[1:] < inside[0] - 1e-9)).any()):
                return True
        if len(obs.others) == 0:
            return False
        mine = inflate(placed, s.margin_m)  # (K+1, nb, 6)
        others = np.repeat(np.asarray(obs.others, dtype=np.float64)[None], len(self._steps), axis=0)  # (K+1, m, 3)
        others[..., :2] += self._steps[:, None, None] * np.asarray(obs.others_velocity, dtype=np.float64)[None]
        theirs = self._neighbour.place(others)  # (K+1, m, nb, 6)
        hits = footprints_overlap(mine[:, None], theirs)  # (K+1, m)
        if not hits[1:].any():
            return False
        gaps = _centre_distances(own, others)  # (K+1, m)
        ahead = hits[1:] & (gaps[1:] < gaps[0][None] - 1e-9)
        return bool(ahead.any())


def _centre_distances(own: NDArray[np.float64], others: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.hypot(others[..., 0] - own[:, None, 0], others[..., 1] - own[:, None, 1])


__all__ = ["CollisionGuard", "GuardSettings"]
