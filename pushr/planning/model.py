"""What the planner plans: per-phase motion profiles, the PuSHR task structure as legs, planner settings.

A robot's work is a sequence of *legs* (docs/planning.md, "The task structure"):
for each of its blocks in order, an **approach** leg to the pre-contact pose
(``run_in`` metres behind the contact pose on the block's push heading) followed
by a fixed straight run-in to contact (the block's centre ``axle_to_block`` ahead
of the rear axle), then a **push** leg to the delivery pose (the block's centre
on its goal).  After a delivery the next approach may reverse away from the
block (the ``backoff`` profile).  Poses are rear-axle (x, y, CCW yaw), metres
and radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from pushr.models.car import CarParams
from pushr.models.footprint import Footprint
from pushr.models.pose import Pose
from pushr.models.scenario import RUN_IN, Scenario
from pushr.planning.plan import PhaseLimits

PoseTuple = tuple[float, float, float]


@dataclass(frozen=True)
class Profile:
    """A phase's motion profile: its limits (the plan's :class:`PhaseLimits`: steering limit, rad, and whether
    reversing is allowed), whether a block is on the bumper, and the steering the planner turns with
    (``planned_steer``, default the limit): below the limit, so a tracking controller keeps some authority to
    correct its errors on the plan's sharpest turns."""

    name: str
    limits: PhaseLimits
    with_block: bool
    planned_steer: float | None = None

    @property
    def steer_limit(self) -> float:
        return self.limits.steer_limit

    @property
    def reverse(self) -> bool:
        return self.limits.reverse

    def radius(self, car: CarParams) -> float:
        """The planner's turning radius (m)."""
        return car.turning_radius(self.steer_limit if self.planned_steer is None else self.planned_steer)


@dataclass(frozen=True)
class PlannerConfig:
    """Planner settings.  Time step ``dt`` (s); each motion primitive covers ``car.v_max * dt`` m.

    Costs are in time steps: every step costs 1, plus ``reverse_penalty`` per
    reversing step, ``turn_penalty`` per turning step and ``switch_penalty`` per
    change of direction (smoother, forward-first paths; upstream CL-CBS
    penalises the same things).  ``heuristic_weight`` > 1 trades optimality for
    speed (weighted A*).
    """

    car: CarParams = field(default_factory=CarParams)
    steer_push: float | None = None  # rad; default car.steer_push (the paper's 0.17)
    approach_reverse: bool = True  # upstream's approach profile was forward only; see docs/planning.md
    dt: float = 0.5
    run_in: float = RUN_IN  # m: straight drive from the pre-contact pose into contact
    xy_resolution: float = 0.1
    yaw_bins: int = 72
    heuristic_weight: float = 1.5
    high_level_weight: float = 1.1  # the conflict tree's focal bound: expand the fewest-conflicts node of those
    # within this factor of the cheapest (ECBS); 1.0 is CBS's cost order.  1.1 keeps the eight scenarios'
    # makespans and solves generated 8-robot instances with 3-10x fewer high-level nodes (docs/planning.md)
    reverse_penalty: float = 0.5
    turn_penalty: float = 0.02
    switch_penalty: float = 2.0  # 1.0 made three-point turns with 15 cm legs that trackers cannot follow
    constraint_window: float = 1.0  # s a body constraint lasts after its conflict time
    steer_margin: float = 0.1  # fraction of steer_max the approach and backoff turns leave to the trackers
    clearance: float = 0.05  # m: robots (with their blocks) closer than this conflict; room for tracking errors
    clearance_expansions: int = 3000  # a low-level search with the clearance gives up after this many expansions
    fallback_heuristic_weight: float = 2.0  # the plan without clearance (a second attempt) is searched greedier
    clearance_time_share: float = 0.5  # of the time limit, what the attempt with the clearance may take before
    # the plan without it is tried (all of it: a hard instance never reached the attempt that solves it)
    shot_every: int = 4  # try an analytic expansion every this many expansions ...
    shot_distance: float = 1.0  # ... or whenever the leg goal is closer than this (m)
    max_delay: int = 160  # steps an analytic expansion may wait before it starts
    max_expansions: int = 10_000
    max_steps: int = 800
    time_pruning: bool = False  # prune what cannot help in time: no wait once no constraint goes away any more
    # (the world is static then: waiting only costs), and no shot onto the final pose before the robot may stay
    # there (a dead end); off by default: it changes which of the plans the search finds
    bound_reference_point: bool = False  # also keep the rear axle inside the workspace's bounds (CL-CBS's map
    # test); by default only the footprint is kept in the arena (docs/conventions.md)

    @property
    def step(self) -> float:
        """Length (m) of one motion primitive."""
        return self.car.v_max * self.dt

    @property
    def push_steer(self) -> float:
        return self.car.steer_push if self.steer_push is None else self.steer_push

    def profiles(self) -> dict[str, Profile]:
        c = self.car
        turn = c.steer_max * (1.0 - self.steer_margin)
        return {
            "approach": Profile("approach", PhaseLimits(c.steer_max, self.approach_reverse), False, turn),
            # pushing is planned at its limit: that limit is the stable-pushing bound, not the car's
            "push": Profile("push", PhaseLimits(self.push_steer, False), True),
            "backoff": Profile("backoff", PhaseLimits(c.steer_max, True), False, turn),
            # a robot's drive to its own goal pose (navigation), forward and reverse like CL-CBS's cars
            "goto": Profile("goto", PhaseLimits(c.steer_max, True), False, turn),
        }

    def phase_limits(self) -> dict[str, PhaseLimits]:
        """Every phase's limits as a plan gives them: the profiles', and ``wait`` (the car's steering, forward)."""
        limits = {name: p.limits for name, p in self.profiles().items()}
        limits["wait"] = PhaseLimits(self.car.steer_max, False)
        return limits


