"""An independent checker for ``pushr-plan/1`` plan files (docs/plan-format.md).

The checker re-derives every claim of a plan from its states alone, with the
project's footprint primitive (:mod:`pushr.models.footprint`) and the exact shortest
Dubins / Reeds-Shepp path lengths (:mod:`pushr.models.curves`).  It shares no
collision or search code with the planner, so a planner bug cannot vouch for
itself.

Units and frames: metres, seconds, radians; world frame, CCW yaw; a state is
the rear-axle pose.  The phase of state k governs the motion k -> k+1.

Checks, in order (the :class:`Violation` kinds):

``format``
    required keys, types and finite numbers; known phases, robots and blocks; where the plan lists
    ``block_offsets``, each block's entry is car front + half the block's ``size`` (within 1e-6 m).
    Nothing else is checked when the format is broken.
``time_grid``
    equal state counts for all robots (nothing else is checked otherwise) and
    ``t_k = k * dt``.
``kinematics``
    every moving step k -> k+1 has a shortest path (Dubins when the phase of
    state k forbids reversing, else Reeds-Shepp) with turning radius
    ``wheelbase / tan(steer_limit)`` no longer than ``v_max * dt``.
``wait``
    a robot in phase ``wait`` does not move.
``collision_robot``, ``collision_block``
    at every state and at 1/4, 1/2 and 3/4 of every step (poses along the same
    shortest path), the robots' footprints (car, plus the pushed block while
    pushing) must not interpenetrate each other, the resting blocks or the
    scenario's static obstacles (reported as ``collision_block`` too).
    Touching is allowed (:data:`pushr.models.footprint.DEFAULT_TOL`).
``arena``
    every footprint stays inside the scenario's arena.
``contact``
    a push starts with the block centre (car front + half the block's size
    ahead of the rear axle) within 1 cm of where the block rests.
``delivery``
    a push ends (at the state after its last push state) with the block centre
    within 0.1 m of the block's goal.
``assignment``
    each robot pushes exactly its blocks of ``plan["assignment"]``, in order,
    each once; every block is pushed.  (A scenario's fixed assignment is not
    required: a plan may use any assignment, e.g. ECBS-TA's.)

Every block is checked at its own ``size`` (a scenario may mix sizes): its square, its place on the bumper
(car front + size / 2 ahead of the rear axle) and the pushing footprint (car plus that square).

Block model: a block rests at its start until its first push begins, then is
part of the pusher's footprint (a square flush on the bumper, oriented with
the car) for every push state and every interpolated point of a push step, and
rests front + size / 2 ahead of the delivery state's pose, oriented with the
car, from the delivery state on.  A block's orientation is not part of the
scenario; a resting block is taken to be oriented like the car at its push's
contact state (before the push) or delivery state (after it), so a bumper
flush against a block face touches it without penetrating.  A block that is
never pushed rests at its start oriented along its push heading.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.models.car import CarParams
from pushr.models.curves import curve_length, curve_poses
from pushr.models.footprint import Footprint, footprint_inside, footprints_overlap
from pushr.models.pose import wrap_scalar
from pushr.util.errors import FieldError, InputError

FORMAT = "pushr-plan/1"
PHASES = ("approach", "push", "backoff", "wait")
KINDS = (
    "format",
    "time_grid",
    "kinematics",
    "wait",
    "collision_robot",
    "collision_block",
    "arena",
    "contact",
    "delivery",
    "assignment",
)

TIME_TOL = 1e-6  # s, |t_k - k dt|
LENGTH_TOL = 1e-6  # m, slack on v_max * dt
POSE_EPS = 1e-9  # m and rad: two poses this close are the same (a wait)
CONTACT_TOL = 0.01  # m, block centre at the contact state vs. where the block rests
DELIVERY_TOL = 0.1  # m, block centre at the delivery state vs. its goal
FRACTIONS = (0.25, 0.5, 0.75)  # interpolated points of each step, as fractions of its path length
SAMPLES_PER_STEP = len(FRACTIONS) + 1
MAX_PER_KIND = 20  # reported violations per kind; the rest are counted


@dataclass(frozen=True)
class Violation:
    """One thing wrong with a plan.

    ``kind`` is one of :data:`KINDS`; ``robot`` the robot concerned (None for
    plan-wide problems); ``t`` the time (s) of the state concerned, or of the
    start of the step containing an interpolated point; ``message`` one line
    with the numbers involved (metres, seconds, radians).
    """

    kind: str
    robot: str | None
    t: float | None
    message: str

    def __post_init__(self) -> None:
        # Ids and values come from the plan file: keep the message on one line whatever they contain.
        object.__setattr__(self, "message", self.message.replace("\r", "\\r").replace("\n", "\\n"))


# ---- the parsed plan ------------------------------------------------------------------
@dataclass(frozen=True)
class _Profile:
    """A phase's motion limits: rear-axle turning radius (m) and whether reversing is allowed."""

    radius: float
    reverse: bool


@dataclass(frozen=True)
class _Block:
    """A scenario block: start and goal centres (m), side (m), default resting yaw (rad)."""

    id: str
    start: tuple[float, float]
    goal: tuple[float, float]
    size: float
    heading: float


