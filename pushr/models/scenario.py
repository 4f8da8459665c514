"""Robots, blocks, tasks and scenarios, and the semantic checks every scenario must pass.

A scenario is the input of every layer: the robots' start poses (rear-axle
centre, CCW yaw), the blocks' start and goal centres (orientation ignored, as
in the paper), the workspace, and optionally a fixed assignment of blocks to
robots.  Files are read by :mod:`pushr.models.scenario_io`; this module holds the
objects and :func:`validate`, which raises :class:`~pushr.util.errors.ScenarioError`
naming the offending field.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushr.models.car import CarParams
from pushr.models.footprint import Footprint, footprint_inside, footprints_overlap, pairwise_overlap
from pushr.models.pose import Pose, wrap_scalar
from pushr.models.workspace import Obstacle, Workspace
from pushr.util.errors import ScenarioError

DEFAULT_BLOCK_SIZE = 0.1  # m, the paper's wooden cubes
RUN_IN = 0.5  # m: the straight drive from the pre-contact pose into contact (the planner's PlannerConfig.run_in)


@dataclass(frozen=True, slots=True)
class Robot:
    """A car-like robot: its id, its start pose and (optionally) a goal pose it must end at (rear-axle centre,
    CCW yaw).  A robot with a goal drives there after its blocks, if any (a navigation task, CL-CBS's)."""

    id: str
    start: Pose
    goal: Pose | None = None


@dataclass(frozen=True, slots=True)
class Task:
    """Push one block from ``start`` to ``goal`` (block centres, world metres).

    ``push_heading`` (rad, CCW) is the direction of the push at pickup: the
    scenario's value where it gives one, else the direction from start to goal.
    ``goal_heading`` is the car's heading on delivery where the scenario gives
    one (the upstream files do), else None.
    """

    block_id: str
    start: tuple[float, float]
    goal: tuple[float, float]
    push_heading: float
    goal_heading: float | None = None

    def contact_pose(self, axle_to_block: float) -> Pose:
        """Rear-axle pose with the block flush on the bumper, ``axle_to_block`` behind its centre."""
        return Pose(self.start[0], self.start[1], self.push_heading).forward(-axle_to_block)

    def pre_contact_pose(self, axle_to_block: float, run_in: float = RUN_IN) -> Pose:
        """The pose ``run_in`` metres further back, from which the car drives straight into contact."""
        return self.contact_pose(axle_to_block).forward(-run_in)

    @property
    def delivery_heading(self) -> float:
        """The car's heading (rad, CCW) on delivery: ``goal_heading`` where given, else the start-to-goal direction."""
        if self.goal_heading is not None:
            return self.goal_heading
        return math.atan2(self.goal[1] - self.start[1], self.goal[0] - self.start[0])

    def delivery_pose(self, axle_to_block: float) -> Pose:
        """Rear-axle pose with the block's centre on its goal, ``axle_to_block`` ahead on the delivery heading."""
        return Pose(self.goal[0], self.goal[1], self.delivery_heading).forward(-axle_to_block)

    @property
    def distance(self) -> float:
        """Straight-line distance (m) from the block's start to its goal."""
        return math.hypot(self.goal[0] - self.start[0], self.goal[1] - self.start[1])


@dataclass(frozen=True, slots=True)
class Block:
    """A cube of side ``size`` (m) to be moved from ``start`` to ``goal`` (centres, m)."""

    id: str
    start: tuple[float, float]
    goal: tuple[float, float]
    push_heading: float | None = None
    goal_heading: float | None = None
    size: float = DEFAULT_BLOCK_SIZE

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", (float(self.start[0]), float(self.start[1])))
        object.__setattr__(self, "goal", (float(self.goal[0]), float(self.goal[1])))
        for name in ("push_heading", "goal_heading"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, wrap_scalar(float(value)))
        object.__setattr__(self, "size", float(self.size))

    @property
    def task(self) -> Task:
        heading = self.push_heading
        if heading is None:
            heading = math.atan2(self.goal[1] - self.start[1], self.goal[0] - self.start[0])
        return Task(self.id, self.start, self.goal, wrap_scalar(heading), self.goal_heading)

    @property
    def footprint(self) -> Footprint:
        """The block as an axis-aligned square (its orientation is ignored)."""
        return Footprint.square(self.size)


@dataclass(frozen=True)
class Scenario:
    """A rearrangement problem.

    ``assignment`` (optional) maps robot ids to the ordered block ids each
    robot must deliver; ``cell_size`` (optional, m) is the task-assignment grid
    the scenario was designed for; ``car`` (optional) the car the scenario is
    for, where it is not the MuSHR default (an imported CL-CBS instance's);
    ``provenance`` records where it came from.
    """

    name: str
    workspace: Workspace
    robots: tuple[Robot, ...]
    blocks: tuple[Block, ...]
    assignment: Mapping[str, tuple[str, ...]] | None = None
    cell_size: float | None = None
    description: str = ""
    provenance: Mapping[str, Any] = field(default_factory=dict, compare=False)
    car: CarParams | None = None

    @property
    def robot_ids(self) -> list[str]:
        return [r.id for r in self.robots]

    @property
    def block_ids(self) -> list[str]:
        return [b.id for b in self.blocks]

    def robot(self, robot_id: str) -> Robot:
        for r in self.robots:
            if r.id == robot_id:
                return r
        raise KeyError(robot_id)

    def block(self, block_id: str) -> Block:
        for b in self.blocks:
            if b.id == block_id:
                return b
        raise KeyError(block_id)

    @property
    def tasks(self) -> list[Task]:
        return [b.task for b in self.blocks]

    def robot_starts(self) -> NDArray[np.float64]:
        """Start poses ``(n_robots, 3)``."""
        return np.array([r.start.as_tuple() for r in self.robots], dtype=float).reshape(-1, 3)

    def with_robot_starts(self, starts: ArrayLike) -> Scenario:
        """A copy with the robots' start poses replaced (``(n_robots, 3)``), e.g. perturbed."""
        starts = np.asarray(starts, dtype=float).reshape(len(self.robots), 3)
        robots = tuple(Robot(r.id, Pose.from_array(p), r.goal) for r, p in zip(self.robots, starts, strict=False))
        return replace(self, robots=robots)

    def to_dict(self) -> dict[str, Any]:
        """The normalized scenario as plain JSON-able data (``pushr scenario validate --json``)."""
        return {
            "name": self.name,
            "description": self.description,
            "bounds": self.workspace.bounds.as_list(),
            "arena": self.workspace.arena.as_list(),
            "obstacles": [obstacle_dict(o) for o in self.workspace.obstacles],
            "cell_size": self.cell_size,
            "robots": [robot_dict(r) for r in self.robots],
            "blocks": [
                {
                    "id": b.id,
                    "start": list(b.start),
                    "goal": list(b.goal),
                    "push_heading": b.push_heading,
                    "goal_heading": b.goal_heading,
                    "size": b.size,
                }
                for b in self.blocks
            ],
            "assignment": None if self.assignment is None else {k: list(v) for k, v in self.assignment.items()},
            "provenance": dict(self.provenance),
            **({"car": car_dict(self.car)} if self.car is not None else {}),
        }


def obstacle_dict(o: Obstacle) -> dict[str, Any]:
    """An obstacle as plain data: ``{id, center, radius}`` for a disc, ``{id, center, size, yaw}`` else."""
    if o.radius is not None:
        return {"id": o.id, "center": list(o.center), "radius": o.radius}
    return {"id": o.id, "center": list(o.center), "size": list(o.size), "yaw": o.yaw}


def robot_dict(r: Robot) -> dict[str, Any]:
    """A robot as plain data: ``{id, start}`` and its ``goal`` where it has one."""
    out: dict[str, Any] = {"id": r.id, "start": list(r.start.as_tuple())}
    if r.goal is not None:
        out["goal"] = list(r.goal.as_tuple())
    return out


CAR_KEYS = ("wheelbase", "bumper_offset", "width", "rear_overhang", "v_max", "steer_max", "steer_push")


def car_dict(car: CarParams) -> dict[str, float]:
    """A car as plain data (every :class:`CarParams` field)."""
    return {k: getattr(car, k) for k in CAR_KEYS}


# ---- validation ---------------------------------------------------------------------
def _fmt(xy: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:g}" for v in xy) + "]"


