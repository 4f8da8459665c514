"""The supervisor: closes the loop on the blocks, between the plan and the controllers (docs/recovery.md).

The plan is made once; the controllers track it.  The supervisor watches, at every control period, what the
plan assumed against what motion capture (or the simulator) observes, and repairs the plan when it no longer
holds.  The same object runs in simulation (:func:`pushr.sim.executor.execute`) and in the lab
(:mod:`hardware_io.lab`): it is given the time since the plan's publication, the robots' measured poses and the
blocks' observed poses, and it answers with the robots whose plan changes now.

What it watches (:class:`RecoverySettings` holds the thresholds):

- each push, while the plan's clock says the robot pushes: the block on the bumper (in the car frame: at
  ``axle_to_block`` ahead, within the bumper's width).  A block off the bumper for ``lost_after_s`` is *lost*;
  a block on it but ``off_path_m`` to the side of the bumper's centre is *off its path* (with at least
  ``min_correction_m`` of the push left to correct it in);
- each push's end: when the robot has stopped at the push's last pose (or ``arrival_grace_s`` after the plan
  said so), the block must be within ``deliver_tol_m`` of its goal -- a push ends when the observed block reaches its
  goal, not when the plan's clock says so -- else it is *missed*;
- each delivered block: one moved ``knocked_m`` from where it was delivered and off its goal was *knocked away*;
- each robot's progress: one farther than ``behind_m`` from where its plan says it should be, for
  ``behind_s``, is *behind schedule*.

A repair (:func:`pushr.planning.repair.repair`) re-plans from the current state: the robot whose block is in
trouble re-approaches it where it now lies (or, its block still on the bumper, continues the push to the pose
that puts the block on its goal); the others keep their plans where no conflict arises; where no such plan
exists, every robot's remaining work is re-planned jointly, and where that fails too, with the remaining blocks
assigned anew (ECBS-TA).  The new plans start now (their ``t = 0`` is the
repair's time), and each new controller is made by the same factory as the first ones and told the time since
its own plan's start (:class:`Rebased`): controllers never know a repair happened, and the cars are not stopped.
Each repair is recorded (:class:`Repair`): its time, cause, robots and blocks, scope, planning time, outcome.

Frames and units: world frame, metres, seconds, radians; poses rear-axle ``(x, y, yaw)``, blocks' centres.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.assignment.solve import AssignmentError, AssignmentTimeout
from pushr.control.base import Command, Controller, Diagnostics, Observation
from pushr.control.reference import PushSegment, push_runs
from pushr.models.car import bumper_offset
from pushr.models.scenario import Scenario
from pushr.planning.clcbs import PlanningFailed
from pushr.planning.kernels import load_kernels
from pushr.planning.model import PlannerConfig
from pushr.planning.plan import RobotPlan
from pushr.planning.repair import KeptPlan, RobotWork, WorkState, reassigned, repair
from pushr.planning.timing import FINISH_SETTLE_S, time_limit

LAG_WINDOW_S = 6.0  # s behind its plan's clock a kept robot is looked for on its plan
CAUSES = ("block_lost", "block_off_path", "block_missed", "block_knocked", "behind_schedule", "block_delivered")


@dataclass(frozen=True)
class RecoverySettings:
    """The supervisor's thresholds (m, s) and limits."""

    lost_after_s: float = 0.5  # s a block is off the bumper during a planned push before it counts as lost
    off_path_m: float = 0.025  # m: a block on the bumper this far from its centre is off the plan's block path
    near_m: float = 0.1  # m: a block this close to a car's body makes its re-approach start by backing straight away
    edge_m: float = 0.1  # m: a block this far from the bumper's centre is near its end: re-approached, not pushed
    # on (a turn would swing it off the corner into the car's side)
    min_correction_m: float = 0.5  # m of push left, at least, to re-plan a push for a block off its path
    deliver_tol_m: float = 0.049  # m: a block farther than this from its goal after its push is pushed again
    reached_m: float = 0.02  # m: a block this close to its goal mid-push is delivered there ...
    receding_m: float = 0.005  # ... as is one within ``deliver_tol_m`` that has moved this much away from its goal
    overshoot_m: float = 0.03  # m: a block on the bumper near its push's end this much farther from its goal than
    # it came has been pushed past it: the push is judged (missed) at once, not pushed on out of reach
    early_m: float = 0.05  # m more of its push a plan has left than the block's distance to its goal: the plan
    # would push it past its goal, so it is delivered (or judged) early
    arrival_grace_s: float = 1.5  # s after a push's planned end at which it is judged even if the car is late
    arrival_m: float = 0.08  # m: a car this close to its push's last pose ...
    still_m: float = 0.01  # ... that moved less than this in the last ``still_s`` has arrived
    still_s: float = 0.3
    knocked_m: float = 0.05  # m a delivered block may move before it counts as knocked away
    behind_m: float = 0.4  # m from its plan's pose ...
    behind_s: float = 1.0  # ... for this long: behind schedule
    cooldown_s: float = 1.0  # s after a repair of a robot before another (doubling while the same cause repeats)
    max_repairs: int = 20  # per trial
    max_per_block: int = 4  # re-pushes (a block lost, missed or knocked away) per block ...
    max_unplanned: int = 3  # ... and repairs of one of them that found no plan: then, if within ``leave_within_m``
    leave_within_m: float = 0.1  # of its goal, it is left where it lies and its robot goes on with its other
    # blocks (a block by a wall whose re-push has no room to turn in would otherwise hold them up for good)
    max_corrections: int = 8  # ... and pushes re-planned for a block off its path
    planning_time_limit: float = 1.5  # s per repair (all its attempts): a plan found later comes too late
    run_in_m: float = 0.3  # m: a re-approach's straight run-in to contact (the first plan's 0.5 m needs more room)
    reassign: bool = True  # where a joint repair finds no plan, assign the remaining blocks anew (ECBS-TA)
    max_expansions: int = 800  # per low-level search of a repair: where there is a plan, it is found well within
    push_steer_factor: float = 1.25  # x the planner's pushing limit a repaired push may turn at ...
    slip_factor: float = 0.85  # ... times this for every time its block slid off its path (the friction is lower
    loss_factor: float = 0.6  # than planned for) and this for every time it was lost: pushes that turn less
    short_run_in_m: float = 0.1  # m: the run-in where the longer one's pre-contact pose is outside the arena
    off_axis_deg: tuple[float, ...] = (10.0, 20.0, 30.0)  # degrees off the straight push a re-push may turn where
    # the straight one has no room even with the short run-in (the car would stand outside the arena) ...
    off_axis_residual_m: float = 0.03  # ... as long as it brings the block this close to its goal (the nearest
    # point of its line)

    def planner(self, config: PlannerConfig) -> PlannerConfig:
        """The trial's planner settings as a repair uses them."""
        return replace(
            config,
            steer_push=self.push_steer_factor * config.push_steer,
            run_in=self.run_in_m,
            max_expansions=self.max_expansions,
            clearance_expansions=min(config.clearance_expansions, self.max_expansions),
        )