@dataclass(frozen=True)
class _Robot:
    """A robot's states: times ``(n,)`` (s), rear-axle poses ``(n, 3)``, phases and blocks."""

    id: str
    times: NDArray[np.float64]
    poses: NDArray[np.float64]
    phases: tuple[str, ...]
    blocks: tuple[str | None, ...]


@dataclass(frozen=True)
class _Plan:
    """A plan whose format is valid, in typed form."""

    dt: float
    car: CarParams
    block_offset: float
    profiles: dict[str, _Profile]
    arena: tuple[float, float, float, float]
    obstacles: tuple[tuple[str, NDArray[np.float64]], ...]  # id, placed footprint (1, 6)
    blocks: tuple[_Block, ...]
    robots: tuple[_Robot, ...]
    assignment: dict[str, tuple[str, ...]]

    def block(self, block_id: str) -> _Block:
        return next(b for b in self.blocks if b.id == block_id)

    def block_index(self, block_id: str) -> int:
        return next(i for i, b in enumerate(self.blocks) if b.id == block_id)

    def offset(self, block_id: str) -> float:
        """Rear axle to the centre of this block flush on the bumper (m): car front + half the block's size."""
        return self.car.front + 0.5 * self.block(block_id).size


@dataclass(frozen=True)
class _Push:
    """A maximal run of push states of one robot with one block.

    ``first`` is the contact state's index, ``delivery`` the index of the state
    after the run's last push state (None when the robot still pushes at its last state).
    """

    robot: int
    block: str
    first: int
    delivery: int | None


# ---- format ---------------------------------------------------------------------------
def _show(value: Any) -> str:
    """A short repr of a JSON value for messages."""
    try:
        text = repr(value)
    except ValueError:  # an integer beyond Python's digit limit
        return "<a huge number>"
    return text if len(text) <= 40 else text[:37] + "..."


class _Reader:
    """Reads JSON values into typed ones, collecting one-line ``field: problem`` descriptions."""

    def __init__(self) -> None:
        self.problems: list[str] = []

    def fail(self, where: str, problem: str) -> None:
        self.problems.append(f"{where}: {problem}")

    def obj(self, value: Any, where: str) -> Mapping[str, Any] | None:
        if isinstance(value, Mapping):
            return value
        self.fail(where, f"expected an object, got {_show(value)}")
        return None

    def key(self, obj: Mapping[str, Any], key: str, where: str) -> tuple[bool, Any]:
        """``(True, obj[key])``, or ``(False, None)`` and a problem when the key is missing."""
        if key in obj:
            return True, obj[key]
        self.fail(where, f"missing key '{key}'")
        return False, None

    def number(self, value: Any, where: str, low: float | None = None, strict: bool = False) -> float | None:
        """A finite number, optionally ``>= low`` (``> low`` when ``strict``)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(where, f"expected a number, got {_show(value)}")
            return None
        try:
            v = float(value)
        except OverflowError:
            self.fail(where, f"number out of range: {_show(value)}")
            return None
        if not math.isfinite(v):
            self.fail(where, f"must be finite, got {v}")
            return None
        if low is not None and (v <= low if strict else v < low):
            self.fail(where, f"must be {'>' if strict else '>='} {low:g}, got {v:g}")
            return None
        return v

    def field_number(
        self, obj: Mapping[str, Any], key: str, where: str, low: float | None = None, strict: bool = False
    ) -> float | None:
        found, value = self.key(obj, key, where)
        return self.number(value, f"{where}.{key}", low, strict) if found else None

    def vector(self, value: Any, where: str, n: int) -> tuple[float, ...] | None:
        """A list of ``n`` finite numbers."""
        if not isinstance(value, list) or len(value) != n:
            self.fail(where, f"expected a list of {n} numbers, got {_show(value)}")
            return None
        items = [self.number(v, f"{where}[{i}]") for i, v in enumerate(value)]
        return None if any(v is None for v in items) else tuple(float(v) for v in items if v is not None)

    def string(self, value: Any, where: str) -> str | None:
        if isinstance(value, str) and value:
            return value
        self.fail(where, f"expected a non-empty string, got {_show(value)}")
        return None


def _read_car(plan: Mapping[str, Any], r: _Reader) -> tuple[CarParams, float] | None:
    """The car's geometry and speed limit, and ``block_offset`` (m)."""
    found, raw = r.key(plan, "car", "plan")
    car = r.obj(raw, "car") if found else None
    if car is None:
        return None
    wheelbase = r.field_number(car, "wheelbase", "car", 0.0, strict=True)
    width = r.field_number(car, "width", "car", 0.0, strict=True)
    front = r.field_number(car, "front", "car")
    rear = r.field_number(car, "rear", "car", 0.0)
    offset = r.field_number(car, "block_offset", "car", 0.0, strict=True)
    v_max = r.field_number(car, "v_max", "car", 0.0, strict=True)
    if wheelbase is None or width is None or front is None or rear is None or offset is None or v_max is None:
        return None
    if front < wheelbase:
        r.fail(
            "car.front",
            f"must be >= car.wheelbase {wheelbase:g} (the bumper is ahead of the front axle), got {front:g}",
        )
        return None
    try:
        params = CarParams(
            wheelbase=wheelbase, bumper_offset=front - wheelbase, width=width, rear_overhang=rear, v_max=v_max
        )
    except InputError as err:
        r.fail("car", str(err))
        return None
    return params, offset