def validate(scenario: Scenario, car: CarParams | None = None) -> Scenario:
    """Check a scenario's meaning; return it unchanged or raise :class:`ScenarioError`.

    Checks: at least one robot and one block; unique ids; the arena contains
    the bounds; every block start and goal in the bounds; every
    start footprint (car rectangle, block square) in the arena and clear of
    obstacles; no two blocks overlapping; no two goals overlapping (two blocks
    cannot share a goal); no robot overlapping another robot or a block at the
    start; a block's goal distinct from its start; the car inside the arena and
    clear of obstacles at each block's contact pose, pre-contact pose and
    run-in, and (with the block) at its delivery pose (:func:`_check_push_poses`);
    a fixed assignment that names known robots and assigns every block exactly once.
    """
    car = car or scenario.car or CarParams()
    ws = scenario.workspace
    if not scenario.robots:
        raise ScenarioError("robots", "at least one robot is required")
    if not scenario.blocks and not any(r.goal is not None for r in scenario.robots):
        raise ScenarioError("blocks", "at least one block is required (or a robot with a goal: navigation)")
    if not ws.arena.contains_rect(ws.bounds):
        raise ScenarioError(
            "workspace.arena", f"{ws.arena.as_list()} must contain workspace.bounds {ws.bounds.as_list()}"
        )

    _check_unique_ids(scenario)
    _check_sizes(scenario)
    _check_block_widths(scenario, car)

    bounds, arena = ws.bounds, ws.arena.as_array()

    def clear_of_obstacles(placed: NDArray[np.float64], where: str) -> None:
        if (hit := _obstacle_hit(placed, ws)) is not None:
            raise ScenarioError(where, f"overlaps obstacle '{hit}'")

    # Robots: footprint in the arena, clear of obstacles.  The start's reference point
    # may leave the bounds: upstream robots start on the boundary and trials perturb
    # the starts by up to 5 cm.
    car_fp = Footprint.car(car)
    robot_boxes = car_fp.place(scenario.robot_starts())
    for i, r in enumerate(scenario.robots):
        where = f"robots[{r.id}].start"
        if not footprint_inside(robot_boxes[i], arena):
            raise ScenarioError(where, f"car footprint leaves workspace.arena {ws.arena.as_list()}")
        clear_of_obstacles(robot_boxes[i], where)
    _check_robot_goals(scenario, car_fp)

    # Blocks: start and goal in bounds, squares in the arena, clear of obstacles.
    blocks = scenario.blocks
    start_boxes = np.array([b.footprint.place([*b.start, 0.0]) for b in blocks]).reshape(-1, 1, 6)
    goal_boxes = np.array([b.footprint.place([*b.goal, 0.0]) for b in blocks]).reshape(-1, 1, 6)
    for i, b in enumerate(blocks):
        for key, xy, placed in (("start", b.start, start_boxes[i]), ("goal", b.goal, goal_boxes[i])):
            where = f"blocks[{b.id}].{key}"
            if not bounds.contains_point(*xy):
                raise ScenarioError(where, f"{_fmt(xy)} is outside workspace.bounds {bounds.as_list()}")
            if not footprint_inside(placed, arena):
                raise ScenarioError(where, f"block square leaves workspace.arena {ws.arena.as_list()}")
            clear_of_obstacles(placed, where)
        if math.dist(b.start, b.goal) < 1e-6:
            raise ScenarioError(f"blocks[{b.id}].goal", f"{_fmt(b.goal)} coincides with the block's start")

    # Pairs: blocks, goals, robots among themselves, then robots against blocks.
    if pair := _first_pair(pairwise_overlap(start_boxes)):
        i, j = pair
        raise ScenarioError(f"blocks[{blocks[j].id}].start", f"{_fmt(blocks[j].start)} overlaps block '{blocks[i].id}'")
    if pair := _first_pair(pairwise_overlap(goal_boxes)):
        i, j = pair
        raise ScenarioError(
            f"blocks[{blocks[j].id}].goal", f"{_fmt(blocks[j].goal)} overlaps the goal of block '{blocks[i].id}'"
        )
    robots = scenario.robots
    if pair := _first_pair(pairwise_overlap(robot_boxes)):
        i, j = pair
        raise ScenarioError(f"robots[{robots[j].id}].start", f"car footprint overlaps robot '{robots[i].id}'")
    if pair := _first_pair(footprints_overlap(robot_boxes[:, None], start_boxes[None, :])):
        i, j = pair
        raise ScenarioError(f"robots[{robots[i].id}].start", f"car footprint overlaps block '{blocks[j].id}'")

    for b in blocks:
        _check_push_poses(b, car, ws)
    _check_assignment(scenario)
    _check_cell_size(scenario)
    return scenario


