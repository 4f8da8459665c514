"""The collision guard: a controller wrapper that brakes a car about to drive into another, or out of the arena.

A plan keeps the cars apart only while each follows its own clock.  Once a repair has re-timed one robot (or a
robot has yielded, stalled or slipped) the others' plans assume it elsewhere, and a car that tracks its plan
faithfully -- a pushing car above all, whose tracking cost dwarfs the sampling MPC's collision term -- drives
into it.  The guard is the last line: every call it rolls the wrapped controller's command out over
``horizon_s`` (the command held, the car's kinematics) and the other robots at their measured velocity (and,
over ``standing_horizon_s``, standing: a neighbour may be braked by its own guard at any moment), and if
its footprint (with the block on its bumper: where motion capture sees it, or, unobserved, centred while its
plan pushes) would come within ``margin_m`` of another's footprint (where blocks are not observed, theirs with
a block-sized allowance in front) *and* the gap is closing (the separating-axis gap,
:func:`pushr.models.footprint.footprints_gap`), it commands a stop instead.  Motion that opens the gap is never
stopped, so a guarded car can always back out.  Two cars that stop for each other stand until the supervisor,
seeing them behind schedule, re-plans them from where they are (:mod:`pushr.control.supervisor`).

Given the blocks (:attr:`~pushr.control.base.Observation.blocks`), it also stops a command whose rollout brings
the car's footprint (with its block while pushing) within ``block_margin_m`` of a block, the gap closing: a
block nudged or lost into a car's path, or a delivered one another robot's re-timed plan passes.  Exempt is a
block of this car's own plan in front of its bumper where the rollout meets it (its centre ahead of the bumper's
plane): the one riding on the bumper (at the observed ``lateral_offset``), or one met within ``meet_within_m`` of
the bumper's centre.  Those are meant to be met, and pushed (whatever the block's yaw: a re-approach pushes a
block straight at its goal, and the bumper meeting a turned block turns it flush).

Given the arena, it also stops a command whose rollout over ``arena_horizon_s`` would take the car's footprint
(with its block while pushing) out of the arena (``arena_margin_m``) while the gap to the edge narrows: a plan may
run along a wall at no clearance, and a car tracked a few centimetres off it by a wall -- reversing at full
steer, above all -- leaves the arena, which ends the trial.  Motion away from the edge is never stopped.

Given the static obstacles (placed boxes; a disc as its bounding square), it also stops a command whose rollout
brings the car's footprint (with its block while pushing) within ``obstacle_margin_m`` of one, the gap closing:
a tracker cutting the corner a plan turns round a shelf's end.

It sees only the :class:`~pushr.control.base.Observation` (own pose, the others' poses and velocities, the
blocks' poses) and the arena and obstacles it is given (the plan's), so it runs the same in simulation and on a
robot.
Frames and units: world frame, metres, seconds, radians; poses rear-axle ``(x, y, yaw)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pushr.control.base import Command, Controller, Diagnostics, Observation, warm_up
from pushr.models.car import bumper_offset
from pushr.models.footprint import COS, CX, CY, HX, HY, SIN, Footprint, arena_clearance, footprints_gap
from pushr.models.kinematics import rollout
from pushr.planning.plan import RobotPlan

RIDING_TOL_M = 0.01  # m: a block this close to the observed offset on the bumper is the one riding there


@dataclass(frozen=True)
class GuardSettings:
    """``horizon_s`` (s) looked ahead in steps of ``step_s``; ``margin_m`` (m) kept between footprints."""

    horizon_s: float = 0.4
    step_s: float = 0.1
    margin_m: float = 0.03
    block_margin_m: float = 0.01  # m kept from a block: a plan passes blocks at no clearance where it cannot keep
    # the planner's (the tracking error is what this margin covers, not the plan's own closeness)
    meet_within_m: float = 0.1  # m: its own block, not on the bumper yet, is met only this close to the bumper's
    # centre (the supervisor's ``edge_m``)
    on_plan_m: float = 0.2  # m: a car this close to its plan's pose pushes its block when the plan does
    standing_horizon_s: float = 0.1  # s looked ahead against a neighbour that stops now (the distance to stop in)
    arena_margin_m: float = 0.0  # m kept from the arena's edge (a plan may touch it) ...
    arena_horizon_s: float = 0.1  # ... over this much of the horizon: about the distance to stop in (a plan may
    # drive at the edge up to a cusp, and the command held for the whole horizon would run past it)
    obstacle_margin_m: float = 0.01  # m kept from a static obstacle (the plan keeps its clearance, 0.05 m)


class CollisionGuard:
    """``controller``, but stopped when its command would close on another robot or a block, or leave the arena
    (module docstring).

    ``plan``: the wrapped controller's plan (its phases say when a block rides on the bumper; its times are the
    controller's clock); ``arena``: ``[x_min, y_min, x_max, y_max]`` (m) to keep the car inside (None: not
    guarded); ``obstacles``: static obstacles as placed boxes ``(n, 6)`` (None: none).  ``stops`` counts the calls
    the guard stopped."""

    def __init__(
        self,
        controller: Controller,
        plan: RobotPlan,
        settings: GuardSettings | None = None,
        arena: Sequence[float] | None = None,
        obstacles: NDArray[np.float64] | None = None,
    ) -> None:
        self.controller = controller
        self.plan = plan
        self.settings = settings or GuardSettings()
        self.arena = None if arena is None else np.asarray(arena, dtype=np.float64).reshape(4)
        boxes = np.zeros((0, 6)) if obstacles is None else obstacles
        self.obstacles = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
        self.name = controller.name
        self.diagnostics: Diagnostics = controller.diagnostics
        self.stops = 0
        car = plan.car
        self._bare = Footprint.car(car)
        self._pushing = Footprint.car_pushing(car, plan.largest_block)
        # Where blocks are not observed, a neighbour is drawn as if it pushed one: whether it does is not known.
        self._neighbour = self._pushing
        self._own_blocks = frozenset(b for b in plan.blocks if b is not None)
        self._block_ids: tuple[str, ...] = ()
        self._block_shapes = np.zeros((0, 6))  # placed at the origin: each block's square at its own size
        self._block_sides = np.zeros(0)  # (m,) m: each block's side
        self._block_reach = np.zeros(0)  # (m,) m: half the car's and each block's widths (the bumper's reach)
        self._own_mask = np.zeros(0, dtype=bool)
        steps = max(1, int(round(self.settings.horizon_s / self.settings.step_s)))
        self._steps = np.arange(0, steps + 1) * self.settings.step_s  # (K+1,) s, from now
        self._stop_steps = max(1, int(round(self.settings.standing_horizon_s / self.settings.step_s)))

    def warm_up(self, obs: Observation) -> None:
        """Warm the wrapped controller (the executor's warm-up reaches it through this)."""
        warm_up(self.controller, obs)

    def __call__(self, obs: Observation) -> Command:
        command = self.controller(obs)
        self.diagnostics = self.controller.diagnostics  # a controller may make a new one per call
        alone = len(obs.others) == 0 and self.arena is None and len(obs.block_ids) == 0 and not len(self.obstacles)
        if command.v == 0.0 or alone:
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
        k = min(max(plan.step_at(obs.t), 0), len(plan.phases) - 1)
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
        # With the block on the bumper: one observed there (where it is along the bumper: a block nudged or slid
        # to the bumper's end sweeps past the car's side); where blocks are not observed, the plan's while it
        # pushes (where they are, a block the plan has on the bumper but the car has not reached is where it lies).
        footprint = self._bare
        carried = self._carried(obs)
        if command.v > 0 and carried is not None:
            footprint = Footprint.car_pushing(self.plan.car, self.plan.largest_block, carried)
        elif command.v > 0 and not len(obs.block_ids) and self._pushes(obs):
            footprint = self._pushing
        placed = footprint.place(own)  # (K+1, nb, 6)
        if self.arena is not None:
            k = int(np.searchsorted(self._steps, s.arena_horizon_s + 1e-9))
            inside = arena_clearance(placed[:k], self.arena)  # (k,)
            if bool(((inside[1:] < s.arena_margin_m) & (inside[1:] < inside[0] - 1e-9)).any()):
                return True
        if len(self.obstacles):
            # only the obstacles the rollout could reach: their half-diagonal, the footprint's reach and the rollout
            sweep = footprint.bounding_radius + abs(command.v) * float(self._steps[-1]) + s.obstacle_margin_m
            reach = np.hypot(self.obstacles[:, HX], self.obstacles[:, HY]) + sweep
            near = np.hypot(self.obstacles[:, CX] - obs.pose[0], self.obstacles[:, CY] - obs.pose[1]) < reach
            if near.any():
                gaps = footprints_gap(placed[:, None], self.obstacles[near][None, :, None])  # (K+1, n)
                if _entering(gaps, s.obstacle_margin_m):
                    return True
        if len(obs.block_ids) and self._closing_on_block(obs, own, placed, carried):
            return True
        if len(obs.others) == 0:
            return False
        others = np.repeat(np.asarray(obs.others, dtype=np.float64)[None], len(self._steps), axis=0)  # (K+1, m, 3)
        standing = others[: self._stop_steps + 1].copy()
        others[..., :2] += self._steps[:, None, None] * np.asarray(obs.others_velocity, dtype=np.float64)[None]
        # Neighbours' blocks, where blocks are observed, are among them (where they are, the check above); else a
        # neighbour is drawn as if it pushed one.
        neighbour = self._bare if len(obs.block_ids) else self._neighbour
        if _entering(footprints_gap(placed[:, None], neighbour.place(others)), s.margin_m):  # (K+1, m)
            return True
        # ... and standing, over the distance to stop in: it may stop at any moment (its own guard brakes it for
        # somebody else), and a car that counts on it driving on would run into it.
        near = placed[: self._stop_steps + 1, None]
        return _entering(footprints_gap(near, neighbour.place(standing)), s.margin_m)

    def _carried(self, obs: Observation) -> float | None:
        """The lateral offset (m) of the block on the bumper: the observed one, else, where blocks are observed,
        that of the block nearest the bumper's centre that touches it (:func:`pushr.models.car.bumper_offset`,
        within ``RIDING_TOL_M`` of flush: a pushing car that the guard, or a stop-and-go tracker, held back
        for a moment has let go of its block by the contact state, and drives it on as soon as it moves)."""
        if obs.lateral_offset is not None or not len(obs.block_ids):
            return obs.lateral_offset
        if obs.block_ids != self._block_ids:
            self._blocks_seen(obs.block_ids)
        offsets = [
            bumper_offset(self.plan.car, obs.pose, xy, side, ahead_m=RIDING_TOL_M)  # touching it
            for xy, side in zip(np.asarray(obs.blocks)[:, :2], self._block_sides, strict=True)
        ]
        seen = [e for e in offsets if e is not None]
        return min(seen, key=abs) if seen else None

    def _closing_on_block(
        self, obs: Observation, own: NDArray[np.float64], placed: NDArray[np.float64], carried: float | None
    ) -> bool:
        """Whether the rollout ``own`` ``(K+1, 3)`` (footprint ``placed`` ``(K+1, nb, 6)``) comes within the
        block margin of a block, the gap closing -- but for a block of its own plan's in front of its bumper."""
        if obs.block_ids != self._block_ids:
            self._blocks_seen(obs.block_ids)
        blocks = np.asarray(obs.blocks, dtype=np.float64)  # (m, 3)
        shapes = self._block_shapes.copy()
        c, si = np.cos(blocks[:, 2]), np.sin(blocks[:, 2])
        shapes[:, CX], shapes[:, CY], shapes[:, COS], shapes[:, SIN] = blocks[:, 0], blocks[:, 1], c, si
        gaps = footprints_gap(placed[:, None], shapes[None, :, None])  # (K+1, m)
        # Its own block ahead of the bumper's plane where the rollout first comes within the margin of it is met
        # (from that step on the rollout, which does not push blocks, would drive through it): the one riding on the
        # bumper now (at the observed offset), or one it has yet to meet near the bumper's centre.  Met farther out,
        # a block swings off the corner into the car's side (the supervisor re-approaches such a block instead).
        near = gaps < self.settings.block_margin_m  # (K+1, m)
        first = np.where(near[1:].any(axis=0), np.argmax(near[1:], axis=0) + 1, 0)  # (m,) the step of meeting
        meeting = own[first]  # (m, 3): the car where it meets each block
        dx, dy = blocks[:, 0] - meeting[:, 0], blocks[:, 1] - meeting[:, 1]
        c, si = np.cos(meeting[:, 2]), np.sin(meeting[:, 2])
        along, lateral = c * dx + si * dy, -si * dx + c * dy
        front = self.plan.car.front
        exempt = (along >= front) & (np.abs(lateral) <= self.settings.meet_within_m)
        if carried is not None:  # riding on the bumper now
            x, y, yaw = obs.pose
            dx, dy = blocks[:, 0] - x, blocks[:, 1] - y
            along, lateral = math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy
            riding = np.abs(lateral - carried) < RIDING_TOL_M
            exempt |= riding & (along >= front) & (np.abs(lateral) < self._block_reach)
        exempt &= self._own_mask
        return _entering(gaps[:, ~exempt], self.settings.block_margin_m)

    def _blocks_seen(self, ids: tuple[str, ...]) -> None:
        """The blocks' shapes, reaches and which are this plan's, for the ids observed (their sizes: the
        plan's)."""
        sides = np.array([self.plan.size_for(b) for b in ids], dtype=np.float64).reshape(-1)
        shapes = np.zeros((len(ids), 6))
        shapes[:, HX] = shapes[:, HY] = 0.5 * sides
        self._block_ids = ids
        self._block_shapes = shapes
        self._block_sides = sides
        self._block_reach = 0.5 * (self.plan.car.width + sides)
        self._own_mask = np.array([b in self._own_blocks for b in ids], dtype=bool).reshape(-1)


def _entering(gaps: NDArray[np.float64], margin: float) -> bool:
    """Whether a gap ``(K+1, m)`` (m, now first) comes within ``margin`` at a later step, smaller than now: the
    footprints close in (a gap that opens, or holds, never stops a car, so a guarded car can always back out)."""
    later = gaps[1:]
    return bool(((later < margin) & (later < gaps[0][None] - 1e-9)).any())


__all__ = ["CollisionGuard", "GuardSettings"]