def _read_profiles(plan: Mapping[str, Any], r: _Reader) -> dict[str, tuple[float, bool]]:
    """Each phase's ``(steer_limit (rad), reverse)``."""
    found, raw = r.key(plan, "phases", "plan")
    phases = r.obj(raw, "phases") if found else None
    if phases is None:
        return {}
    out: dict[str, tuple[float, bool]] = {}
    for name, spec in phases.items():
        where = f"phases.{name}"
        if name not in PHASES:
            r.fail(where, f"unknown phase (known: {', '.join(PHASES)})")
            continue
        entry = r.obj(spec, where)
        if entry is None:
            continue
        limit = r.field_number(entry, "steer_limit", where, 0.0, strict=True)
        if limit is not None and limit >= math.pi / 2:
            r.fail(f"{where}.steer_limit", f"must be < pi/2 rad, got {limit:g}")
            limit = None
        found, reverse = r.key(entry, "reverse", where)
        if found and not isinstance(reverse, bool):
            r.fail(f"{where}.reverse", f"expected true or false, got {_show(reverse)}")
            found = False
        if limit is not None and found:
            out[name] = (limit, reverse)
    return out


def _read_block(raw: Any, where: str, r: _Reader) -> _Block | None:
    block = r.obj(raw, where)
    if block is None:
        return None
    found_id, ident = r.key(block, "id", where)
    ident = r.string(ident, f"{where}.id") if found_id else None
    found, start = r.key(block, "start", where)
    start = r.vector(start, f"{where}.start", 2) if found else None
    found, goal = r.key(block, "goal", where)
    goal = r.vector(goal, f"{where}.goal", 2) if found else None
    size = r.field_number(block, "size", where, 0.0, strict=True)
    heading = block.get("push_heading")
    if heading is not None:
        heading = r.number(heading, f"{where}.push_heading")
    if ident is None or start is None or goal is None or size is None:
        return None
    if heading is None:
        heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    return _Block(ident, (start[0], start[1]), (goal[0], goal[1]), size, wrap_scalar(heading))


def _read_obstacle(raw: Any, where: str, r: _Reader) -> tuple[str, NDArray[np.float64]] | None:
    """An obstacle's id and placed rectangle ``(1, 6)``."""
    obstacle = r.obj(raw, where)
    if obstacle is None:
        return None
    found, ident = r.key(obstacle, "id", where)
    ident = r.string(ident, f"{where}.id") if found else None
    found, center = r.key(obstacle, "center", where)
    center = r.vector(center, f"{where}.center", 2) if found else None
    found, size = r.key(obstacle, "size", where)
    size = r.vector(size, f"{where}.size", 2) if found else None
    yaw = r.number(obstacle.get("yaw", 0.0), f"{where}.yaw")
    if ident is None or center is None or size is None or yaw is None:
        return None
    if min(size) <= 0.0:
        r.fail(f"{where}.size", f"sizes must be > 0, got {list(size)}")
        return None
    return ident, Footprint.rectangle(size[0], size[1]).place([center[0], center[1], yaw])


def _read_ids(raw: Any, where: str, r: _Reader) -> tuple[str, ...] | None:
    """A list of ids."""
    if not isinstance(raw, list):
        r.fail(where, f"expected a list of ids, got {_show(raw)}")
        return None
    ids = [r.string(v, f"{where}[{i}]") for i, v in enumerate(raw)]
    return None if any(i is None for i in ids) else tuple(i for i in ids if i is not None)


def _read_assignment(
    raw: Any, where: str, robots: Sequence[str], blocks: Sequence[str], r: _Reader
) -> dict[str, tuple[str, ...]] | None:
    """An assignment ``{robot: [block, ...]}`` naming known robots and blocks, or None on problems."""
    table = r.obj(raw, where)
    if table is None:
        return None
    out: dict[str, tuple[str, ...]] = {}
    for robot, ids in table.items():
        if robot not in robots:
            r.fail(f"{where}.{robot}", "not a robot of the scenario")
            continue
        listed = _read_ids(ids, f"{where}.{robot}", r)
        for block in listed or ():
            if block not in blocks:
                r.fail(f"{where}.{robot}", f"unknown block '{block}'")
        if listed is not None:
            out[robot] = listed
    return out


@dataclass(frozen=True)
class _Scene:
    """The parts of the scenario the checker needs."""

    arena: tuple[float, float, float, float]
    obstacles: tuple[tuple[str, NDArray[np.float64]], ...]
    blocks: tuple[_Block, ...]
    robot_ids: tuple[str, ...]


def _unique(ids: Sequence[str], where: str, r: _Reader) -> None:
    seen: set[str] = set()
    for i, ident in enumerate(ids):
        if ident in seen:
            r.fail(f"{where}[{i}].id", f"duplicate id '{ident}'")
        seen.add(ident)


