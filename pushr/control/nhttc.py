"""NH-TTC local controller: goal seeking with anticipatory collision avoidance (the ``lc`` / ``ta-lc`` baselines).

After Davis, Karamouzas and Guy, "NH-TTC: A gradient-based framework for
generalized anticipatory collision avoidance" (RSS 2020) and its MuSHR port
(prl-mushr/nhttc_ros, ``config/locl_sys.yaml``).  Each call picks ONE constant
control ``u = (v, steer)`` that the robot would hold over a horizon, minimizing

    f(u) = goal(u) + heading(u) + effort(u) + sum_j k (1 / tau_j(u) - 1 / max_ttc)^+

where ``tau_j(u)`` is the time until this robot, driving the exact arc of
``u``, first comes within collision distance of obstacle ``j``: a neighbour
predicted at its measured constant velocity, or one of the robot's own blocks
(robots are modelled as discs along their footprints).  The minimization is an
anytime projected gradient descent on the box of feasible controls, seeded by
a small fixed set of candidates and the previous command.

Unlike the tracking controllers, NH-TTC ignores the plan's timing and path: it
only uses the plan's GOALS (:meth:`Reference.goals`: per block the pre-contact
pose, the contact pose and the delivery pose, plus the end of the backoff that
follows a delivery in the plan) and drives to them in turn (see
:class:`NHTTCController`).

Frames and units (as :mod:`pushr.control.base`): world frame, metres,
seconds, radians, CCW yaw; a pose is the rear-axle centre; ``v`` is the
rear-axle speed (m/s), ``steer`` the front-wheel angle (rad, positive = left).
Cost terms are in seconds (time to go at full speed; TTC penalties).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.control.base import Command, CopyWarmUp, Diagnostics, Observation, Stopwatch
from pushr.control.nhttc_kernel import (
    EFFORT_WEIGHT,
    GOAL_YAW,
    HEADING_WEIGHT,
    MAX_TTC,
    N_SCALARS,
    PREV_STEER,
    PREV_V,
    SMOOTHNESS_WEIGHT,
    SPEED_WEIGHT,
    STEER_MAX,
    TAU_FLOOR,
    TTC_WEIGHT,
    V_MAX,
    WHEELBASE,
    evaluate_candidates,
)
from pushr.control.params import NHTTCParams
from pushr.control.reference import Goal, Reference, push_runs
from pushr.models.car import CarParams
from pushr.models.curves import curve_length, curve_lengths
from pushr.models.pose import wrap_scalar
from pushr.planning.plan import PhaseLimits, RobotPlan

Floats = NDArray[np.float64]  # arrays of float64 (m, s, rad as the docstrings say)

# The role of a goal: Reference.goals() gives pre-contact, contact, delivery per block; a backoff goal follows a
# delivery where the plan backs off from the block.
PRE_CONTACT, CONTACT, DELIVERY, BACKOFF = 0, 1, 2, 3
ROLE_NAMES = ("pre-contact", "contact", "delivery", "backoff")
COST_TERMS = ("goal", "heading", "effort", "ttc", "total")


def footprint_discs(car: CarParams, front_extension: float = 0.0, count: int = 2) -> tuple[NDArray[np.float64], float]:
    """``count`` equal discs along the car that together cover its footprint (extended ``front_extension`` m ahead).

    The footprint ``[-rear_overhang, front + front_extension] x [-width/2, width/2]`` (body frame, m) is
    cut into ``count`` equal slices and each slice gets its circumscribed disc.  Returns the discs'
    centre offsets ahead of the rear axle ``(count,)`` (m) and their common radius (m).  MuSHR with two
    discs: offsets (0.03, 0.25), radius 0.167 (0.184 with a 0.1 m block on the bumper); one disc:
    offset 0.14, radius 0.253.  Two discs overstate the car's half-width by 4 cm, one disc by 13 cm.
    """
    rear, front = -car.rear_overhang, car.front + front_extension
    step = (front - rear) / count
    offsets: NDArray[np.float64] = rear + step * (np.arange(count, dtype=np.float64) + 0.5)
    return offsets, math.hypot(0.5 * step, 0.5 * car.width)


def arc_poses(
    pose: NDArray[np.float64], v: NDArray[np.float64], kappa: NDArray[np.float64], t: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Rear-axle ``x``, ``y`` (m) and yaw (rad, unwrapped) after ``t`` s of constant ``(v, kappa)`` from ``pose``.

    ``pose`` ``(3,)``; ``v`` (m/s), ``kappa`` (1/m) and ``t`` (s) broadcast against each other.  The
    exact arc of :func:`pushr.models.kinematics.arc_step`, inlined without wrapping or stacking (the hot loop).
    """
    s = v * t
    half = 0.5 * s * kappa
    chord = s * np.sinc(half / math.pi)  # numpy's sinc is sin(pi x) / (pi x)
    return pose[0] + chord * np.cos(pose[2] + half), pose[1] + chord * np.sin(pose[2] + half), pose[2] + 2.0 * half