def _fmt_pose(pose: Pose) -> str:
    return f"[{pose.x:.3f}, {pose.y:.3f}, {pose.yaw:.4f}]"


def _obstacle_hit(placed: NDArray[np.float64], ws: Workspace) -> str | None:
    """The id of the first obstacle the placed footprint ``(nb, 6)`` overlaps (exactly, discs as discs), or None."""
    if not ws.obstacles:
        return None
    hits = ws.obstacle_hits(placed)
    return ws.obstacles[int(np.argmax(hits))].id if hits.any() else None


def _check_robot_goals(scenario: Scenario, car_fp: Footprint) -> None:
    """Robot goals: the reference point in the bounds, the car in the arena and clear of obstacles, no two goals
    overlapping.  (A start and a goal may overlap: one robot leaves before the other arrives.)"""
    ws = scenario.workspace
    with_goal = [r for r in scenario.robots if r.goal is not None]
    boxes = car_fp.place(np.array([r.goal.as_tuple() for r in with_goal if r.goal is not None]).reshape(-1, 3))
    for r, placed in zip(with_goal, boxes, strict=True):
        assert r.goal is not None
        where = f"robots[{r.id}].goal"
        if not ws.bounds.contains_point(r.goal.x, r.goal.y):
            raise ScenarioError(where, f"{_fmt_pose(r.goal)} is outside workspace.bounds {ws.bounds.as_list()}")
        if not footprint_inside(placed, ws.arena.as_array()):
            raise ScenarioError(where, f"car footprint leaves workspace.arena {ws.arena.as_list()}")
        if (hit := _obstacle_hit(placed, ws)) is not None:
            raise ScenarioError(where, f"car footprint at {_fmt_pose(r.goal)} overlaps obstacle '{hit}'")
    if pair := _first_pair(pairwise_overlap(boxes)):
        i, j = pair
        raise ScenarioError(
            f"robots[{with_goal[j].id}].goal", f"car footprint overlaps the goal of robot '{with_goal[i].id}'"
        )