@dataclass(frozen=True)
class Leg:
    """One leg: drive with ``profile`` to ``goal``, then follow the fixed ``connector`` poses (the run-in)."""

    kind: str  # "approach", "push" or "goto" (to the robot's own goal pose)
    block: int  # index of the block in the scenario (-1 for a goto leg)
    goal: PoseTuple
    profile: Profile
    connector: tuple[PoseTuple, ...] = ()


@dataclass(frozen=True)
class AgentSpec:
    """One robot's work for the planner (the CBS "task")."""

    robot: str
    index: int
    start: PoseTuple
    start_time: int
    legs: tuple[Leg, ...]
    blocks: tuple[int, ...] = ()  # every block this robot pushes, in order (indices into the scenario's blocks)
    delivered_before: tuple[int, ...] = ()  # those it delivered in an earlier stage


@dataclass(frozen=True)
class BlockGeometry:
    """Per block: start and goal centres, size, and its footprint on a car's bumper."""

    index: int
    id: str
    start: tuple[float, float]
    goal: tuple[float, float]
    size: float
    push_heading: float  # rad: the block's square is aligned with the bumper that will push it
    square: Footprint
    on_bumper: Footprint

    def start_box(self) -> NDArray[np.float64]:
        """The block resting at its start, as a placed box ``(1, 6)``."""
        return block_box((*self.start, self.push_heading), self.square)


def block_geometry(scenario: Scenario, car: CarParams) -> list[BlockGeometry]:
    return [
        BlockGeometry(
            i,
            b.id,
            b.start,
            b.goal,
            b.size,
            b.task.push_heading,
            Footprint.square(b.size),
            Footprint.car_pushing(car, b.size),
        )
        for i, b in enumerate(scenario.blocks)
    ]


def block_box(pose: tuple[float, float, float], square: Footprint) -> NDArray[np.float64]:
    """A block resting at ``pose`` (centre and the heading of the bumper it is flush with), placed ``(1, 6)``.

    The paper ignores block orientation; for contact it matters: a block pushed
    flush is aligned with the bumper, so a bumper arriving on the push heading
    touches its face exactly instead of cutting a corner into it.
    """
    return square.place(np.array(pose, dtype=float))


def build_legs(
    scenario: Scenario,
    blocks: list[str],
    config: PlannerConfig,
    after_delivery: bool = False,
    goal: Pose | None = None,
) -> tuple[Leg, ...]:
    """The legs for pushing ``blocks`` in order (``after_delivery``: the robot starts at a delivered block), then,
    with a ``goal`` pose (the robot's own, :attr:`pushr.models.scenario.Robot.goal`), a goto leg to it."""
    car = config.car
    profiles = config.profiles()
    index = {b.id: i for i, b in enumerate(scenario.blocks)}
    legs: list[Leg] = []
    for k, block_id in enumerate(blocks):
        block = scenario.block(block_id)
        task = block.task
        offset = car.axle_to_block(block.size)
        contact = task.contact_pose(offset)
        pre = contact.forward(-config.run_in)
        n_run = max(1, math.ceil(config.run_in / config.step - 1e-9))
        connector = tuple(pre.forward(config.run_in * j / n_run).as_tuple() for j in range(1, n_run + 1))
        leaving = after_delivery if k == 0 else True
        approach_profile = profiles["backoff"] if leaving else profiles["approach"]
        legs.append(Leg("approach", index[block_id], pre.as_tuple(), approach_profile, connector))
        heading = task.goal_heading
        if heading is None:
            heading = math.atan2(task.goal[1] - task.start[1], task.goal[0] - task.start[0])
        delivery = Pose(task.goal[0], task.goal[1], heading).forward(-offset)
        legs.append(Leg("push", index[block_id], delivery.as_tuple(), profiles["push"]))
    if goal is not None:
        legs.append(Leg("goto", -1, goal.as_tuple(), profiles["goto"]))
    return tuple(legs)