def time_to_collision(x: Floats, y: Floats, obstacles: Floats, radius_sum: Floats, times: Floats) -> Floats:
    """Time to collision ``(N, D)`` (s; inf = none within ``times[-1]``) of N candidate motions with D obstacle discs.

    ``x``, ``y`` ``(N, K, M)``: the centres (m) of this robot's K discs at the sampled ``times`` ``(M,)``
    (s, starting at 0); ``obstacles`` ``(D, M, 2)``: the obstacle discs' centres at the same times;
    ``radius_sum`` ``(D,)``: the centre distance (m, safety margin included) below which an own disc
    and that obstacle disc collide.  Per disc pair, ``tau`` is the first time the distance drops below
    ``radius_sum``, with the gap (distance - radius_sum) interpolated linearly between the last free
    and the first overlapping sample, so that it varies continuously with the motion (a straight
    approach at constant speed gives the exact time).  Discs that overlap at t = 0 give 0 if the
    motion closes the gap over the first sample and inf if it opens it (so a robot can always back
    away).  The result is the minimum over the own discs.
    """
    distance = np.hypot(
        x[:, :, None, :] - obstacles[None, None, :, :, 0], y[:, :, None, :] - obstacles[None, None, :, :, 1]
    )  # (N, K, D, M)
    flat = (distance - radius_sum[None, None, :, None]).reshape(-1, len(times))  # the gap: < 0 where overlapping
    inside = flat < 0.0
    rows = np.arange(len(flat))
    first = np.maximum(inside.argmax(axis=1), 1)  # the first overlapping sample, where it matters
    g_before, g_after = flat[rows, first - 1], flat[rows, first]
    fraction = np.clip(g_before / np.maximum(g_before - g_after, 1e-12), 0.0, 1.0)
    tau = np.where(inside.any(axis=1), times[first - 1] + fraction * (times[first] - times[first - 1]), math.inf)
    # Already overlapping: a collision now if the motion closes the gap, irrelevant if it opens it.
    tau = np.where(inside[:, 0], np.where(flat[:, 1] < flat[:, 0], 0.0, math.inf), tau)
    return tau.reshape(distance.shape[:3]).min(axis=1)


def _backoff_poses(plan: RobotPlan) -> list[tuple[float, float, float] | None]:
    """Per push run (in the order of :meth:`Reference.goals`), the pose ending the backoff right after it, or None."""
    out: list[tuple[float, float, float] | None] = []
    for run in push_runs(plan):
        pose = plan.poses[min(run.backoff_end, len(plan.poses) - 1)]
        out.append((float(pose[0]), float(pose[1]), float(pose[2])) if run.backoff_end > run.end else None)
    return out