def _check_push_poses(block: Block, car: CarParams, ws: Workspace) -> None:
    """The poses the planner must reach to push ``block`` hold the car inside the arena and off obstacles.

    The planner pushes a block on one heading only (its ``push_heading``, else the start-to-goal
    direction; :mod:`pushr.planning.model`) and delivers it on one (``goal_heading``, else the same
    direction), so each of these poses is a necessary condition of any plan: the car at the contact
    pose (rear axle ``car.axle_to_block(size)`` behind the block's centre), at the pre-contact pose
    ``RUN_IN`` m further back and everywhere on the straight run-in between them, and the car with the
    block on its bumper at the delivery pose.  Other blocks are not obstacles here: whether they are in
    the way depends on who pushes them first.
    """
    task = block.task
    offset = car.axle_to_block(block.size)
    arena = ws.arena.as_array()
    contact = task.contact_pose(offset)
    pre = contact.forward(-RUN_IN)
    car_fp = Footprint.car(car)
    # The car swept along the run-in: its rectangle stretched RUN_IN m backwards (exact for a straight drive).
    run_in = Footprint(((-car.rear_overhang - RUN_IN, car.front, -0.5 * car.width, 0.5 * car.width),))
    heading = f"push heading {task.push_heading:.4f} rad"
    checks = (
        (f"blocks[{block.id}].start", f"at the contact pose {_fmt_pose(contact)} ({heading})", car_fp, contact),
        (
            f"blocks[{block.id}].start",
            f"at the pre-contact pose {_fmt_pose(pre)} ({RUN_IN:g} m run-in before contact, {heading})",
            car_fp,
            pre,
        ),
        (f"blocks[{block.id}].start", f"on the {RUN_IN:g} m run-in to contact ({heading})", run_in, contact),
        (
            f"blocks[{block.id}].goal",
            f"with the block at the delivery pose {_fmt_pose(task.delivery_pose(offset))} "
            f"(delivery heading {task.delivery_heading:.4f} rad)",
            Footprint.car_pushing(car, block.size),
            task.delivery_pose(offset),
        ),
    )
    for where, what, footprint, pose in checks:
        placed = footprint.place(pose.as_tuple())
        if not footprint_inside(placed, arena):
            raise ScenarioError(where, f"car footprint {what} leaves workspace.arena {ws.arena.as_list()}")
        if (hit := _obstacle_hit(placed, ws)) is not None:
            raise ScenarioError(where, f"car footprint {what} overlaps obstacle '{hit}'")