def _read_scene(plan: Mapping[str, Any], r: _Reader) -> _Scene | None:
    found, raw = r.key(plan, "scenario", "plan")
    scenario = r.obj(raw, "scenario") if found else None
    if scenario is None:
        return None
    found, arena = r.key(scenario, "arena", "scenario")
    arena = r.vector(arena, "scenario.arena", 4) if found else None
    if arena is not None and not (arena[2] > arena[0] and arena[3] > arena[1]):
        r.fail(
            "scenario.arena", f"expected [xmin, ymin, xmax, ymax] with xmax > xmin and ymax > ymin, got {list(arena)}"
        )
        arena = None
    found, raw_blocks = r.key(scenario, "blocks", "scenario")
    blocks: list[_Block | None] = []
    if found and (not isinstance(raw_blocks, list) or not raw_blocks):
        r.fail("scenario.blocks", f"expected a non-empty list, got {_show(raw_blocks)}")
    elif found:
        blocks = [_read_block(b, f"scenario.blocks[{i}]", r) for i, b in enumerate(raw_blocks)]
    found, raw_robots = r.key(scenario, "robots", "scenario")
    robot_ids: list[str | None] = []
    if found and (not isinstance(raw_robots, list) or not raw_robots):
        r.fail("scenario.robots", f"expected a non-empty list, got {_show(raw_robots)}")
    elif found:
        for i, robot in enumerate(raw_robots):
            entry = r.obj(robot, f"scenario.robots[{i}]")
            has_id, ident = r.key(entry, "id", f"scenario.robots[{i}]") if entry is not None else (False, None)
            robot_ids.append(r.string(ident, f"scenario.robots[{i}].id") if has_id else None)
    raw_obstacles = scenario.get("obstacles") or []
    obstacles: list[tuple[str, NDArray[np.float64]] | None] = []
    if not isinstance(raw_obstacles, list):
        r.fail("scenario.obstacles", f"expected a list, got {_show(raw_obstacles)}")
    else:
        obstacles = [_read_obstacle(o, f"scenario.obstacles[{i}]", r) for i, o in enumerate(raw_obstacles)]
    good_blocks = tuple(b for b in blocks if b is not None)
    good_robots = tuple(i for i in robot_ids if i is not None)
    _unique([b.id for b in good_blocks], "scenario.blocks", r)
    _unique(good_robots, "scenario.robots", r)
    if arena is None or None in blocks or None in robot_ids or None in obstacles:
        return None
    xmin, ymin, xmax, ymax = arena
    kept = tuple(o for o in obstacles if o is not None)
    return _Scene((xmin, ymin, xmax, ymax), kept, good_blocks, good_robots)


OFFSET_TOL = 1e-6  # m, a listed block offset vs. car front + size / 2


def _read_block_offsets(plan: Mapping[str, Any], car: CarParams, blocks: Sequence[_Block], r: _Reader) -> None:
    """The optional ``block_offsets`` table (block id -> m): every block listed, each at car front + size / 2."""
    if "block_offsets" not in plan:
        return  # files before the key: the offsets follow from the blocks' sizes
    table = r.obj(plan["block_offsets"], "block_offsets")
    if table is None:
        return
    sizes = {b.id: b.size for b in blocks}
    for ident in table:
        if ident not in sizes:
            r.fail(f"block_offsets.{ident}", "not a block of the scenario")
    for ident, size in sizes.items():
        if ident not in table:
            r.fail("block_offsets", f"missing block '{ident}'")
            continue
        value = r.number(table[ident], f"block_offsets.{ident}")
        expected = car.front + 0.5 * size
        if value is not None and abs(value - expected) > OFFSET_TOL:
            r.fail(
                f"block_offsets.{ident}",
                f"{value:g} m, but a {size:g} m block flush on the bumper is at car.front + size/2 = {expected:g} m",
            )


def _read_state(
    raw: Any, where: str, defined: Collection[str], blocks: Sequence[str], r: _Reader
) -> tuple[float, float, float, float, str, str | None] | None:
    """One state: ``(t, x, y, yaw, phase, block)``; ``defined`` are the phases the plan defines."""
    state = r.obj(raw, where)
    if state is None:
        return None
    values = [r.field_number(state, key, where) for key in ("t", "x", "y", "yaw")]
    found, phase = r.key(state, "phase", where)
    if found and phase not in PHASES:
        r.fail(f"{where}.phase", f"unknown phase {_show(phase)} (known: {', '.join(PHASES)})")
        found = False
    elif found and phase not in defined:
        r.fail(f"{where}.phase", f"phase '{phase}' is not defined in phases")
        found = False
    has_block, block = r.key(state, "block", where)
    if has_block and block is not None and block not in blocks:
        r.fail(f"{where}.block", f"unknown block {_show(block)}")
        has_block = False
    elif has_block and found and phase == "push" and block is None:
        r.fail(f"{where}.block", "a push state must name its block")
        has_block = False
    t, x, y, yaw = values
    if t is None or x is None or y is None or yaw is None or not found or not has_block:
        return None
    return t, x, y, yaw, phase, block


def _read_robot(robot_id: str, raw: Any, defined: Collection[str], blocks: Sequence[str], r: _Reader) -> _Robot | None:
    where = f"robots.{robot_id}"
    entry = r.obj(raw, where)
    found, states = r.key(entry, "states", where) if entry is not None else (False, None)
    if not found:
        return None
    if not isinstance(states, list) or not states:
        r.fail(f"{where}.states", f"expected a non-empty list, got {_show(states)}")
        return None
    read = [_read_state(s, f"{where}.states[{k}]", defined, blocks, r) for k, s in enumerate(states)]
    if any(s is None for s in read):
        return None
    good = [s for s in read if s is not None]
    times = np.array([s[0] for s in good], dtype=float)
    poses = np.array([s[1:4] for s in good], dtype=float).reshape(-1, 3)
    return _Robot(robot_id, times, poses, tuple(s[4] for s in good), tuple(s[5] for s in good))