@dataclass
class _Problem:
    """Everything one call's cost function needs, fixed for the call (world frame, m, s, rad)."""

    pose: NDArray[np.float64]  # (3,) own measured pose
    role: int  # PRE_CONTACT, CONTACT, DELIVERY or BACKOFF
    goal: tuple[float, float, float]  # the goal pose (rear axle)
    target: NDArray[np.float64]  # (2,) delivery: the block's goal point
    axle_to_block: float  # m: rear axle to the centre of the goal's block flush on the bumper
    turn_radius: float  # m, at the phase's steering limit (the cost-to-go's paths)
    reverse: bool  # the phase allows reversing (box and cost-to-go)
    heading_weight: float  # already ramped by closeness (0 for delivery and backoff goals)
    v_lo: float
    v_hi: float
    steer_limit: float
    prev: NDArray[np.float64]  # (2,) previous command (v, steer)
    disc_offsets: NDArray[np.float64]  # (K,) own disc centres ahead of the rear axle (m)
    obstacle_centres: NDArray[np.float64]  # (D, M, 2) neighbour and block disc centres at the sampled times
    radius_sum: NDArray[np.float64]  # (D,) collision distance per obstacle disc (m), margin included
    disc_starts: NDArray[np.intp]  # (n,) index of each obstacle's first disc (its discs are consecutive)


@dataclass
class _Costs:
    """Cost terms (s) of a batch of N candidate controls, each ``(N,)``; ``tau_min`` in s (inf = no collision)."""

    total: NDArray[np.float64]
    goal: NDArray[np.float64]
    heading: NDArray[np.float64]
    effort: NDArray[np.float64]
    ttc: NDArray[np.float64]
    tau_min: NDArray[np.float64]

    def terms(self, i: int) -> dict[str, float]:
        return {name: float(getattr(self, name)[i]) for name in COST_TERMS}

    def row(self, i: int) -> _Costs:
        """Candidate ``i`` alone, as a batch of one."""
        k = slice(i, i + 1)
        return _Costs(self.total[k], self.goal[k], self.heading[k], self.effort[k], self.ttc[k], self.tau_min[k])