def _first_pair(hits: NDArray[np.bool_]) -> tuple[int, int] | None:
    """The first ``(i, j)`` with ``hits[i, j]`` (row-major), or None."""
    found = np.argwhere(hits)
    return (int(found[0][0]), int(found[0][1])) if len(found) else None


def _check_sizes(scenario: Scenario) -> None:
    for b in scenario.blocks:
        if not (0.0 < b.size <= 1.0):
            raise ScenarioError(f"blocks[{b.id}].size", f"must be in (0, 1] m, got {b.size:g}")
    for o in scenario.workspace.obstacles:
        if o.radius is not None and not o.radius > 0.0:
            raise ScenarioError(f"workspace.obstacles[{o.id}].radius", f"must be > 0, got {o.radius:g}")
        if not (o.size[0] > 0.0 and o.size[1] > 0.0):
            raise ScenarioError(f"workspace.obstacles[{o.id}].size", f"sizes must be > 0, got {list(o.size)}")


def _check_block_widths(scenario: Scenario, car: CarParams) -> None:
    """Blocks may differ in size, but none may be wider than the bumper: the pushing model (the motion cone and
    the stable steering limit of :mod:`pushing_mechanics`) assumes the block's whole face on the bumper."""
    for b in scenario.blocks:
        if b.size > car.width + 1e-9:
            raise ScenarioError(
                f"blocks[{b.id}].size",
                f"{b.size:g} m is wider than the car's {car.width:g} m bumper; the pushing model needs the "
                "block's whole face on the bumper",
            )


def _check_unique_ids(scenario: Scenario) -> None:
    seen: dict[str, str] = {}
    groups: list[tuple[str, Sequence[str]]] = [
        ("robots", scenario.robot_ids),
        ("blocks", scenario.block_ids),
        ("workspace.obstacles", [o.id for o in scenario.workspace.obstacles]),
    ]
    for group, ids in groups:
        for index, ident in enumerate(ids):
            if not ident:
                raise ScenarioError(f"{group}[{index}].id", "must be a non-empty string")
            if ident in seen:
                other = seen[ident]
                problem = f"duplicate id '{ident}'" if other == group else f"id '{ident}' is already used in {other}"
                raise ScenarioError(f"{group}[{index}].id", problem)
            seen[ident] = group


def _check_assignment(scenario: Scenario) -> None:
    if scenario.assignment is None:
        return
    robots, blocks = set(scenario.robot_ids), set(scenario.block_ids)
    owner: dict[str, str] = {}
    for robot_id, block_ids in scenario.assignment.items():
        if robot_id not in robots:
            raise ScenarioError(f"assignment.{robot_id}", f"unknown robot id '{robot_id}'")
        for block_id in block_ids:
            if block_id not in blocks:
                raise ScenarioError(f"assignment.{robot_id}", f"unknown block id '{block_id}'")
            if block_id in owner:
                raise ScenarioError(
                    f"assignment.{robot_id}", f"block '{block_id}' is already assigned to '{owner[block_id]}'"
                )
            owner[block_id] = robot_id
    missing = [b for b in scenario.block_ids if b not in owner]
    if missing:
        raise ScenarioError("assignment", f"block '{missing[0]}' is not assigned to any robot")


def _check_cell_size(scenario: Scenario) -> None:
    if scenario.cell_size is None:
        return
    b = scenario.workspace.bounds
    if not (0.0 < scenario.cell_size <= min(b.width, b.height)):
        raise ScenarioError("cell_size", f"must be in (0, {min(b.width, b.height):g}] m, got {scenario.cell_size:g}")
