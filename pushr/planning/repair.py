"""Re-planning the remaining work from the current state: the planner's half of a repair (docs/recovery.md).

When pushing goes wrong mid-trial (a block slid off its path or off the bumper, a robot fell behind, a delivered
block was knocked away), the supervisor (:mod:`pushr.control.supervisor`) describes the rearrangement as it
stands -- every robot's measured pose and the blocks it still has to deliver, every block's observed pose -- as a
:class:`WorkState`, and this module plans what is left, with the same CL-CBS as the trial's first plan:

- :func:`state_scenario`: the scenario as it stands.  Robots at their poses; blocks at their observed centres,
  each still to be approached pushed straight at its goal; delivered blocks stay where they are, resting
  obstacles for everyone else.
- :func:`work_specs`: each robot's legs from there.  A robot whose block is on its bumper and fine *continues*
  its push from where it is (a push leg only, to the delivery pose that puts the block's centre, at its
  measured lateral offset along the bumper, on the goal); a robot whose block is not on the bumper re-approaches
  it where it now lies; the blocks after it as in the first plan.
- :func:`repair`: plan the remaining work of some robots together while the others keep their plans, whose
  occupancy (car, block on the bumper) along the rest of their plan enters as constraints every planned robot
  keeps (:func:`kept_occupancy`).  The supervisor first re-plans only the affected robots and, where that finds
  nothing, every robot with work left (a joint repair).

New plans start at the repair (their ``t = 0``) from the robots' measured poses.  Frames and units: world
frame, metres, seconds, radians; poses are rear-axle ``(x, y, yaw)``, blocks' centres ``(x, y, yaw)``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from pushr.models.curves import curve_length
from pushr.models.footprint import Footprint, box_corners, footprints_overlap, inflate
from pushr.models.pose import Pose
from pushr.models.scenario import Block, Robot, Scenario
from pushr.planning.clcbs import PlanningFailed, plan_scenario
from pushr.planning.constraints import FOREVER, Constraint, moving, static
from pushr.planning.hybrid_astar import LegFailure
from pushr.planning.model import AgentSpec, Leg, PlannerConfig, build_legs
from pushr.planning.plan import RobotPlan
from pushr.planning.trajectory import SAMPLES_PER_STEP, Trajectory

MAX_TURN_STEPS = 6  # 5-degree steps a continued push's delivery heading may differ from the planned one: beyond,
# the push swings the block wide of its path (measured: 0.3 m past a corner goal); a re-approach does better
CLEAR_BACK_M = 0.3  # m a lone re-approaching robot flush against a block backs straight away first ...
CLEAR_STEPS = 2  # ... over this many planner steps (1 s at the planner's 0.5 s: 0.3 m/s)
LOOP_FREE = 1.2  # a push path at most this much longer than the straight line makes no loop


@dataclass(frozen=True)
class RobotWork:
    """One robot's part of a :class:`WorkState`.

    ``pose``: measured rear-axle pose; ``blocks``: the blocks it still has to deliver, in order; ``pushing``:
    the first of them is on its bumper now and its push continues from here, the block ``lateral_offset`` m to
    the left of the bumper's centre (car frame +y) and to be delivered with the car heading ``delivery_heading``
    (rad; None: straight at the goal); ``leaving``: the robot is flush against a block it delivered, so its
    first approach starts by backing away (the planner's backoff profile)."""

    robot: str
    pose: tuple[float, float, float]
    blocks: tuple[str, ...] = ()
    pushing: bool = False
    lateral_offset: float = 0.0
    delivery_heading: float | None = None
    leaving: bool = False


@dataclass(frozen=True)
class WorkState:
    """The rearrangement at one instant: every robot's work and every block's observed pose ``(x, y, yaw)``.

    ``push_headings``: for a block to be approached, the heading (rad, world frame) to push it at where that is
    not straight at its goal (a straight push has no room: by a wall, the car would stand outside the arena);
    it is then pushed to the point of that line nearest its goal (:func:`push_aim`)."""

    robots: tuple[RobotWork, ...]
    block_poses: Mapping[str, tuple[float, float, float]]
    push_headings: Mapping[str, float] = field(default_factory=dict)

    def work(self, robot: str) -> RobotWork:
        return next(w for w in self.robots if w.robot == robot)


@dataclass(frozen=True)
class KeptPlan:
    """A robot that is not re-planned: its plan and how far into it (s) it is now."""

    plan: RobotPlan
    elapsed: float


@dataclass(frozen=True)
class Repaired:
    """A repair's new plans (each starting at the repair, ``t = 0``), by robot id, and how they were made."""

    plans: dict[str, RobotPlan]
    planning_s: float
    clearance_m: float  # the clearance the new plans keep (0 where it could not be kept)


def straight_heading(block: tuple[float, float] | Sequence[float], goal: tuple[float, float]) -> float:
    """The push heading (rad) that drives a block at ``block`` straight at ``goal``."""
    return math.atan2(goal[1] - block[1], goal[0] - block[0])


def push_aim(block: Sequence[float], goal: Sequence[float], heading: float) -> tuple[float, float]:
    """Where a straight push of the block at ``block`` (x, y; m) at ``heading`` (rad) comes nearest ``goal``: the
    goal's projection on that line, ahead of the block (the block itself when the goal is behind it)."""
    c, s = math.cos(heading), math.sin(heading)
    ahead = max(0.0, (goal[0] - block[0]) * c + (goal[1] - block[1]) * s)
    return (block[0] + ahead * c, block[1] + ahead * s)


def state_scenario(scenario: Scenario, state: WorkState) -> Scenario:
    """``scenario`` as it stands in ``state`` (module docstring); its fixed assignment is the work left.

    A block to be approached is pushed straight at its goal, whatever its yaw (a bumper meeting a turned block
    turns it flush), and delivered heading that way (only the block's position counts: no turn to the scenario's
    delivery heading, for which a short push has no room) -- or, where ``state.push_headings`` gives it another
    heading, pushed at that heading to the point nearest its goal, which becomes its goal here.  A block on a
    bumper that continues its push keeps its goal."""
    robots = tuple(Robot(w.robot, Pose(*w.pose)) for w in state.robots)
    carried = {w.blocks[0] for w in state.robots if w.pushing and w.blocks}
    blocks = []
    for b in scenario.blocks:
        x, y, _ = state.block_poses[b.id]
        if b.id in carried:
            blocks.append(replace(b, start=(x, y)))
            continue
        if b.id in state.push_headings:
            heading = state.push_headings[b.id]
            blocks.append(Block(b.id, (x, y), push_aim((x, y), b.goal, heading), heading, heading, b.size))
            continue
        heading = straight_heading((x, y), b.goal)
        blocks.append(Block(b.id, (x, y), b.goal, heading, heading, b.size))
    return replace(
        scenario,
        robots=robots,
        blocks=tuple(blocks),
        assignment={w.robot: w.blocks for w in state.robots},
    )


def continue_push_leg(now: Scenario, work: RobotWork, config: PlannerConfig) -> Leg:
    """The push leg of a robot whose block is on its bumper: to the delivery pose that puts the block's centre,
    ``work.lateral_offset`` to the left of the bumper's centre, on its goal, with the car heading
    ``work.delivery_heading`` -- or the heading nearest it (in 5 degree steps, up to 30 degrees off) that a push
    at the planner's pushing radius reaches without a loop: the first plan pushes at its limit, so from a car a
    few centimetres off its path the planned heading can be out of reach, and only the block's position counts."""
    block = now.block(work.blocks[0])
    profile = config.profiles()["push"]
    radius = profile.radius(config.car)
    reach = config.car.axle_to_block(block.size)
    preferred = work.delivery_heading
    if preferred is None:
        preferred = straight_heading(work.pose[:2], block.goal)

    def delivery(heading: float) -> tuple[float, float, float]:
        c, s = math.cos(heading), math.sin(heading)
        e = work.lateral_offset
        return (block.goal[0] - reach * c + e * s, block.goal[1] - reach * s - e * c, heading)

    for k in sorted(range(-MAX_TURN_STEPS, MAX_TURN_STEPS + 1), key=abs):
        goal = delivery(preferred + math.radians(5.0 * k))
        straight = math.hypot(goal[0] - work.pose[0], goal[1] - work.pose[1])
        if curve_length(work.pose, goal, radius, False) <= LOOP_FREE * straight + 0.05:
            index = next(i for i, b in enumerate(now.blocks) if b.id == block.id)
            return Leg("push", index, goal, profile)
    failure = LegFailure(work.robot, "push", block.id, "no push from here reaches the goal without a loop", True)
    raise PlanningFailed(f"no plan: {failure}", failure)


def work_specs(now: Scenario, state: WorkState, config: PlannerConfig) -> list[AgentSpec]:
    """Every robot's remaining legs in ``now`` (:func:`state_scenario`), in ``state``'s robot order."""
    index = {b.id: i for i, b in enumerate(now.blocks)}
    specs = []
    for k, work in enumerate(state.robots):
        if work.pushing and work.blocks:
            legs: tuple[Leg, ...] = (continue_push_leg(now, work, config),)
            legs += build_legs(now, list(work.blocks[1:]), config, after_delivery=True)
        else:
            legs = build_legs(now, list(work.blocks), config, after_delivery=work.leaving)
        specs.append(AgentSpec(work.robot, k, work.pose, 0, legs, tuple(index[b] for b in work.blocks)))
    return specs


def reassigned(scenario: Scenario, state: WorkState, robots: Sequence[str], time_limit: float = 1.0) -> WorkState:
    """``state`` with the blocks of those of ``robots`` that are not pushing one now assigned anew among them by
    ECBS-TA from where the robots and blocks are now (a robot pushing keeps its work).  Raises
    :class:`~pushr.assignment.solve.AssignmentError` / ``AssignmentTimeout`` where there is none."""
    from pushr.assignment.solve import assign

    chosen = [w for w in state.robots if w.robot in robots and not w.pushing]
    free = [b for w in chosen for b in w.blocks]
    robots = [w.robot for w in chosen]
    if not free or len(robots) < 2:
        return state
    now = state_scenario(scenario, state)
    sub = replace(
        now,
        robots=tuple(r for r in now.robots if r.id in set(robots)),
        blocks=tuple(b for b in now.blocks if b.id in set(free)),
        assignment=None,
    )
    result = assign(sub, "ecbs-ta", time_limit=time_limit)
    works = []
    for w in state.robots:
        if w.robot in robots:
            w = replace(w, blocks=tuple(result.assignment.get(w.robot, ())))
        works.append(w)
    return replace(state, robots=tuple(works))


def kept_occupancy(kept: KeptPlan, config: PlannerConfig, block_sizes: Mapping[str, float]) -> list[Constraint]:
    """Constraints keeping a planned robot out of a kept robot's occupancy along the rest of its plan: its car
    (and the block on its bumper while it pushes), grown by ``config.clearance``, at every planner sample from
    now (sample 0) to the plan's end, and where it then stays, for good."""
    plan = kept.plan
    dt = config.dt / SAMPLES_PER_STEP
    end = plan.duration
    q_end = max(0, int(math.ceil((end - kept.elapsed) / dt)))
    t = np.minimum(kept.elapsed + dt * np.arange(q_end + 1), end)
    poses = _interpolate(plan, t)
    k = np.clip(np.searchsorted(plan.times, t, side="right") - 1, 0, len(plan.phases) - 1)
    car = Footprint.car(config.car)
    margin = config.clearance
    entries = []
    for q in range(q_end + 1):
        phase, block = plan.phases[k[q]], plan.blocks[k[q]]
        shape = car
        if phase == "push" and block is not None:
            shape = Footprint.car_pushing(config.car, block_sizes.get(block, plan.size_for(block)))
        entries.append((q, inflate(shape.place(poses[q]), margin)))
    last_boxes = entries[-1][1]
    return [moving(entries[:-1]), static(q_end, FOREVER, last_boxes)] if q_end else [static(0, FOREVER, last_boxes)]


def _interpolate(plan: RobotPlan, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """The plan's poses at times ``t`` (s): linear in x, y and the unwrapped yaw between its states."""
    yaw = np.unwrap(plan.poses[:, 2])
    return np.column_stack(
        [
            np.interp(t, plan.times, plan.poses[:, 0]),
            np.interp(t, plan.times, plan.poses[:, 1]),
            np.interp(t, plan.times, yaw),
        ]
    )


def robot_plan_of(trajectory: Trajectory, now: Scenario, config: PlannerConfig) -> RobotPlan:
    """A planned trajectory as a :class:`RobotPlan` (as :meth:`pushr.planning.plan.Plan.robot_plan` gives it)."""
    car = config.car
    blocks = now.blocks
    n = max(trajectory.finish, 1) + 1  # to the last delivery: the rest is the padding of a joint plan
    phases = tuple(trajectory.phases[:n])
    return RobotPlan(
        trajectory.robot,
        np.round(np.arange(n) * config.dt, 9),
        np.array(trajectory.poses[:n], dtype=float),
        phases,
        tuple(blocks[b].id if b >= 0 else None for b in trajectory.blocks[:n]),
        config.phase_limits(),
        car,
        car.axle_to_block(blocks[0].size) if blocks else car.front + 0.05,
        {b.id: car.axle_to_block(b.size) for b in blocks},
    )


def repair(
    scenario: Scenario,
    state: WorkState,
    config: PlannerConfig,
    robots: Sequence[str],
    kept: Mapping[str, KeptPlan] | None = None,
    time_limit: float = 2.0,
) -> Repaired:
    """Plan the remaining work of ``robots`` together from ``state``, within ``time_limit`` s; every other robot
    of ``state`` keeps its plan in ``kept`` (its occupancy constrains the planned ones).  Re-planning only the
    affected robots and re-planning every robot with work left (the joint repair) are the same call with other
    ``robots``.  Raises :class:`~pushr.planning.clcbs.PlanningFailed` when there is no such plan."""
    started = time.perf_counter()
    kept = kept or {}
    chosen = set(robots)
    missing = [w.robot for w in state.robots if w.robot not in chosen and w.robot not in kept]
    if missing:
        raise ValueError(f"robots {missing} are neither re-planned nor kept")
    if not chosen:
        raise ValueError("nothing to re-plan")
    sizes = {b.id: b.size for b in scenario.blocks}
    # a block on a kept robot's bumper moves with it: its occupancy is in the kept robot's constraints
    carried = {w.blocks[0] for w in state.robots if w.robot not in chosen and w.pushing and w.blocks}
    now = state_scenario(scenario, state)
    now = replace(
        now,
        robots=tuple(r for r in now.robots if r.id in chosen),
        blocks=tuple(b for b in now.blocks if b.id not in carried),
    )
    state = replace(state, robots=tuple(w for w in state.robots if w.robot in chosen))
    clearing = _clearing(state, now, config)
    if clearing is not None:  # it backs straight away first; the others are where they will be by then
        state = _with_pose(state, clearing[0].robot, tuple(clearing[-1].poses[-1]))
        kept = {r: replace(k, elapsed=k.elapsed + clearing[0].duration) for r, k in kept.items()}
    assignment = {w.robot: list(w.blocks) for w in state.robots}
    # As the first plan (pushr.planning.pipeline.plan_with_clearance): with the clearance, from the kept robots
    # too; where there is no such plan, half of it, then touching allowed, searched greedier.
    attempts = [config]
    if config.clearance > 0.0:
        # Between the full clearance and none, half of it: the clearance also keeps the legs off the resting
        # blocks, and a re-approach that grazes the block it lost, tracked with a few centimetres' error in the
        # physics plant, drives into it.
        greedy = max(config.heuristic_weight, config.fallback_heuristic_weight)
        attempts.append(replace(config, clearance=0.5 * config.clearance, heuristic_weight=greedy))
        attempts.append(replace(config, clearance=0.0, heuristic_weight=greedy))
    deadline = started + time_limit
    for k, attempt in enumerate(attempts):
        fixed = [c for plan in kept.values() for c in kept_occupancy(plan, attempt, sizes)]
        specs = work_specs(now, state, attempt)
        left = max(deadline - time.perf_counter(), 1e-3)
        try:
            result = plan_scenario(
                now, assignment, attempt, "joint", left, specs=specs, fixed=fixed, strict_deadline=True
            )
            break
        except PlanningFailed as exc:
            outside = exc.failure is not None and exc.failure.before_search and "arena" in exc.failure.reason
            if k == len(attempts) - 1 or outside:  # no clearance brings a pose back into the arena
                raise
    plans = {robot: robot_plan_of(traj, now, config) for robot, traj in result.trajectories.items()}
    if clearing is not None:
        robot = clearing[0].robot
        plans[robot] = _after(clearing[0], plans[robot])
    return Repaired(plans, time.perf_counter() - started, attempt.clearance)


def _clearing(state: WorkState, now: Scenario, config: PlannerConfig) -> tuple[RobotPlan, ...] | None:
    """A lone robot to re-approach a block from flush against one (``leaving``) first moves ``CLEAR_BACK_M``
    straight away from the block nearest its body, over ``CLEAR_STEPS`` planner steps, where the arena leaves room
    and the car ends clear of every block: a turn from there swings the car into the block.  Away is backwards
    for a block at the car's front half, forwards for one at its rear half (a car that lost its block past its
    rear in an aisle: backing would drive into it).  That move as a plan (one element), or None."""
    if len(state.robots) != 1:
        return None
    work = state.robots[0]
    if not (work.leaving and not work.pushing and work.blocks):
        return None
    x, y, yaw = work.pose
    c, s = math.cos(yaw), math.sin(yaw)
    car = config.car
    sizes = {b.id: b.size for b in now.blocks}
    known = [b for b in state.block_poses if b in sizes]
    if not known:
        return None
    # Each block's centre in the car frame; the nearest to the car's body (its rectangle) sets the way out.
    along = {b: c * (state.block_poses[b][0] - x) + s * (state.block_poses[b][1] - y) for b in known}
    lateral = {b: -s * (state.block_poses[b][0] - x) + c * (state.block_poses[b][1] - y) for b in known}

    def gap(b: str) -> float:
        dx = max(-car.rear_overhang - along[b], along[b] - car.front, 0.0)
        dy = max(abs(lateral[b]) - 0.5 * car.width, 0.0)
        return math.hypot(dx, dy)

    nearest = min(known, key=gap)
    way = -1.0 if along[nearest] >= 0.5 * (car.front - car.rear_overhang) else 1.0  # -1: backwards
    fractions = np.arange(CLEAR_STEPS + 1) / CLEAR_STEPS
    poses = np.column_stack(
        [x + way * CLEAR_BACK_M * fractions * c, y + way * CLEAR_BACK_M * fractions * s, np.full(len(fractions), yaw)]
    ).astype(np.float64)
    end = poses[-1]
    body = Footprint.car(car).place(end)
    world = box_corners(body).reshape(-1, 2)
    arena = now.workspace.arena
    if not (
        (world[:, 0] > arena.xmin).all()
        and (world[:, 0] < arena.xmax).all()
        and (world[:, 1] > arena.ymin).all()
        and (world[:, 1] < arena.ymax).all()
    ):
        return None
    blocks = np.concatenate([Footprint.square(sizes[b]).place(np.array(state.block_poses[b])) for b in known])
    if footprints_overlap(body, blocks[:, None, :]).any():
        return None  # the way out is blocked too: the planner finds another
    times = np.arange(CLEAR_STEPS + 1, dtype=np.float64) * config.dt
    phase = "backoff" if way < 0 else "approach"
    plan = RobotPlan(
        work.robot,
        times,
        poses,
        (phase,) * CLEAR_STEPS + ("wait",),
        (None,) * (CLEAR_STEPS + 1),
        config.phase_limits(),
        car,
    )
    return (plan,)


def _after(first: RobotPlan, then: RobotPlan) -> RobotPlan:
    """``first`` followed by ``then`` (which starts where ``first`` ends), one plan on one clock."""
    k = len(first.times) - 1
    return replace(
        then,
        times=np.concatenate([first.times[:k], then.times + first.times[k]]),
        poses=np.vstack([first.poses[:k], then.poses]),
        phases=first.phases[:k] + then.phases,
        blocks=first.blocks[:k] + then.blocks,
    )


def _with_pose(state: WorkState, robot: str, pose: tuple[float, ...]) -> WorkState:
    works = tuple(
        replace(w, pose=(float(pose[0]), float(pose[1]), float(pose[2])), leaving=False) if w.robot == robot else w
        for w in state.robots
    )
    return replace(state, robots=works)