class NHTTCController(CopyWarmUp):
    """The NH-TTC local controller for one robot (``name`` = ``"nhttc"``).

    Goals.  Per block, ``Reference(plan).goals()``: the pre-contact pose (0.5 m behind the contact
    pose), the contact pose and the delivery pose; then, where the plan backs off after the delivery
    (a ``backoff`` run right after the push), the pose ending that backoff.  They are worked through
    in order; after the last one the controller stops (status ``"done"``).  A goal is reached when

    - pre-contact: the rear axle is within ``position_tolerance`` and the heading within
      ``heading_tolerance`` of the pose;
    - contact: the rear axle is within ``position_tolerance``, or beyond the pose's normal line (the
      robot is past it; pushing starts either way, and the miss is recorded in ``misses``);
    - delivery: the block point (rear axle + ``plan.axle_to_block_for(block)`` ahead) is within
      ``delivery_precision`` of the delivery pose's block point, or that goal point is behind the
      block point (pushing is forward only, so it cannot get closer); farther than
      ``delivery_tolerance`` is recorded in ``misses``.  The block is then assumed to rest there;
    - backoff: the rear axle is within ``backoff_tolerance``.

    Goal cost ("goal progress"), in seconds at full speed.  For the pre-contact, contact and backoff
    poses: the length of the shortest Reeds-Shepp path (Dubins where the phase forbids reversing) at
    the phase's minimum turning radius from where ``u`` puts the robot after ``goal_horizon`` to the
    goal pose (:func:`pushr.models.curves.curve_length`, OMPL), divided by the speed.  This exact cost-to-go
    stands in for the upstream carrot goal.  A carrot (a point on the goal's heading line behind the
    goal, sliding onto the goal as the robot approaches: ``carrot_goal_ratio`` times the robot's
    distance to it) with a distance cost, or with an added turning charge, failed from 3 to 4 of 9
    hand-picked starts with a one-constant-control choice: it stalled where the carrot fell inside
    the turning circle (every constant control moves away from it), reversed into the goal with the
    heading flipped, or passed it outside the tolerance.  Following the exact cost-to-go reached the
    pose from all 9 and from 80 random starts 0.5 to 3 m away at any heading (it decreases by the
    distance driven along the first segment of the shortest path, the most any control can achieve;
    obstacles on that path can still stall it, see below).  For the push the goal
    cost is the straight-line distance from the block point after the horizon to the block's goal
    point: only that position is checked, and a pose cost-to-go at the push turning radius would
    demand loops for centimetre misalignments.  Within the stable set of steering this drives the
    block point straight at its goal.

    TTC.  Cars are ``discs_per_car`` discs each (:func:`footprint_discs`; this robot's discs include
    the block from the contact run-in on).  Neighbours (``obs.others`` with ``obs.others_velocity``)
    are bare cars moving at constant velocity; blocks are static.  For every candidate, own disc and
    obstacle disc, the centre distance is sampled every ``ttc_dt`` over ``[0, max_ttc]`` with this
    robot on the exact arc of ``u`` (:func:`time_to_collision`); an obstacle's ``tau`` is the earliest
    over its discs.  The cost is ``k (1/max(tau, tau_floor) - 1/max_ttc)`` when ``tau < max_ttc``,
    else 0: the paper's ``k / tau``, shifted to be continuous where a collision enters the horizon.
    As any such local controller, it can stall where an obstacle (another robot, or a block)
    lies on the shortest path to its goal, e.g. when it starts beyond its own block.

    Optimizer.  The box is ``[v_lo, speed] x [-steer_limit, steer_limit]``: ``v_lo = -speed`` where
    the goal's phase allows reversing (``plan.limits``), else 0 (always 0 while pushing);
    ``steer_limit`` is the phase's limit (``plan.limits["push"].steer_limit``, the stable set, while
    pushing).  The fixed candidates (the previous command, stop, ``grid_steers`` steering values at
    full and half speed forward, and in reverse where allowed) are evaluated in one batch; the best
    seeds a projected gradient descent in normalized coordinates (speed / v_max, steer / steer_max)
    with forward-difference gradients.  Each iteration evaluates three steps (alpha, alpha/3,
    alpha/9) along the projected negative gradient, with their finite-difference points, in one
    batch; it moves to the best step if that lowers the cost, and alpha never grows (alpha/27 after a
    failed iteration).  It stops after ``max_iterations``, at ``time_budget_ms``, at a stationary
    point or when ``alpha < min_step``, keeping the best control found (anytime).

    ``diagnostics``: ``solve_ms``; ``status`` "ok", "stopped" (goals remain but the chosen speed is
    0, e.g. yielding) or "done"; ``cost_terms`` goal, heading, effort, ttc, total (s); ``extra``
    goal index and role, ``tau_min`` (s, inf = no predicted collision), iterations, evaluations.
    """

    name = "nhttc"

    def __init__(self, plan: RobotPlan, params: NHTTCParams | None = None) -> None:
        self.plan = plan
        self.params = params if params is not None else NHTTCParams()
        self.car = plan.car
        self.reference = Reference(plan)
        self.goals: list[Goal] = []
        self.roles: list[int] = []  # PRE_CONTACT, CONTACT, DELIVERY or BACKOFF per goal
        self._group: list[int] = []  # index of the push (block triple) each goal belongs to
        triples = self.reference.goals()
        backoffs = _backoff_poses(plan)
        for j in range(len(triples) // 3):
            self.goals += triples[3 * j : 3 * j + 3]
            self.roles += [PRE_CONTACT, CONTACT, DELIVERY]
            self._group += [j] * 3
            backoff = backoffs[j]
            if backoff is not None:
                self.goals.append(Goal("backoff", backoff, triples[3 * j].block))
                self.roles.append(BACKOFF)
                self._group.append(j)
        self.goal_index = 0
        self.diagnostics = Diagnostics()
        self.misses: list[dict[str, Any]] = []  # goals accepted outside their tolerance: role, goal_index, error_m
        p = self.params
        self._v_max = min(p.speed, self.car.v_max)
        block_size = plan.largest_block  # the loaded footprint covers the largest of the plan's blocks
        if block_size <= 0.0:  # a block offset inside the car: fall back to the default 0.1 m cube
            block_size = 0.1
        self._bare_discs = footprint_discs(self.car, 0.0, p.discs_per_car)
        self._loaded_discs = footprint_discs(self.car, block_size, p.discs_per_car)
        self._block_radius: dict[str, float] = {}  # per block key: a disc covering the cube in any orientation
        n_samples = max(2, math.ceil(p.max_ttc / p.ttc_dt - 1e-9))
        self._times = np.linspace(0.0, p.max_ttc, n_samples + 1)  # (M,) sampled collision times (s)
        # Column 0 of every arc evaluation: where the goal cost is measured.
        self._arc_times = np.concatenate([[p.goal_horizon], self._times])
        self._prev = Command(0.0, 0.0)
        self._grids: dict[tuple[float, float, float], NDArray[np.float64]] = {}  # _seeds' grids per box
        self._scalars = np.zeros(N_SCALARS)  # the kernel's fixed scalars; goal yaw, heading weight, prev per call
        fixed = {
            WHEELBASE: self.car.wheelbase,
            V_MAX: self._v_max,
            STEER_MAX: self.car.steer_max,
            EFFORT_WEIGHT: p.effort_weight,
            SMOOTHNESS_WEIGHT: p.smoothness_weight,
            SPEED_WEIGHT: p.speed_weight,
            TTC_WEIGHT: p.ttc_weight,
            TAU_FLOOR: p.tau_floor,
            MAX_TTC: p.max_ttc,
        }
        for index, value in fixed.items():
            self._scalars[index] = value
        # Blocks to avoid: a key per push (the block id, or the push's index when the plan has no ids) and
        # the block's last known centre (at first: contact pose + block offset).
        self._keys: list[str] = []
        self._blocks: dict[str, NDArray[np.float64]] = {}
        for j in range(len(triples) // 3):
            block = triples[3 * j].block
            key = block if block is not None else f"#{j}"
            self._keys.append(key)
            if key not in self._blocks:
                cx, cy, cyaw = triples[3 * j + 1].pose
                off = plan.axle_to_block_for(block)
                self._blocks[key] = np.array([cx + off * math.cos(cyaw), cy + off * math.sin(cyaw)])
                size = plan.size_for(block)
                self._block_radius[key] = (size if size > 0.0 else 0.1) / math.sqrt(2.0)
        # OMPL's state spaces are created lazily; create them now so the first call is not slow.
        for goal in self.goals:
            lim = self._limits(goal)
            curve_length((0.0, 0.0, 0.0), goal.pose, self._turn_radius(lim), lim.reverse)

    # ---- the Controller protocol ----------------------------------------------------------------------
    def __call__(self, obs: Observation) -> Command:
        watch = Stopwatch()
        pose = np.asarray(obs.pose, dtype=float).reshape(3)
        self._advance(pose)
        if self.done:
            self._prev = Command(0.0, 0.0)
            extra = {
                "goal_index": self.goal_index,
                "goal_role": "done",
                "n_goals": len(self.goals),
                "tau_min": math.inf,
                "iterations": 0,
                "evaluations": 0,
            }
            self.diagnostics = Diagnostics(watch.ms(), "done", dict.fromkeys(COST_TERMS, 0.0), extra)
            return self._prev
        problem = self._problem(pose, obs)
        z, costs, iterations, evaluations = self._optimize(problem, watch)
        v = float(np.clip(z[0] * self._v_max, problem.v_lo, problem.v_hi))
        steer = float(np.clip(z[1] * self.car.steer_max, -problem.steer_limit, problem.steer_limit))
        cmd = Command(v, steer)
        self._prev = cmd
        self.diagnostics = Diagnostics(
            watch.ms(),
            "stopped" if abs(v) < 1e-3 else "ok",
            costs.terms(0),
            {
                "goal_index": self.goal_index,
                "goal_role": ROLE_NAMES[problem.role],
                "n_goals": len(self.goals),
                "tau_min": float(costs.tau_min[0]),
                "iterations": iterations,
                "evaluations": evaluations,
            },
        )
        return cmd

    @property
    def done(self) -> bool:
        """Whether every goal has been reached."""
        return self.goal_index >= len(self.goals)

    # ---- goal logic ------------------------------------------------------------------------------------
    def _limits(self, goal: Goal) -> PhaseLimits:
        lim = self.plan.limits.get(goal.phase)
        if lim is None:  # a plan without this phase's limits: the car's own
            pushing = goal.phase == "push"
            return PhaseLimits(self.car.steer_push if pushing else self.car.steer_max, not pushing)
        return lim

    def _turn_radius(self, lim: PhaseLimits) -> float:
        return self.car.wheelbase / math.tan(min(lim.steer_limit, self.car.steer_max))

    def _next_goal(self, error: float | None = None) -> None:
        """Advance to the next goal; ``error`` (m) when the goal was accepted outside its tolerance."""
        if error is not None:
            self.misses.append(
                {"role": ROLE_NAMES[self.roles[self.goal_index]], "goal_index": self.goal_index, "error_m": error}
            )
        self.goal_index += 1

    def _advance(self, pose: NDArray[np.float64]) -> None:
        """Move past every goal the robot has reached (or can no longer get closer to) at ``pose``."""
        p = self.params
        while not self.done:
            goal = self.goals[self.goal_index]
            role = self.roles[self.goal_index]
            gx, gy, gyaw = goal.pose
            h = np.array([math.cos(gyaw), math.sin(gyaw)])
            rel = pose[:2] - np.array([gx, gy])
            dist = float(np.hypot(*rel))
            if role == PRE_CONTACT:
                if dist < p.position_tolerance and abs(wrap_scalar(float(pose[2]) - gyaw)) < p.heading_tolerance:
                    self._next_goal()
                    continue
                return
            if role == CONTACT:
                if dist < p.position_tolerance or float(rel @ h) > 0.0:
                    self._next_goal(None if dist < p.position_tolerance else dist)
                    continue
                return
            if role == BACKOFF:
                if dist < p.backoff_tolerance:
                    self._next_goal()
                    continue
                return
            heading = np.array([math.cos(pose[2]), math.sin(pose[2])])
            offset = self.plan.axle_to_block_for(goal.block)
            block = pose[:2] + offset * heading
            target = np.array([gx, gy]) + offset * h
            error = float(np.hypot(*(target - block)))
            if error < p.delivery_precision or float((target - block) @ heading) < 0.0:
                self._blocks[self._keys[self._group[self.goal_index]]] = block  # where the block is left
                self._next_goal(None if error < p.delivery_tolerance else error)
                continue
            return

    def _problem(self, pose: NDArray[np.float64], obs: Observation) -> _Problem:
        """The cost function's data for this call: goal, box, obstacles."""
        p = self.params
        goal = self.goals[self.goal_index]
        role = self.roles[self.goal_index]
        lim = self._limits(goal)
        gx, gy, gyaw = goal.pose
        axle_to_block = self.plan.axle_to_block_for(goal.block)
        pushing = role == DELIVERY
        dist = math.hypot(pose[0] - gx, pose[1] - gy)
        closeness = min(max(1.0 - dist / p.heading_radius, 0.0), 1.0)
        steer_limit = min(lim.steer_limit, self.car.steer_max)
        loaded = role in (CONTACT, DELIVERY) or pushing
        disc_offsets, own_radius = self._loaded_discs if loaded else self._bare_discs

        centres: list[NDArray[np.float64]] = []  # (D_i, M, 2) blocks of obstacle discs
        radii: list[float] = []
        n_discs: list[int] = []  # discs per obstacle
        others = np.asarray(obs.others, dtype=float).reshape(-1, 3)
        if len(others):
            velocity = np.asarray(obs.others_velocity, dtype=float).reshape(-1, 2)
            if len(velocity) != len(others):  # no usable velocities: predict them standing still
                velocity = np.zeros((len(others), 2))
            offsets, radius = self._bare_discs  # neighbours: bare cars (whether they push is unknown)
            heading = np.stack([np.cos(others[:, 2]), np.sin(others[:, 2])], axis=-1)
            start = others[:, None, :2] + offsets[None, :, None] * heading[:, None, :]  # (n, K, 2)
            moving = start[:, :, None, :] + velocity[:, None, None, :] * self._times[None, None, :, None]
            centres.append(moving.reshape(-1, len(self._times), 2))
            radii += [own_radius + radius + p.safety_radius] * moving.shape[0] * moving.shape[1]
            n_discs += [len(offsets)] * len(others)
        if p.avoid_blocks:
            current = self._keys[self._group[self.goal_index]]
            # The block being handled is avoided while far from its pre-contact pose and after its delivery.
            avoid_current = role == BACKOFF or (role == PRE_CONTACT and dist > p.block_release)
            static = [key for key in self._blocks if key != current or avoid_current]
            if static:
                xy = np.array([self._blocks[key] for key in static])
                centres.append(np.broadcast_to(xy[:, None, :], (len(xy), len(self._times), 2)))
                radii += [own_radius + self._block_radius[key] + p.block_clearance for key in static]
                n_discs += [1] * len(xy)
        return _Problem(
            pose=pose,
            role=role,
            goal=(gx, gy, gyaw),
            target=np.array([gx, gy]) + axle_to_block * np.array([math.cos(gyaw), math.sin(gyaw)]),
            axle_to_block=axle_to_block,
            turn_radius=self._turn_radius(lim),
            reverse=lim.reverse and not pushing,
            heading_weight=0.0 if role in (DELIVERY, BACKOFF) else p.heading_weight * closeness,
            v_lo=-self._v_max if lim.reverse and not pushing else 0.0,
            v_hi=self._v_max,
            steer_limit=steer_limit,
            prev=np.array([self._prev.v, self._prev.steer]),
            disc_offsets=disc_offsets,
            obstacle_centres=np.concatenate(centres) if centres else np.zeros((0, len(self._times), 2)),
            radius_sum=np.array(radii),
            disc_starts=np.cumsum([0, *n_discs[:-1]]).astype(np.intp),
        )

    # ---- cost ------------------------------------------------------------------------------------------
    def _evaluate(self, problem: _Problem, u: NDArray[np.float64]) -> _Costs:
        """Costs (s) of candidate controls ``u`` ``(N, 2)`` (m/s, rad), vectorized over candidates, obstacles, times.

        The arcs, heading, effort and TTC terms come from the compiled kernel
        (:func:`pushr.control.nhttc_kernel.evaluate_candidates`, the same arithmetic as :func:`arc_poses` and
        :func:`time_to_collision`); the goal term from the pose after the goal horizon.
        """
        u = np.ascontiguousarray(u, dtype=np.float64)
        out = np.empty((7, len(u)))
        scalars = self._scalars
        scalars[GOAL_YAW] = problem.goal[2]
        scalars[HEADING_WEIGHT] = problem.heading_weight
        scalars[PREV_V], scalars[PREV_STEER] = problem.prev
        evaluate_candidates(
            problem.pose,
            u,
            scalars,
            self._arc_times,
            problem.disc_offsets,
            problem.obstacle_centres,
            problem.radius_sum,
            problem.disc_starts,
            out,
        )
        x, y, yaw, heading, effort, ttc, tau_min = out
        if problem.role == DELIVERY:
            offset = problem.axle_to_block
            bx, by = x + offset * np.cos(yaw), y + offset * np.sin(yaw)
            goal = np.hypot(bx - problem.target[0], by - problem.target[1]) / self._v_max
        else:
            # The exact cost-to-go; OMPL takes one pose at a time (about 3-5 microseconds each).
            goal = curve_lengths(out[:3].T, problem.goal, problem.turn_radius, problem.reverse) / self._v_max
        return _Costs(goal + heading + effort + ttc, goal, heading, effort, ttc, tau_min)

    # ---- optimizer -----------------------------------------------------------------------------------------
    def _seeds(self, problem: _Problem) -> NDArray[np.float64]:
        """The fixed candidates ``(N, 2)`` (m/s, rad): previous command, stop, a steering grid at a few speeds."""
        key = (problem.steer_limit, problem.v_lo, problem.v_hi)
        grid = self._grids.get(key)
        if grid is None:  # a handful of boxes per plan: built once each
            steers = np.linspace(-problem.steer_limit, problem.steer_limit, self.params.grid_steers)
            speeds = [problem.v_hi, 0.5 * problem.v_hi]
            if problem.v_lo < 0.0:
                speeds += [problem.v_lo, 0.5 * problem.v_lo]
            grid = self._grids[key] = np.array([(0.0, 0.0)] + [(sp, st) for sp in speeds for st in steers])
        prev_v = min(max(float(problem.prev[0]), problem.v_lo), problem.v_hi)
        prev_steer = min(max(float(problem.prev[1]), -problem.steer_limit), problem.steer_limit)
        seeds = [np.array([[prev_v, prev_steer]]), grid]  # the grid's first row: stop
        return np.vstack(seeds)

    def _optimize(self, problem: _Problem, watch: Stopwatch) -> tuple[NDArray[np.float64], _Costs, int, int]:
        """Anytime projected gradient descent from the best fixed candidate.

        Returns the best normalized control ``z`` (speed / v_max, steer / steer_max), its costs (a batch
        of one), the number of iterations and of candidate evaluations.  The two-dimensional bookkeeping
        is done on Python floats (numpy's per-call overhead on 2-vectors was a third of a call's time);
        forward differences step ``fd_step`` (backward at the upper bound, 0 only where the box is a single value).
        """
        p = self.params
        v_scale, s_scale = self._v_max, self.car.steer_max
        lo = (problem.v_lo / v_scale, -problem.steer_limit / s_scale)
        hi = (problem.v_hi / v_scale, problem.steer_limit / s_scale)
        delta = p.fd_step

        def clip(value: float, axis: int) -> float:
            return min(max(value, lo[axis]), hi[axis])

        def fd_points(z0: float, z1: float) -> tuple[list[tuple[float, float]], tuple[float, float]]:
            """The two forward-difference points around ``(z0, z1)`` in the box, and their signed steps."""
            a = clip(z0 + (delta if z0 + delta <= hi[0] else -delta), 0)
            b = clip(z1 + (delta if z1 + delta <= hi[1] else -delta), 1)
            return [(a, z1), (z0, b)], (a - z0, b - z1)

        def gradient(values: list[float], value: float, steps: tuple[float, float]) -> tuple[float, float]:
            return (
                (values[0] - value) / steps[0] if steps[0] != 0.0 else 0.0,
                (values[1] - value) / steps[1] if steps[1] != 0.0 else 0.0,
            )

        def evaluate(points: list[tuple[float, float]]) -> _Costs:
            return self._evaluate(problem, np.array(points) * (v_scale, s_scale))

        seeds = self._seeds(problem)
        costs = self._evaluate(problem, seeds)
        evaluations = len(seeds)
        i = int(np.argmin(costs.total))
        z0, z1 = clip(float(seeds[i, 0]) / v_scale, 0), clip(float(seeds[i, 1]) / s_scale, 1)
        value = float(costs.total[i])
        best = costs.row(i)
        grad: tuple[float, float] | None = None
        alpha = p.initial_step
        iterations = 0
        while iterations < p.max_iterations and alpha >= p.min_step and watch.ms() < p.time_budget_ms:
            iterations += 1
            if grad is None:
                points, step = fd_points(z0, z1)
                grad = gradient(evaluate(points).total.tolist(), value, step)
                evaluations += 2
            # Project the descent direction onto the box: drop components pushing against an active bound.
            d0, d1 = -grad[0], -grad[1]
            if (z0 <= lo[0] + 1e-12 and d0 < 0.0) or (z0 >= hi[0] - 1e-12 and d0 > 0.0):
                d0 = 0.0
            if (z1 <= lo[1] + 1e-12 and d1 < 0.0) or (z1 >= hi[1] - 1e-12 and d1 > 0.0):
                d1 = 0.0
            norm = math.hypot(d0, d1)
            if norm < 1e-12:
                break  # a (box-constrained) stationary point
            u0, u1 = d0 / norm, d1 / norm
            steps = (alpha * 1.0, alpha * (1.0 / 3.0), alpha * (1.0 / 9.0))
            trials = [(clip(z0 + h * u0, 0), clip(z1 + h * u1, 1)) for h in steps]
            fds = [fd_points(t0, t1) for t0, t1 in trials]
            batch = evaluate(trials + [q for points, _ in fds for q in points])
            evaluations += 9
            totals = batch.total.tolist()
            k = min(range(3), key=totals.__getitem__)  # the first minimum, as argmin
            if totals[k] < value - 1e-12:
                (z0, z1), value, best = trials[k], totals[k], batch.row(k)
                grad = gradient(totals[3 + 2 * k : 5 + 2 * k], value, fds[k][1])
                alpha = steps[k]  # the step size never grows
            else:
                alpha = steps[-1] / 3.0
        return np.array([z0, z1]), best, iterations, evaluations