@dataclass(frozen=True)
class Repair:
    """One repair: ``time`` (s since the first plan's publication), ``cause`` (:data:`CAUSES`), the robots and
    blocks it was for, ``replanned`` (the robots that got a new plan), ``scope`` (``robots``: only those;
    ``joint``: every robot with work left but those pushing; ``reassigned``: those, their blocks assigned anew by
    ECBS-TA), ``planning_s``, ``ok`` (False: no plan was found, ``detail`` why;
    the old plans stay -- but a robot whose missed block its plan would push on stands still: ``replanned`` names
    it, its new plan a wait), and the new plans (not in :meth:`as_dict`)."""

    time: float
    cause: str
    robots: tuple[str, ...]
    blocks: tuple[str, ...]
    replanned: tuple[str, ...]
    scope: str
    planning_s: float
    ok: bool
    detail: str = ""
    plans: Mapping[str, RobotPlan] = field(default_factory=dict, compare=False, repr=False)

    def as_dict(self) -> dict[str, Any]:
        """The JSON record (``pushr run --json``'s ``repairs``, the store's ``repairs`` column)."""
        return {
            "time_s": round(self.time, 3),
            "cause": self.cause,
            "robots": list(self.robots),
            "blocks": list(self.blocks),
            "replanned": list(self.replanned),
            "scope": self.scope,
            "planning_s": round(self.planning_s, 4),
            "ok": self.ok,
            "detail": self.detail,
        }


class Rebased:
    """A controller of a plan that starts ``t0`` s after the first plan's publication: it is told the time since
    its own plan's start, and is otherwise the wrapped controller."""

    def __init__(self, controller: Controller, t0: float) -> None:
        self.controller = controller
        self.t0 = float(t0)
        self.name = controller.name

        self.diagnostics: Diagnostics = controller.diagnostics

    def __call__(self, obs: Observation) -> Command:
        command = self.controller(replace(obs, t=obs.t - self.t0))
        self.diagnostics = self.controller.diagnostics  # a controller may make a new one per call
        return command