def _read_robots(
    plan: Mapping[str, Any], scene: _Scene, defined: Collection[str], r: _Reader
) -> tuple[_Robot, ...] | None:
    """The robots' states, in the scenario's robot order."""
    found, raw = r.key(plan, "robots", "plan")
    robots = r.obj(raw, "robots") if found else None
    if robots is None:
        return None
    for robot_id in robots:
        if robot_id not in scene.robot_ids:
            r.fail(f"robots.{robot_id}", "not a robot of the scenario")
    block_ids = [b.id for b in scene.blocks]
    out: list[_Robot | None] = []
    for robot_id in scene.robot_ids:
        if robot_id not in robots:
            r.fail("robots", f"missing robot '{robot_id}' of the scenario")
            out.append(None)
        else:
            out.append(_read_robot(robot_id, robots[robot_id], defined, block_ids, r))
    return None if None in out else tuple(x for x in out if x is not None)


def _read_plan(plan: Any, r: _Reader) -> _Plan | None:
    """The plan in typed form, or None (with ``r.problems``) when its format is broken."""
    if not isinstance(plan, Mapping):
        r.fail("plan", f"expected a JSON object, got {_show(plan)}")
        return None
    found, fmt = r.key(plan, "format", "plan")
    if found and fmt != FORMAT:
        r.fail("format", f"expected '{FORMAT}', got {_show(fmt)}")
    found, dt = r.key(plan, "dt", "plan")
    dt = r.number(dt, "dt", 0.0, strict=True) if found else None
    car = _read_car(plan, r)
    profiles = _read_profiles(plan, r)
    scene = _read_scene(plan, r)
    if scene is None:
        return None
    # Phases that are defined but malformed were reported already; a missing "phases" too.
    phases = plan.get("phases")
    defined = list(phases) if isinstance(phases, Mapping) else PHASES
    robots = _read_robots(plan, scene, defined, r)
    found, raw = r.key(plan, "assignment", "plan")
    assignment = (
        _read_assignment(raw, "assignment", scene.robot_ids, [b.id for b in scene.blocks], r) if found else None
    )
    if car is not None:
        _read_block_offsets(plan, car[0], scene.blocks, r)
    if r.problems or dt is None or car is None or robots is None or assignment is None:
        return None
    params, offset = car
    radius = {name: _Profile(params.wheelbase / math.tan(limit), rev) for name, (limit, rev) in profiles.items()}
    return _Plan(
        dt,
        params,
        offset,
        radius,
        scene.arena,
        scene.obstacles,
        scene.blocks,
        robots,
        assignment,
    )


# ---- helpers --------------------------------------------------------------------------
def _ahead(pose: NDArray[np.float64], distance: float) -> NDArray[np.float64]:
    """The pose ``distance`` metres ahead of ``pose`` ``(3,)`` along its heading."""
    return np.array([pose[0] + distance * math.cos(pose[2]), pose[1] + distance * math.sin(pose[2]), pose[2]])


def _xy(point: Sequence[float] | NDArray[np.float64]) -> str:
    return f"({point[0]:.3f}, {point[1]:.3f})"


def _same_pose(a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """Whether two poses coincide within :data:`POSE_EPS` (m and rad)."""
    return math.hypot(b[0] - a[0], b[1] - a[1]) <= POSE_EPS and abs(wrap_scalar(b[2] - a[2])) <= POSE_EPS


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``(first, last)`` indices of each maximal run of True in a 1-D mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), (np.flatnonzero(edges == -1) - 1).tolist(), strict=True))


def _when(first: int, last: int, dt: float) -> str:
    """The time span of samples ``first..last`` (s), for messages."""
    t0, t1 = first * dt / SAMPLES_PER_STEP, last * dt / SAMPLES_PER_STEP
    return f"at t={t0:g} s" if first == last else f"from t={t0:g} s to t={t1:g} s"