@dataclass
class _Robot:
    plan: RobotPlan
    t0: float
    pushes: list[PushSegment]
    behind_since: float | None = None
    next_repair: float = 0.0  # s: no repair for ``last_cause`` before (the doubled cooldown)
    last_repair: float = -math.inf  # s: the last repair (or failed one) of this robot
    last_cause: str = ""
    cooldown: float = 0.0
    judged: set[int] = field(default_factory=set)  # pushes (indices into ``pushes``) judged at their end
    closest: dict[int, float] = field(default_factory=dict)  # per push: the block's closest approach to its goal (m)
    repush: list[str] = field(default_factory=list)  # blocks to re-approach before the rest of the plan
    retry_cause: str = "block_missed"  # why the first of them is re-pushed


class Supervisor:
    """Watches a trial and repairs its plan (module docstring).

    ``scenario``: the trial's scenario (its robots' starts as planned from; blocks' goals and sizes);
    ``plans``: the first plan's robot plans, in the scenario's robot order; ``make``: the controller factory,
    a plan -> its controller (the trial's own); ``limit``: the trial's time limit (s), extended by repairs
    (:attr:`time_limit`)."""

    def __init__(
        self,
        scenario: Scenario,
        plans: Sequence[RobotPlan],
        config: PlannerConfig,
        make: Callable[[RobotPlan], Controller],
        limit: float,
        settings: RecoverySettings | None = None,
    ) -> None:
        # The planner's compiled kernels are loaded now, not on the first repair's clock: a process that has not
        # planned yet (a worker given a shared plan) would spend a second of the repair's budget loading them.
        load_kernels()
        self.scenario = scenario
        self.config = config
        self.settings = settings or RecoverySettings()
        self.repair_config = self.settings.planner(config)
        self.make = make
        self.time_limit = float(limit)
        self.robots = [_Robot(p, 0.0, push_runs(p)) for p in plans]
        self.first_plans = list(plans)
        self.ids = [p.robot for p in plans]
        self.block_ids = [b.id for b in scenario.blocks]
        self.goals = np.array([b.goal for b in scenario.blocks], dtype=float).reshape(-1, 2)
        self.sizes = {b.id: b.size for b in scenario.blocks}
        self.delivered: dict[str, NDArray[np.float64]] = {}  # block -> where it was delivered
        self.off_bumper_since: dict[str, float] = {}
        self.attempts: dict[str, int] = {}  # re-pushes per block
        self.corrections: dict[str, int] = {}  # pushes re-planned per block for being off its path
        self.losses: dict[str, int] = {}  # times each block was lost from a bumper
        self.out_of_reach: dict[str, int] = {}  # times a push-on of each block off its path was out of reach
        self.push_headings: dict[str, float] = {}  # block -> the off-axis heading (rad) of its re-push
        self.off_axis_tried: dict[str, int] = {}  # block -> off-axis headings tried for its re-push now
        self.unplanned: dict[str, int] = {}  # block -> repairs of its re-push now that found no plan
        self.owner = {seg.block: i for i, r in enumerate(self.robots) for seg in r.pushes if seg.block is not None}
        self.repairs: list[Repair] = []
        self._history: list[tuple[float, NDArray[np.float64]]] = []  # (t, robot poses) over the last still_s

    # ---- what the executor reads ----------------------------------------------------------------
    def finish_times(self) -> list[float]:
        """Per robot: when its current plan is over (its end + the settling time), s since the first plan -- and
        not before its cooldown is over while one of its pushes is still to be judged (a push ends when the
        observed block reaches its goal, not when the plan's clock says so)."""
        out = []
        for r in self.robots:
            end = r.t0 + r.plan.duration + FINISH_SETTLE_S
            pending = bool(r.repush) or any(
                seg.block is not None and k not in r.judged for k, seg in enumerate(r.pushes)
            )
            out.append(max(end, r.next_repair + 0.5) if pending else end)
        return out

    def plan_history(self) -> list[tuple[float, str, RobotPlan]]:
        """(start time s, robot, plan) of every plan a robot was given, the first ones at t = 0."""
        first = [(0.0, robot, plan) for robot, plan in zip(self.ids, self.first_plans, strict=True)]
        later = [(rep.time, robot, plan) for rep in self.repairs for robot, plan in rep.plans.items()]
        return first + later

    # ---- the check ------------------------------------------------------------------------------
    def __call__(
        self, t: float, robot_poses: NDArray[np.float64], block_poses: NDArray[np.float64]
    ) -> dict[int, Controller]:
        """Check the trial at ``t`` (s) from the measured robot poses ``(n, 3)`` and block poses ``(m, 3)``;
        the controllers to switch to now, by robot index (empty: the plans hold)."""
        if sum(rep.cause != "block_delivered" for rep in self.repairs) >= self.settings.max_repairs:
            return {}
        self._history.append((t, robot_poses.copy()))
        while len(self._history) > 1 and self._history[1][0] <= t - self.settings.still_s:
            self._history.pop(0)
        trouble = self._trouble(t, robot_poses, block_poses)
        if trouble is None:
            return {}
        cause, robot, block = trouble
        return self._repair(t, cause, robot, block, robot_poses, block_poses)

    def _on_bumper(self, pose: NDArray[np.float64], block: str, xy: NDArray[np.float64]) -> tuple[bool, float]:
        """Whether the block at ``xy`` is on the bumper of the car at ``pose``, and its lateral offset (m, +y)."""
        lateral = bumper_offset(self.config.car, pose, xy, self.sizes[block])
        return (True, lateral) if lateral is not None else (False, _in_car_frame(pose, xy)[1])

    def _beside(self, pose: NDArray[np.float64], block: str, xy: NDArray[np.float64]) -> bool:
        """Whether the block at ``xy`` lies beside the front of the car at ``pose``: past the bumper's corner
        (not on it), within ``near_m`` of the car's side."""
        car, size = self.config.car, self.sizes[block]
        along, lateral = _in_car_frame(pose, xy)
        half = 0.5 * (car.width + size)
        return 0.0 <= along <= car.front + size and half - 0.01 <= abs(lateral) <= half + self.settings.near_m

    def _close(self, pose: NDArray[np.float64], block: str, xy: NDArray[np.float64]) -> bool:
        """Whether the block at ``xy`` is within ``near_m`` of the car at ``pose`` (on its bumper or beside it)."""
        car, half = self.config.car, 0.5 * self.sizes[block] + self.settings.near_m
        along, lateral = _in_car_frame(pose, xy)
        return -car.rear_overhang - half <= along <= car.front + half and abs(lateral) <= 0.5 * car.width + half

    def _trouble(
        self, t: float, robot_poses: NDArray[np.float64], block_poses: NDArray[np.float64]
    ) -> tuple[str, int, str | None] | None:
        st = self.settings
        index = {b: j for j, b in enumerate(self.block_ids)}
        for b, where in self.delivered.items():
            j = index[b]
            moved = float(np.hypot(*(block_poses[j, :2] - where[:2])))
            if moved > st.knocked_m and self._error(j, block_poses) > st.deliver_tol_m:
                owner = self.owner.get(b, 0)
                del self.delivered[b]
                return ("block_knocked", owner, b)
        for i, r in enumerate(self.robots):

            def ready(cause: str, r: _Robot = r) -> bool:
                """Past the cooldown: the base one after any repair, the doubled one after one of this cause."""
                return t >= r.last_repair + st.cooldown_s and (cause != r.last_cause or t >= r.next_repair)

            if r.repush and ready(r.retry_cause):  # a re-push whose repair found no plan: try again
                return (r.retry_cause, i, r.repush[0])
            tau = t - r.t0
            pose = robot_poses[i]
            for k, seg in enumerate(r.pushes):
                if seg.block is None or k in r.judged:
                    continue
                t_start, t_end = float(r.plan.times[seg.start]), float(r.plan.times[seg.end])
                j = index[seg.block]
                on, lateral = self._on_bumper(pose, seg.block, block_poses[j, :2])
                error = self._error(j, block_poses)
                early = self._early(r, k, seg, tau, pose, error, on) if tau >= t_start + 0.5 else ""
                if early == "block_delivered" or (early and ready(early)):
                    return (early, i, seg.block)
                if t_start + 0.5 <= tau < t_end:  # pushing by the plan's clock (past the contact)
                    if not on:
                        since = self.off_bumper_since.setdefault(seg.block, t)
                        # beside the bumper's corner, by the car's side: lost at once (a turn sweeps the side
                        # into it well within lost_after_s), not after the wait for a block that may re-seat
                        beside = self._beside(pose, seg.block, block_poses[j, :2])
                        if (beside or t - since >= st.lost_after_s) and ready("block_lost"):
                            return ("block_lost", i, seg.block)
                    else:
                        self.off_bumper_since.pop(seg.block, None)
                        left = self._push_left(r, seg, tau)
                        off = abs(lateral) > st.off_path_m and left > st.min_correction_m
                        if off and ready("block_off_path"):
                            return ("block_off_path", i, seg.block)
                    break
                if tau >= t_end:
                    end_pose = r.plan.poses[seg.end]
                    near = float(np.hypot(*(pose[:2] - end_pose[:2]))) < st.arrival_m
                    arrived = (near and self._still(i, pose)) or tau >= t_end + st.arrival_grace_s
                    if not arrived or not ready("block_missed"):
                        break
                    r.judged.add(k)
                    self.off_bumper_since.pop(seg.block, None)
                    if self._error(j, block_poses) > st.deliver_tol_m:
                        return ("block_missed", i, seg.block)
                    self.delivered[seg.block] = block_poses[j].copy()
                    continue
                break
            if self._behind(t, i, r, pose) and ready("behind_schedule"):
                return ("behind_schedule", i, None)
        return None

    def _early(
        self, r: _Robot, k: int, seg: PushSegment, tau: float, pose: NDArray[np.float64], error: float, on: bool
    ) -> str:
        """Whether push ``k`` of robot r ends before its plan does (its block ``error`` m from its goal):
        ``block_delivered`` when the block reached its goal while the plan would push it on past (a push ends
        when the observed block reaches its goal), ``block_missed`` when the block on the bumper has passed its
        goal's side near the push's end and is being pushed away from it; else "".  Updates the push's closest
        approach."""
        st = self.settings
        closest = min(r.closest.get(k, math.inf), error)
        r.closest[k] = closest
        t_end = float(r.plan.times[seg.end])
        ahead = (
            self._push_left(r, seg, tau) if tau < t_end else float(np.hypot(*(pose[:2] - r.plan.poses[seg.end, :2])))
        )
        past = ahead > error + st.early_m  # the plan would push the block on past its goal
        if past and (error <= st.reached_m or (error <= st.deliver_tol_m and error >= closest + st.receding_m)):
            return "block_delivered"
        near_end = tau >= t_end or ahead < st.min_correction_m
        if on and near_end and error >= closest + st.overshoot_m:
            return "block_missed"
        return ""

    def _still(self, i: int, pose: NDArray[np.float64]) -> bool:
        """Whether robot i moved less than ``still_m`` over the last ``still_s`` (it has stopped)."""
        t0, then = self._history[0]
        if self._history[-1][0] - t0 < self.settings.still_s - 1e-9:
            return False
        return float(np.hypot(*(pose[:2] - then[i, :2]))) < self.settings.still_m

    def _behind(self, t: float, i: int, r: _Robot, pose: NDArray[np.float64]) -> bool:
        st = self.settings
        tau = min(t - r.t0, r.plan.duration)
        planned = np.array([np.interp(tau, r.plan.times, r.plan.poses[:, a]) for a in (0, 1)])
        if float(np.hypot(*(pose[:2] - planned))) <= st.behind_m:
            r.behind_since = None
            return False
        if r.behind_since is None:
            r.behind_since = t
        return t - r.behind_since >= st.behind_s

    def _push_left(self, r: _Robot, seg: PushSegment, tau: float) -> float:
        """Metres of the push ``seg`` the plan has left after ``tau``."""
        k = int(np.searchsorted(r.plan.times, tau, side="right"))
        poses = r.plan.poses[max(k, seg.start) : seg.end + 1, :2]
        return float(np.hypot(*np.diff(poses, axis=0).T).sum()) if len(poses) > 1 else 0.0

    def _error(self, j: int, block_poses: NDArray[np.float64]) -> float:
        return float(np.hypot(*(block_poses[j, :2] - self.goals[j])))

    # ---- the repair -----------------------------------------------------------------------------
    def _remaining(self, i: int) -> list[str]:
        """Robot i's blocks still to deliver, in order (re-pushes first)."""
        r = self.robots[i]
        out = list(r.repush)
        for k, seg in enumerate(r.pushes):
            block = seg.block
            if block is not None and block not in out and block not in self.delivered and k not in r.judged:
                out.append(block)
        return out

    def _work(self, t: float, robot_poses: NDArray[np.float64], block_poses: NDArray[np.float64]) -> WorkState:
        works = []
        index = {b: j for j, b in enumerate(self.block_ids)}
        for i, r in enumerate(self.robots):
            tau = t - r.t0
            pose = robot_poses[i]
            blocks = self._remaining(i)
            pushing, lateral, heading, leaving = False, 0.0, None, False
            if blocks and blocks[0] not in r.repush:
                on, lateral = self._on_bumper(pose, blocks[0], block_poses[index[blocks[0]], :2])
                seg = next(s for s in r.pushes if s.block == blocks[0])
                if on and tau >= float(r.plan.times[seg.start]):
                    pushing = True
                    heading = float(r.plan.poses[seg.end, 2])
            for b in self.block_ids:  # close to a block it is not pushing on: it backs away from it first
                if not (pushing and blocks and b == blocks[0]):
                    leaving = leaving or self._close(pose, b, block_poses[index[b], :2])
            works.append(
                RobotWork(
                    self.ids[i],
                    (float(pose[0]), float(pose[1]), float(pose[2])),
                    tuple(blocks),
                    pushing,
                    lateral if pushing else 0.0,
                    heading,
                    leaving,
                )
            )
        poses = {b: (float(p[0]), float(p[1]), float(p[2])) for b, p in zip(self.block_ids, block_poses, strict=True)}
        return WorkState(tuple(works), poses, dict(self.push_headings))

    def _repair(
        self,
        t: float,
        cause: str,
        i: int,
        block: str | None,
        robot_poses: NDArray[np.float64],
        block_poses: NDArray[np.float64],
    ) -> dict[int, Controller]:
        st = self.settings
        r = self.robots[i]
        if cause in ("block_delivered", "block_missed") and block is not None:
            for k, seg in enumerate(r.pushes):  # judged now (a miss at a push's end is judged already)
                if seg.block == block:
                    r.judged.add(k)
            self.off_bumper_since.pop(block, None)
        if cause == "block_delivered" and block is not None:
            self.delivered[block] = block_poses[self.block_ids.index(block)].copy()
            if not self._remaining(i):  # nothing else to do: it stops where it is
                return self._switch(t, cause, i, block, "robots", {self.ids[i]: self._hold(i, robot_poses[i])}, 0.0)
        if block is not None and cause != "block_delivered":
            if cause == "block_off_path":
                self.corrections[block] = self.corrections.get(block, 0) + 1
            else:
                self.losses[block] = self.losses.get(block, 0) + (cause == "block_lost")
                self.attempts[block] = self.attempts.get(block, 0) + 1
            if self.attempts.get(block, 0) > st.max_per_block or self.corrections.get(block, 0) > st.max_corrections:
                self._hold_off(t, i, cause)
                return {}
            if cause in ("block_lost", "block_missed", "block_knocked"):
                if block not in r.repush:  # judged anew where it lies now (not a retry): straight at its goal first
                    self.push_headings.pop(block, None)
                    self.off_axis_tried.pop(block, None)
                    self.unplanned.pop(block, None)
                self._re_approach(r, block, cause)
            elif cause == "block_off_path":
                _, lateral = self._on_bumper(robot_poses[i], block, block_poses[self.block_ids.index(block), :2])
                if abs(lateral) > st.edge_m:
                    self._re_approach(r, block, cause)
        state = self._work(t, robot_poses, block_poses)
        if cause == "block_missed" and block is not None:
            work = state.work(self.ids[i])
            xy = block_poses[self.block_ids.index(block), :2]
            on, lateral = self._on_bumper(robot_poses[i], block, xy)
            if on and self._goal_ahead(robot_poses[i], block, xy):  # short of its goal on the bumper: push on
                heading = float(robot_poses[i][2])
                work = replace(work, pushing=True, lateral_offset=lateral, delivery_heading=heading, leaving=False)
                state = _with_work(state, work)
        # a joint repair re-plans every robot with work left but those pushing a block now, which keep their push
        with_work = [w.robot for w in state.robots if w.blocks and (not w.pushing or w.robot == self.ids[i])]
        targets = [self.ids[i]] if state.work(self.ids[i]).blocks else []
        if not targets:  # behind schedule with nothing left to push: nothing a repair can do
            self._hold_off(t, i, cause)
            return {}
        config = self.repair_config
        if block is not None and cause != "block_delivered":  # a block that slid or was lost: friction is lower
            # than planned for, turn less
            gentler = st.slip_factor ** self.corrections.get(block, 0) * st.loss_factor ** self.losses.get(block, 0)
            config = replace(config, steer_push=config.push_steer * gentler)
        attempts = [("robots", targets, config)]
        if set(with_work) != set(targets):
            attempts.append(("joint", with_work, config))
        if st.reassign and len(with_work) > 1:
            attempts.append(("reassigned", with_work, config))  # where the assignment has no plan: a new one
        started = time.perf_counter()
        detail = ""
        gave_up = False
        while attempts:
            scope, robots, config = attempts.pop(0)
            gave_up = False
            kept = {
                self.ids[k]: KeptPlan(q.plan, self._progress(q, robot_poses[k], t - q.t0))
                for k, q in enumerate(self.robots)
                if self.ids[k] not in robots
            }
            left = st.planning_time_limit - (time.perf_counter() - started)
            if left <= 0.0:
                break
            try:
                if scope == "reassigned":
                    state = reassigned(self.scenario, state, robots, left)
                done = repair(self.scenario, state, config, robots, kept, left)
            except (AssignmentError, AssignmentTimeout) as exc:  # no new assignment either
                detail = str(exc)
                continue
            except PlanningFailed as exc:  # the expected failure: no plan from here; recorded
                detail = str(exc)
                failure = exc.failure
                if failure is not None and failure.before_search:  # a leg's fixed end: no other plan changes it
                    attempts = []
                    if block is not None and block in r.repush and "arena" in failure.reason:
                        gave_up = True  # no room to push it from: retrying cannot help while it lies there
                    if "arena" in failure.reason and config.run_in > st.short_run_in_m:  # room for a shorter run-in
                        attempts = [(scope, robots, replace(config, run_in=st.short_run_in_m))]
                    elif gave_up and block is not None and self._off_axis(block, block_poses):  # or a turned push
                        gave_up = False
                        state = self._work(t, robot_poses, block_poses)
                        attempts = [(scope, robots, config)]
                    elif (
                        failure.leg == "push"
                        and block is not None
                        and block not in r.repush
                        and not (cause == "block_off_path" and self._first_out_of_reach(block))
                    ):
                        # No push from here reaches the goal: back off and push it again, on a face towards it.
                        # (Not for a block a little off its path, still on the bumper, with another robot close:
                        # backing off mid-push would stop the car in that one's way.  It stays on its plan, which
                        # delivers the block a few centimetres off, judged at the push's end.)
                        self._re_approach(r, block, cause)
                        state = self._work(t, robot_poses, block_poses)
                        attempts = [(scope, robots, config)]
                continue
            return self._switch(t, cause, i, block, scope, done.plans, time.perf_counter() - started)
        self._hold_off(t, i, cause)
        if block is not None and block in r.repush:
            self.unplanned[block] = self.unplanned.get(block, 0) + 1
            no_room = gave_up and config.run_in <= st.short_run_in_m
            near = self._error(self.block_ids.index(block), block_poses) <= st.leave_within_m
            if no_room or (near and self.unplanned[block] >= st.max_unplanned):
                r.repush.remove(block)  # left where it is (a delivered block knocked away again is tried anew)
                self.delivered[block] = block_poses[self.block_ids.index(block)].copy()
        spent = time.perf_counter() - started
        stand: dict[int, Controller] = {}
        if cause == "block_missed" and block is not None and self._remaining(i) == [block]:
            xy = block_poses[self.block_ids.index(block), :2]
            if self._on_bumper(robot_poses[i], block, xy)[0] or self._close(robot_poses[i], block, xy):
                # its plan would push the missed block on, away from its goal: it stands still until a retry
                # finds a plan (or there is none: the block stays where it came closest)
                stand = self._stand(t, i, robot_poses[i])
                detail += "; it stands still meanwhile"
        self.repairs.append(
            Repair(
                t,
                cause,
                (self.ids[i],),
                (block,) if block else (),
                (self.ids[i],) if stand else (),
                "joint",
                spent,
                False,
                detail,
                plans={self.ids[i]: self.robots[i].plan} if stand else {},
            )
        )
        return stand

    def _stand(self, t: float, i: int, pose: NDArray[np.float64]) -> dict[int, Controller]:
        """Robot i's plan from ``t`` on: standing still at ``pose``; its work left (the re-pushes) is kept."""
        r = self.robots[i]
        r.plan, r.t0 = self._hold(i, pose), t
        r.pushes, r.judged, r.closest = [], set(), {}
        return {i: Rebased(self.make(r.plan), t)}

    def _hold(self, i: int, pose: NDArray[np.float64]) -> RobotPlan:
        """A plan for robot i to stand still at ``pose`` (its work done)."""
        old = self.robots[i].plan
        dt = self.config.dt
        return replace(
            old,
            times=np.array([0.0, dt]),
            poses=np.array([pose, pose], dtype=np.float64),
            phases=("wait", "wait"),
            blocks=(None, None),
        )

    @staticmethod
    def _progress(r: _Robot, pose: NDArray[np.float64], tau: float) -> float:
        """How far (s) into its plan robot r really is: the time of the plan's state nearest its pose, among those
        of the last ``LAG_WINDOW_S`` of the plan's clock ``tau`` (a robot that fell behind is where it is, not
        where its clock says; a kept robot's occupancy is taken from there)."""
        times = r.plan.times
        window = np.flatnonzero((times <= tau + 1e-9) & (times >= tau - LAG_WINDOW_S))
        if not len(window):
            return min(tau, float(times[-1]))
        gaps = np.hypot(*(r.plan.poses[window, :2] - pose[:2]).T)
        return float(times[window[int(np.argmin(gaps))]])

    def _re_approach(self, r: _Robot, block: str, cause: str) -> None:
        """Robot r pushes ``block`` again, from where it lies, before the rest of its work (for ``cause``)."""
        if block not in r.repush:
            r.repush.insert(0, block)
            r.retry_cause = cause
        for k, seg in enumerate(r.pushes):
            if seg.block == block:
                r.judged.add(k)  # its planned push is over: the re-push replaces it

    def _off_axis(self, block: str, block_poses: NDArray[np.float64]) -> bool:
        """Set the next off-axis heading for ``block``'s re-push (``off_axis_deg``, nearest the straight push
        first, each side): one whose line passes within ``off_axis_residual_m`` of the goal (at most 30 degrees
        off, always closer than the block is now).  False when none is left."""
        st = self.settings
        j = self.block_ids.index(block)
        xy, goal = block_poses[j, :2], self.goals[j]
        error = float(np.hypot(*(goal - xy)))
        straight = math.atan2(goal[1] - xy[1], goal[0] - xy[0])
        offsets = [sign * math.radians(d) for d in st.off_axis_deg for sign in (1.0, -1.0)]
        while (k := self.off_axis_tried.get(block, 0)) < len(offsets):
            self.off_axis_tried[block] = k + 1
            residual = error * abs(math.sin(offsets[k]))
            if residual <= st.off_axis_residual_m:
                self.push_headings[block] = straight + offsets[k]
                return True
        self.push_headings.pop(block, None)
        return False

    def _first_out_of_reach(self, block: str) -> bool:
        """Whether this is the first time a push-on of ``block`` is out of reach (counted)."""
        self.out_of_reach[block] = self.out_of_reach.get(block, 0) + 1
        return self.out_of_reach[block] == 1

    def _goal_ahead(self, pose: NDArray[np.float64], block: str, xy: NDArray[np.float64]) -> bool:
        """Whether a straight push on from ``pose`` brings the block at ``xy`` onto its goal: the goal ahead of
        the block along the car's heading, less than half the delivery tolerance to the side."""
        goal = self.goals[self.block_ids.index(block)]
        along, lateral = _in_car_frame((xy[0], xy[1], pose[2]), goal)
        return along > 0.0 and abs(lateral) < 0.5 * self.settings.deliver_tol_m

    def _hold_off(self, t: float, i: int, cause: str) -> None:
        """No new repair of robot i for ``cooldown_s``, and none for the same cause for its cooldown, doubled while
        that cause repeats (a lost block is not kept waiting by a run of corrections)."""
        r = self.robots[i]
        r.cooldown = r.cooldown * 2.0 if cause == r.last_cause and r.cooldown else self.settings.cooldown_s
        r.last_cause = cause
        r.behind_since = None
        r.last_repair = t
        r.next_repair = t + r.cooldown

    def _switch(
        self,
        t: float,
        cause: str,
        i: int,
        block: str | None,
        scope: str,
        plans: Mapping[str, RobotPlan],
        planning_s: float,
    ) -> dict[int, Controller]:
        out: dict[int, Controller] = {}
        for robot, plan in plans.items():
            k = self.ids.index(robot)
            old = self.robots[k]
            fresh = _Robot(plan, t, push_runs(plan), cooldown=old.cooldown, last_cause=old.last_cause)
            fresh.last_repair, fresh.next_repair = old.last_repair, old.next_repair
            self.robots[k] = fresh
            out[k] = Rebased(self.make(plan), t)
            for seg in fresh.pushes:
                if seg.block is not None:
                    self.owner[seg.block] = k
        self._hold_off(t, i, cause)
        longest = max(p.duration for p in plans.values())
        self.time_limit = max(self.time_limit, t + time_limit(longest))
        self.repairs.append(
            Repair(
                t,
                cause,
                (self.ids[i],),
                (block,) if block else (),
                tuple(plans),
                scope,
                planning_s,
                True,
                plans=dict(plans),
            )
        )
        return out


def _in_car_frame(
    pose: Sequence[float] | NDArray[np.float64], xy: Sequence[float] | NDArray[np.float64]
) -> tuple[float, float]:
    """The point ``xy`` (world, m) in the frame of ``pose`` (x, y, yaw): (ahead along its heading, to its left)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = xy[0] - pose[0], xy[1] - pose[1]
    return c * dx + s * dy, -s * dx + c * dy


def _with_work(state: WorkState, work: RobotWork) -> WorkState:
    return replace(state, robots=tuple(work if w.robot == work.robot else w for w in state.robots))