def _step_time(sample: int, dt: float) -> float:
    """The time (s) of the state at, or of the start of the step containing, a sample."""
    return (sample // SAMPLES_PER_STEP) * dt


def _cap(violations: list[Violation]) -> list[Violation]:
    """At most :data:`MAX_PER_KIND` violations per kind, grouped in :data:`KINDS` order, plus a count of the rest."""
    out: list[Violation] = []
    for kind in KINDS:
        of_kind = [v for v in violations if v.kind == kind]
        out += of_kind[:MAX_PER_KIND]
        if len(of_kind) > MAX_PER_KIND:
            out.append(Violation(kind, None, None, f"... and {len(of_kind) - MAX_PER_KIND} more {kind} violations"))
    return out


# ---- time grid ------------------------------------------------------------------------
def _check_time_grid(plan: _Plan) -> tuple[list[Violation], bool]:
    """Time-grid violations, and whether the state counts agree (later checks need them to)."""
    counts = {r.id: len(r.poses) for r in plan.robots}
    if len(set(counts.values())) > 1:
        listed = ", ".join(f"{k} {v}" for k, v in counts.items())
        return [Violation("time_grid", None, None, f"robots have different numbers of states: {listed}")], False
    out = []
    for robot in plan.robots:
        expected = np.arange(len(robot.times)) * plan.dt
        off = np.flatnonzero(np.abs(robot.times - expected) > TIME_TOL)
        if len(off):
            k = int(off[0])
            more = f" ({len(off)} states off the grid)" if len(off) > 1 else ""
            msg = f"states[{k}].t = {robot.times[k]:g} s, expected k*dt = {expected[k]:g} s (dt {plan.dt:g} s){more}"
            out.append(Violation("time_grid", robot.id, float(expected[k]), msg))
    return out, True


# ---- kinematics and interpolation -----------------------------------------------------
def _check_step(plan: _Plan, robot: _Robot, k: int) -> tuple[list[Violation], NDArray[np.float64]]:
    """Violations of step k -> k+1 and its interpolated poses ``(3, 3)`` at :data:`FRACTIONS`."""
    a, b = robot.poses[k], robot.poses[k + 1]
    if _same_pose(a, b):
        return [], np.repeat(a[None], len(FRACTIONS), axis=0)
    phase, t = robot.phases[k], k * plan.dt
    profile = plan.profiles[phase]
    samples = curve_poses(a, b, profile.radius, profile.reverse, FRACTIONS)
    distance, turn = math.hypot(b[0] - a[0], b[1] - a[1]), wrap_scalar(b[2] - a[2])
    if phase == "wait":
        msg = f"step {k}->{k + 1} in phase wait moves {distance:.4g} m and turns {turn:.4g} rad (must stay still)"
        return [Violation("wait", robot.id, t, msg)], samples
    length, limit = curve_length(a, b, profile.radius, profile.reverse), plan.car.v_max * plan.dt
    if length <= limit + LENGTH_TOL:
        return [], samples
    curve = "Reeds-Shepp" if profile.reverse else "Dubins"
    msg = (
        f"step {k}->{k + 1} ({phase}): shortest {curve} path with turning radius {profile.radius:.4g} m is "
        f"{length:.4g} m > v_max*dt = {limit:.4g} m (moves {distance:.4g} m, turns {turn:.4g} rad)"
    )
    return [Violation("kinematics", robot.id, t, msg)], samples


def _check_motion(plan: _Plan) -> tuple[list[Violation], NDArray[np.float64]]:
    """Kinematics and wait violations, and every robot's sample poses ``(n_robots, n_samples, 3)``.

    Sample ``4k`` is state k; samples ``4k + 1 .. 4k + 3`` lie at :data:`FRACTIONS` of step k -> k+1.
    """
    n_states = len(plan.robots[0].poses)
    samples = np.empty((len(plan.robots), SAMPLES_PER_STEP * (n_states - 1) + 1, 3))
    out: list[Violation] = []
    for i, robot in enumerate(plan.robots):
        samples[i, ::SAMPLES_PER_STEP] = robot.poses
        for k in range(n_states - 1):
            found, between = _check_step(plan, robot, k)
            out += found
            samples[i, SAMPLES_PER_STEP * k + 1 : SAMPLES_PER_STEP * (k + 1)] = between
    return out, samples


# ---- pushes and blocks ----------------------------------------------------------------
def _pushes(plan: _Plan) -> list[_Push]:
    """Every push of every robot, in robot order then time order."""
    out = []
    for i, robot in enumerate(plan.robots):
        n, k = len(robot.phases), 0
        while k < n:
            if robot.phases[k] != "push":
                k += 1
                continue
            block, end = str(robot.blocks[k]), k  # the format check makes push states name a block
            while end < n and robot.phases[end] == "push" and robot.blocks[end] == block:
                end += 1
            out.append(_Push(i, block, k, end if end < n else None))
            k = end
    return out


def _block_states(plan: _Plan, pushes: Sequence[_Push]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Per block and state: the resting pose ``(n_blocks, n_states, 3)`` and whether it is being pushed.

    The resting pose is where the block lies when nobody pushes it: its start
    until its first delivery, then each delivered position from that delivery state on.
    """
    n_states = len(plan.robots[0].poses)
    rest = np.empty((len(plan.blocks), n_states, 3))
    pushed = np.zeros((len(plan.blocks), n_states), dtype=bool)
    for i, block in enumerate(plan.blocks):
        runs = sorted((p for p in pushes if p.block == block.id), key=lambda p: p.first)
        yaw = plan.robots[runs[0].robot].poses[runs[0].first, 2] if runs else block.heading
        rest[i] = (block.start[0], block.start[1], yaw)
        for delivery, robot in sorted((p.delivery, p.robot) for p in runs if p.delivery is not None):
            rest[i, delivery:] = _ahead(plan.robots[robot].poses[delivery], plan.offset(block.id))
        for p in runs:
            pushed[i, p.first : n_states if p.delivery is None else p.delivery] = True
    return rest, pushed


def _robot_boxes(plan: _Plan, samples: NDArray[np.float64]) -> NDArray[np.float64]:
    """Placed footprints ``(n_robots, n_samples, 2, 6)``: the car box, then the pushed block's box.

    A robot that is not pushing at a sample gets its car box twice, so the
    footprint is the car alone.
    """
    boxes = Footprint.car(plan.car).place(samples)
    boxes = np.concatenate([boxes, boxes], axis=-2)
    sizes = np.full(samples.shape[:2], np.nan)
    for i, robot in enumerate(plan.robots):
        step_sizes = [
            plan.block(b).size if p == "push" and b else np.nan for p, b in zip(robot.phases, robot.blocks, strict=True)
        ]
        sizes[i] = np.repeat(step_sizes, SAMPLES_PER_STEP)[: samples.shape[1]]
    for size in np.unique(sizes[np.isfinite(sizes)]):
        mask = sizes == size
        boxes[mask, 1] = Footprint.car_pushing(plan.car, float(size)).place(samples[mask])[:, 1]
    return boxes


def _pushing(plan: _Plan, robot: int, sample: int) -> str:
    """`` (pushing BLOCK)`` when the robot pushes a block at a sample, for messages."""
    k = sample // SAMPLES_PER_STEP
    r = plan.robots[robot]
    return f" (pushing {r.blocks[k]})" if r.phases[k] == "push" else ""


# ---- collisions and the arena ---------------------------------------------------------
def _check_robot_pairs(plan: _Plan, boxes: NDArray[np.float64], samples: NDArray[np.float64]) -> list[Violation]:
    hits = footprints_overlap(boxes[:, None], boxes[None, :])  # (R, R, S)
    out = []
    for i in range(len(plan.robots)):
        for j in range(i + 1, len(plan.robots)):
            for first, last in _runs(hits[i, j]):
                a, b = plan.robots[i].id, plan.robots[j].id
                msg = (
                    f"{a}{_pushing(plan, i, first)} at {_xy(samples[i, first])} overlaps "
                    f"{b}{_pushing(plan, j, first)} at {_xy(samples[j, first])} {_when(first, last, plan.dt)}"
                )
                out.append(Violation("collision_robot", a, _step_time(first, plan.dt), msg))
    return out


def _check_blocks(
    plan: _Plan,
    boxes: NDArray[np.float64],
    samples: NDArray[np.float64],
    rest: NDArray[np.float64],
    pushed: NDArray[np.bool_],
) -> list[Violation]:
    """Robots against resting blocks (``rest``, ``pushed`` from :func:`_block_states`) and static obstacles."""
    step = np.arange(samples.shape[1]) // SAMPLES_PER_STEP
    out = []
    resting = ~pushed[:, step]  # (B, S)
    placed = np.stack([Footprint.square(b.size).place(rest[i, step]) for i, b in enumerate(plan.blocks)])
    hits = footprints_overlap(boxes[:, None], placed[None]) & resting[None]  # (R, B, S)
    for i, robot in enumerate(plan.robots):
        for j, block in enumerate(plan.blocks):
            for first, last in _runs(hits[i, j]):
                msg = (
                    f"{robot.id}{_pushing(plan, i, first)} at {_xy(samples[i, first])} penetrates resting block "
                    f"{block.id} at {_xy(rest[j, step[first]])} {_when(first, last, plan.dt)}"
                )
                out.append(Violation("collision_block", robot.id, _step_time(first, plan.dt), msg))
        for ident, obstacle in plan.obstacles:
            for first, last in _runs(footprints_overlap(boxes[i], obstacle[None])):
                msg = (
                    f"{robot.id}{_pushing(plan, i, first)} at {_xy(samples[i, first])} penetrates obstacle "
                    f"{ident} {_when(first, last, plan.dt)}"
                )
                out.append(Violation("collision_block", robot.id, _step_time(first, plan.dt), msg))
    return out


def _check_arena(plan: _Plan, boxes: NDArray[np.float64], samples: NDArray[np.float64]) -> list[Violation]:
    inside = footprint_inside(boxes, plan.arena)  # (R, S)
    out = []
    for i, robot in enumerate(plan.robots):
        for first, last in _runs(~inside[i]):
            msg = (
                f"{robot.id}{_pushing(plan, i, first)} at {_xy(samples[i, first])} leaves the arena "
                f"{list(plan.arena)} {_when(first, last, plan.dt)}"
            )
            out.append(Violation("arena", robot.id, _step_time(first, plan.dt), msg))
    return out


# ---- pushes: contact, delivery, assignment --------------------------------------------
def _check_contact(plan: _Plan, pushes: Sequence[_Push], rest: NDArray[np.float64]) -> list[Violation]:
    """Each push must start with the bumper's block point on the block (``rest`` from :func:`_block_states`)."""
    out = []
    for p in pushes:
        robot = plan.robots[p.robot]
        centre = _ahead(robot.poses[p.first], plan.offset(p.block))
        lies = rest[plan.block_index(p.block), p.first]
        gap = math.hypot(centre[0] - lies[0], centre[1] - lies[1])
        if gap > CONTACT_TOL + POSE_EPS:
            msg = (
                f"push of {p.block} starts at state {p.first} with the bumper's block point at {_xy(centre)}, "
                f"{gap:.3g} m from the block at {_xy(lies)} (tolerance {CONTACT_TOL:g} m)"
            )
            out.append(Violation("contact", robot.id, p.first * plan.dt, msg))
    return out


def _check_delivery(plan: _Plan, pushes: Sequence[_Push]) -> list[Violation]:
    out = []
    last = len(plan.robots[0].poses) - 1
    for p in pushes:
        robot = plan.robots[p.robot]
        if p.delivery is None:
            msg = (
                f"push of {p.block} starting at t={p.first * plan.dt:g} s is still running "
                f"at the last state (t={last * plan.dt:g} s)"
            )
            out.append(Violation("delivery", robot.id, last * plan.dt, msg))
            continue
        centre, goal = _ahead(robot.poses[p.delivery], plan.offset(p.block)), plan.block(p.block).goal
        miss = math.hypot(centre[0] - goal[0], centre[1] - goal[1])
        if miss > DELIVERY_TOL + POSE_EPS:
            msg = (
                f"push of {p.block} ends at state {p.delivery} with the block at {_xy(centre)}, "
                f"{miss:.3g} m from its goal {_xy(goal)} (tolerance {DELIVERY_TOL:g} m)"
            )
            out.append(Violation("delivery", robot.id, p.delivery * plan.dt, msg))
    return out


def _check_assignment_table(plan: _Plan) -> list[Violation]:
    """The plan's assignment lists each block once."""
    out = []
    owners: dict[str, list[str]] = {}
    for robot_id, block_ids in plan.assignment.items():
        for block_id in block_ids:
            owners.setdefault(block_id, []).append(robot_id)
    for block_id, robots in owners.items():
        if len(robots) > 1:
            out.append(Violation("assignment", None, None, f"{block_id} is assigned {len(robots)} times: {robots}"))
    return out


def _check_assignment(plan: _Plan, pushes: Sequence[_Push]) -> list[Violation]:
    """Each robot pushes its assigned blocks in order (a robot missing from the assignment has none);
    every block is pushed exactly once."""
    out = _check_assignment_table(plan)
    for i, robot in enumerate(plan.robots):
        done = [p.block for p in pushes if p.robot == i]
        listed = list(plan.assignment.get(robot.id, ()))
        if done != listed:
            out.append(Violation("assignment", robot.id, None, f"pushes {done} but the assignment lists {listed}"))
    for block in plan.blocks:
        times = [f"{plan.robots[p.robot].id} at t={p.first * plan.dt:g} s" for p in pushes if p.block == block.id]
        if not times:
            out.append(Violation("assignment", None, None, f"{block.id} is never pushed"))
        elif len(times) > 1:
            msg = f"{block.id} is pushed {len(times)} times: {', '.join(times)}"
            out.append(Violation("assignment", None, None, msg))
    return out


# ---- public API -----------------------------------------------------------------------
def check_plan(plan: Any) -> list[Violation]:
    """All violations of a ``pushr-plan/1`` plan (a parsed JSON object); an empty list means valid.

    Never raises on bad content: a broken format is reported as ``format``
    violations (and nothing else is checked), as are unequal state counts
    (``time_grid``).  At most :data:`MAX_PER_KIND` violations are listed per
    kind, followed by a count of the rest; collisions and arena exits are
    reported once per pair and contiguous run of sample times.
    """
    reader = _Reader()
    parsed = _read_plan(plan, reader)
    if parsed is None:
        return _cap([Violation("format", None, None, p) for p in reader.problems])
    out, aligned = _check_time_grid(parsed)
    if not aligned:
        return out
    with np.errstate(all="ignore"):
        motion, samples = _check_motion(parsed)
        pushes = _pushes(parsed)
        rest, pushed = _block_states(parsed, pushes)
        boxes = _robot_boxes(parsed, samples)
        out += motion
        out += _check_robot_pairs(parsed, boxes, samples)
        out += _check_blocks(parsed, boxes, samples, rest, pushed)
        out += _check_arena(parsed, boxes, samples)
        out += _check_contact(parsed, pushes, rest)
        out += _check_delivery(parsed, pushes)
        out += _check_assignment(parsed, pushes)
    return _cap(out)


def load_plan(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a plan file (JSON); raise a one-line :class:`FieldError` on ``PLAN`` when it is
    unreadable, not JSON, not an object, or not of format ``pushr-plan/1``.

    The content is not checked further: see :func:`check_plan`.
    """
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as err:
        raise FieldError("PLAN", f"cannot read {os.fspath(path)}: {err.strerror or err}") from None
    except UnicodeDecodeError as err:
        raise FieldError("PLAN", f"{os.fspath(path)} is not UTF-8 text: {err.reason}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise FieldError(
            "PLAN", f"{os.fspath(path)} is not valid JSON: {err.msg} at line {err.lineno} column {err.colno}"
        ) from None
    except (ValueError, RecursionError) as err:
        raise FieldError("PLAN", f"{os.fspath(path)} is not valid JSON: {err}") from None
    if not isinstance(data, dict):
        raise FieldError("PLAN", f"{os.fspath(path)}: expected a JSON object, got {type(data).__name__}")
    if data.get("format") != FORMAT:
        raise FieldError("PLAN", f"{os.fspath(path)}: format is {_show(data.get('format'))}, expected '{FORMAT}'")
    return data


def summarize(violations: Sequence[Violation]) -> str:
    """One line per violation, ``kind [robot] t=T s: message`` (an empty string when there are none)."""
    lines = []
    for v in violations:
        who = f" [{v.robot}]" if v.robot is not None else ""
        when = f" t={v.t:g} s" if v.t is not None else ""
        lines.append(f"{v.kind}{who}{when}: {v.message}")
    return "\n".join(lines)
