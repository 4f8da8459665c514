"""The plan: one typed, validated ``pushr-plan/1`` document (docs/plan-format.md) and each robot's view of it.

:class:`Plan` is what the planner produces (:func:`pushr.planning.plan_file.plan_from_result`, no JSON in between),
what ``pushr plan`` writes (:meth:`Plan.to_dict`, :meth:`Plan.save`), and what every reader gets from the one
loader (:meth:`Plan.from_dict`, :func:`load_plan`): ``pushr plan check``, ``pushr mpc ... --plan``, the trial,
the lab coordinator and the robot node.  The loader checks the format of every field and raises a one-line
:class:`PlanFormatError` (a :class:`~pushr.util.errors.FieldError`) naming the first bad field, e.g.
``robots.car1.states[3].x: must be finite, got nan``; it fills in nothing, with the one exception the format
documents: a file written before the per-block ``axle_to_block`` table (and its older name ``block_offsets``)
gets each block's entry from the car and the block's size, ``car.front + size / 2``.

:class:`RobotPlan` (:meth:`Plan.robot_plan`) is one robot's part, what a controller is built from.

Whether a plan is *feasible* (kinematics, collisions, contact, delivery, assignment) is not the loader's business:
that is the independent checker's, :mod:`pushr.planning.check`.

Units and frames: metres, seconds, radians; world frame, CCW yaw; a state is the rear-axle pose.
"""

from __future__ import annotations

import copy
import json
import math
import os
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.models.car import CarParams
from pushr.models.scenario import DEFAULT_BLOCK_SIZE
from pushr.util.errors import FieldError, InputError

FORMAT = "pushr-plan/1"
PHASES = ("approach", "push", "backoff", "wait", "goto")  # goto: driving to a robot's own goal pose (navigation)
REQUIRED_PHASES = PHASES[:4]  # a plan without navigation legs may leave "goto" out (files written before it)
AXLE_TO_BLOCK_TOL = 1e-6  # m: a listed axle_to_block vs. car front + size / 2
AXLE_TO_BLOCK_KEYS = ("axle_to_block", "block_offsets")  # the table's name, then its old one (read and written)


# ---- the plan's parts -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PhaseLimits:
    """A phase's motion limits: the steering limit (rad, in (0, pi/2)) and whether reversing is allowed."""

    steer_limit: float
    reverse: bool


@dataclass(frozen=True)
class PlanCar:
    """The car as the plan gives it: ``wheelbase``, ``width``, ``front`` (rear axle to the bumper face) and
    ``rear`` (rear axle to the rear face) in m, ``v_max`` in m/s."""

    wheelbase: float
    width: float
    front: float
    rear: float
    v_max: float

    def params(self, phases: Mapping[str, PhaseLimits] | None = None) -> CarParams:
        """The car as :class:`CarParams`; with ``phases``, its steering limits are the phases' (``steer_max``
        the largest, ``steer_push`` the push phase's), else the defaults."""
        steer: dict[str, float] = {}
        if phases is not None:
            steer = {
                "steer_max": max(p.steer_limit for p in phases.values()),
                "steer_push": phases["push"].steer_limit,
            }
        return CarParams(
            wheelbase=self.wheelbase,
            width=self.width,
            rear_overhang=self.rear,
            bumper_offset=self.front - self.wheelbase,
            v_max=self.v_max,
            **steer,
        )


@dataclass(frozen=True)
class PlanBlock:
    """A scenario block: start and goal centres (m), side ``size`` (m), ``push_heading`` (rad, None: the scenario
    gives none) and ``axle_to_block``, rear axle to its centre flush on the bumper (m, ``car.front + size / 2``)."""

    id: str
    start: tuple[float, float]
    goal: tuple[float, float]
    size: float
    push_heading: float | None
    axle_to_block: float


@dataclass(frozen=True)
class PlanObstacle:
    """A static obstacle: a rectangle of ``size`` (m) centred at ``center`` (m), turned by ``yaw`` (rad); or, with
    a ``radius`` (m), a disc about ``center`` (``size`` its bounding square's, ``yaw`` 0)."""

    id: str
    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float
    radius: float | None = None


@dataclass(frozen=True, eq=False)
class RobotPath:
    """A robot's states: ``times`` ``(K+1,)`` (s), rear-axle ``poses`` ``(K+1, 3)``, and per state its phase
    (which governs the motion to the next state) and block id (or None)."""

    robot: str
    times: NDArray[np.float64]
    poses: NDArray[np.float64]
    phases: tuple[str, ...]
    blocks: tuple[str | None, ...]


@dataclass(frozen=True, eq=False)
class Plan:
    """A ``pushr-plan/1`` plan whose format is valid (docs/plan-format.md).

    ``scenario`` is the normalized scenario document the plan embeds (written back as it is); ``arena``,
    ``obstacles``, ``blocks`` and ``robot_ids`` (scenario order) are its typed parts a plan's reader needs.
    ``paths``: per robot id, in the file's order.  ``statistics``: the planner's numbers (informational; None
    when the file has none).
    """

    scenario: Mapping[str, Any]
    arena: tuple[float, float, float, float]
    obstacles: tuple[PlanObstacle, ...]
    blocks: tuple[PlanBlock, ...]
    robot_ids: tuple[str, ...]
    dt: float
    assignment: Mapping[str, tuple[str, ...]]
    car: PlanCar
    phases: Mapping[str, PhaseLimits]
    paths: Mapping[str, RobotPath]
    statistics: Mapping[str, Any] | None = None
    goals: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)  # robot id -> goal pose, where
    # the scenario gives one (a navigation task): rear axle (m), CCW yaw (rad)

    @classmethod
    def from_dict(cls, document: Any) -> Plan:
        """The plan in a parsed JSON document; :class:`PlanFormatError` naming the first bad field (and carrying
        every problem found) when its format is broken."""
        reader = _Reader()
        plan = _read_plan(document, reader)
        if plan is None or reader.problems:
            raise PlanFormatError(reader.problems or [("plan", "not a valid plan")])
        return plan

    @property
    def default_axle_to_block(self) -> float:
        """Rear axle to the centre of the first block flush on the bumper (m): the old ``car.block_offset`` (what
        plans of one block size need); a :data:`DEFAULT_BLOCK_SIZE` block's for a plan without blocks."""
        return self.blocks[0].axle_to_block if self.blocks else self.car.front + 0.5 * DEFAULT_BLOCK_SIZE

    def block(self, block_id: str) -> PlanBlock:
        return next(b for b in self.blocks if b.id == block_id)

    def robot_plan(self, robot: str) -> RobotPlan:
        """``robot``'s part of the plan (a :class:`FieldError` on ``robot`` if the plan has no such robot)."""
        if robot not in self.paths:
            raise FieldError("robot", f"the plan has no robot '{robot}' (it has {', '.join(self.paths)})")
        path = self.paths[robot]
        return RobotPlan(
            robot,
            path.times.copy(),
            path.poses.copy(),
            path.phases,
            path.blocks,
            dict(self.phases),
            self.car.params(self.phases),
            self.default_axle_to_block,
            {b.id: b.axle_to_block for b in self.blocks},
        )

    def robot_plans(self) -> list[RobotPlan]:
        """Every robot's part, in the scenario's robot order."""
        return [self.robot_plan(r) for r in self.robot_ids]

    def obstacle_boxes(self) -> NDArray[np.float64]:
        """The static obstacles as placed boxes ``(n, 6)`` (:mod:`pushr.models.footprint`); a disc as its bounding
        square."""
        rows = [
            (o.center[0], o.center[1], math.cos(o.yaw), math.sin(o.yaw), 0.5 * o.size[0], 0.5 * o.size[1])
            for o in self.obstacles
        ]
        return np.array(rows, dtype=float).reshape(-1, 6)

    def start_pose(self, robot: str) -> NDArray[np.float64]:
        """``robot``'s first pose ``(3,)``."""
        return np.array(self.paths[robot].poses[0], dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """The ``pushr-plan/1`` document (JSON-able).  ``axle_to_block`` is also written under its old names for
        one release: the table as ``block_offsets``, the first block's entry as ``car.block_offset``."""
        table = {b.id: b.axle_to_block for b in self.blocks}
        doc: dict[str, Any] = {
            "format": FORMAT,
            "scenario": copy.deepcopy(dict(self.scenario)),
            "dt": self.dt,
            "assignment": {robot: list(blocks) for robot, blocks in self.assignment.items()},
            "car": {
                "wheelbase": self.car.wheelbase,
                "width": self.car.width,
                "front": self.car.front,
                "rear": self.car.rear,
                "block_offset": self.default_axle_to_block,
                "v_max": self.car.v_max,
            },
            "axle_to_block": table,
            "block_offsets": dict(table),
            "phases": {name: {"steer_limit": p.steer_limit, "reverse": p.reverse} for name, p in self.phases.items()},
            "robots": {robot: {"states": _states(path)} for robot, path in self.paths.items()},
        }
        if self.statistics is not None:
            doc["statistics"] = copy.deepcopy(dict(self.statistics))
        return doc

    def to_json(self) -> str:
        """The document as ``pushr plan --out`` writes it."""
        return json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n"

    def save(self, path: str | os.PathLike[str], field: str = "--out") -> None:
        """Write the plan file atomically (a :class:`FieldError` on ``field`` if it cannot be written)."""
        from pushr.util.atomic import write_text

        write_text(path, self.to_json(), field=field)


def _states(path: RobotPath) -> list[dict[str, Any]]:
    out = []
    for k, block in enumerate(path.blocks):
        x, y, yaw = (float(v) for v in path.poses[k])
        out.append({"t": float(path.times[k]), "x": x, "y": y, "yaw": yaw, "phase": path.phases[k], "block": block})
    return out


@dataclass(frozen=True)
class RobotPlan:
    """One robot's part of a plan: states on the plan's time grid, their phases and blocks.

    ``times`` ``(K+1,)`` s; ``poses`` ``(K+1, 3)``; ``phases[k]`` governs the motion from state k to k + 1 (see
    docs/plan-format.md); ``blocks[k]`` the block id or None; ``limits`` per phase.  ``axle_to_block``: per
    block id, rear axle to the centre of that block flush on the bumper (m: the car's front + half the block's
    size); ``default_axle_to_block`` is the value for a block not listed (and for plans of one block size).  A
    plan from :meth:`Plan.robot_plan` lists every block of its scenario and takes the first block's value as the
    default; the defaults here are for hand-made plans (:mod:`experiments.studies.synthetic`: the MuSHR car and the
    paper's 0.1 m cube).  Use :meth:`axle_to_block_for` and :meth:`size_for`.
    """

    robot: str
    times: NDArray[np.float64]
    poses: NDArray[np.float64]
    phases: tuple[str, ...]
    blocks: tuple[str | None, ...]
    limits: Mapping[str, PhaseLimits]
    car: CarParams
    default_axle_to_block: float = 0.41
    axle_to_block: Mapping[str, float] = field(default_factory=dict)

    def axle_to_block_for(self, block: str | None) -> float:
        """Rear axle to the centre of ``block`` flush on the bumper (m); :attr:`default_axle_to_block` if not
        listed."""
        if block is None:
            return self.default_axle_to_block
        return float(self.axle_to_block.get(block, self.default_axle_to_block))

    def size_for(self, block: str | None) -> float:
        """The side (m) of ``block``, from its distance: ``2 (axle_to_block - car.front)``."""
        return 2.0 * (self.axle_to_block_for(block) - self.car.front)

    def step_at(self, t: float) -> int:
        """The index of the step (into :attr:`phases`) whose motion the plan's clock is in at ``t`` (s): -1 before
        the plan starts, ``len(phases)`` at and after its end."""
        return int(np.searchsorted(self.times, t, side="right")) - 1

    @property
    def largest_block(self) -> float:
        """The side (m) of the largest block this robot's plan names (the default block's if it names none)."""
        named = {b for b in self.blocks if b is not None}
        return max(self.size_for(b) for b in named) if named else self.size_for(None)

    @property
    def dt(self) -> float:
        return float(self.times[1] - self.times[0]) if len(self.times) > 1 else 0.5

    @property
    def duration(self) -> float:
        return float(self.times[-1])


# ---- errors -----------------------------------------------------------------------------------------------------
class PlanFormatError(FieldError):
    """A plan whose format is broken: the first problem as the one-line message (with a count of the others);
    ``problems``: every ``(field, problem)`` found."""

    def __init__(self, problems: Sequence[tuple[str, str]]) -> None:
        self.problems = list(problems)
        where, problem = self.problems[0]
        more = len(self.problems) - 1
        super().__init__(where, problem + (f" (and {more} more problem{'s' if more > 1 else ''})" if more else ""))

    def lines(self) -> list[str]:
        """Every problem as one ``field: problem`` line."""
        return [f"{where}: {' '.join(problem.split())}" for where, problem in self.problems]


# ---- files ------------------------------------------------------------------------------------------------------
def read_document(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A plan file's JSON object; a one-line :class:`FieldError` on ``PLAN`` when it is unreadable, not JSON, not
    an object, or not of format ``pushr-plan/1``.  Its content is not checked further: see :func:`load_plan`."""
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


def load_plan(path: str | os.PathLike[str]) -> Plan:
    """A plan file, loaded and its format checked (:func:`read_document`, then :meth:`Plan.from_dict`)."""
    return Plan.from_dict(read_document(path))


# ---- the reader ---------------------------------------------------------------------------------------------------
def _show(value: Any) -> str:
    """A short repr of a JSON value for messages."""
    try:
        text = repr(value)
    except ValueError:  # an integer beyond Python's digit limit
        return "<a huge number>"
    return text if len(text) <= 40 else text[:37] + "..."


class _Reader:
    """Reads JSON values into typed ones, collecting every ``(field, problem)``."""

    def __init__(self) -> None:
        self.problems: list[tuple[str, str]] = []

    def fail(self, where: str, problem: str) -> None:
        self.problems.append((where, problem))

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

    def field_vector(self, obj: Mapping[str, Any], key: str, where: str, n: int) -> tuple[float, ...] | None:
        """``obj[key]`` as :meth:`vector` (a problem when missing)."""
        found, value = self.key(obj, key, where)
        return self.vector(value, f"{where}.{key}", n) if found else None

    def field_string(self, obj: Mapping[str, Any], key: str, where: str) -> str | None:
        """``obj[key]`` as :meth:`string` (a problem when missing)."""
        found, value = self.key(obj, key, where)
        return self.string(value, f"{where}.{key}") if found else None

    def field_object(self, obj: Mapping[str, Any], key: str, where: str) -> Mapping[str, Any] | None:
        """``obj[key]`` as :meth:`obj` (a problem when missing); the problems are named by ``key`` alone (the
        plan's top-level parts: ``car``, ``phases``, ``scenario``)."""
        found, value = self.key(obj, key, where)
        return self.obj(value, key) if found else None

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


def _read_car(plan: Mapping[str, Any], r: _Reader) -> PlanCar | None:
    """The car's geometry and speed limit (``car.block_offset``, the old name of the first block's
    ``axle_to_block``, is read only to check that it is a distance)."""
    car = r.field_object(plan, "car", "plan")
    if car is None:
        return None
    wheelbase = r.field_number(car, "wheelbase", "car", 0.0, strict=True)
    width = r.field_number(car, "width", "car", 0.0, strict=True)
    front = r.field_number(car, "front", "car")
    rear = r.field_number(car, "rear", "car", 0.0)
    v_max = r.field_number(car, "v_max", "car", 0.0, strict=True)
    if "block_offset" in car:
        r.number(car["block_offset"], "car.block_offset", 0.0, strict=True)
    if wheelbase is None or width is None or front is None or rear is None or v_max is None:
        return None
    if front < wheelbase:
        r.fail(
            "car.front",
            f"must be >= car.wheelbase {wheelbase:g} (the bumper is ahead of the front axle), got {front:g}",
        )
        return None
    parsed = PlanCar(wheelbase, width, front, rear, v_max)
    try:
        parsed.params()
    except InputError as err:
        r.fail("car", str(err))
        return None
    return parsed


def _read_phases(plan: Mapping[str, Any], r: _Reader) -> dict[str, PhaseLimits]:
    """Each phase's limits."""
    phases = r.field_object(plan, "phases", "plan")
    if phases is None:
        return {}
    out: dict[str, PhaseLimits] = {}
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
            out[name] = PhaseLimits(limit, reverse)
    missing = [name for name in REQUIRED_PHASES if name not in phases]
    if missing:
        r.fail("phases", f"missing phase{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    return out


_BlockFields = tuple[str, tuple[float, float], tuple[float, float], float, "float | None"]


def _read_block(raw: Any, where: str, r: _Reader) -> _BlockFields | None:
    """A scenario block's ``(id, start, goal, size, push_heading)``."""
    if (block := r.obj(raw, where)) is None:
        return None
    ident = r.field_string(block, "id", where)
    start = r.field_vector(block, "start", where, 2)
    goal = r.field_vector(block, "goal", where, 2)
    size = r.field_number(block, "size", where, 0.0, strict=True)
    heading = block.get("push_heading")
    if heading is not None:
        heading = r.number(heading, f"{where}.push_heading")  # None on a problem: reported, the plan refused
    if ident is None or start is None or goal is None or size is None:
        return None
    return ident, (start[0], start[1]), (goal[0], goal[1]), size, heading


def _read_obstacle(raw: Any, where: str, r: _Reader) -> PlanObstacle | None:
    if (obstacle := r.obj(raw, where)) is None:
        return None
    ident = r.field_string(obstacle, "id", where)
    if "radius" in obstacle:
        center = r.field_vector(obstacle, "center", where, 2)
        radius = r.field_number(obstacle, "radius", where, 0.0, strict=True)
        if ident is None or center is None or radius is None:
            return None
        return PlanObstacle(ident, (center[0], center[1]), (2.0 * radius, 2.0 * radius), 0.0, radius)
    center, size = (r.field_vector(obstacle, key, where, 2) for key in ("center", "size"))
    yaw = r.number(obstacle.get("yaw", 0.0), f"{where}.yaw")  # optional: an unturned rectangle
    if ident is None or center is None or size is None or yaw is None:
        return None
    if min(size) <= 0.0:
        r.fail(f"{where}.size", f"sizes must be > 0, got {list(size)}")
        return None
    return PlanObstacle(ident, (center[0], center[1]), (size[0], size[1]), yaw)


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
    """The scenario's typed parts."""

    arena: tuple[float, float, float, float]
    obstacles: tuple[PlanObstacle, ...]
    blocks: tuple[_BlockFields, ...]
    robot_ids: tuple[str, ...]
    goals: dict[str, tuple[float, float, float]]


def _unique(ids: Sequence[str], where: str, r: _Reader) -> None:
    seen: set[str] = set()
    for i, ident in enumerate(ids):
        if ident in seen:
            r.fail(f"{where}[{i}].id", f"duplicate id '{ident}'")
        seen.add(ident)


def _read_scene(plan: Mapping[str, Any], r: _Reader) -> _Scene | None:
    scenario = r.field_object(plan, "scenario", "plan")
    if scenario is None:
        return None
    arena = r.field_vector(scenario, "arena", "scenario", 4)
    if arena is not None and not (arena[2] > arena[0] and arena[3] > arena[1]):
        r.fail(
            "scenario.arena", f"expected [xmin, ymin, xmax, ymax] with xmax > xmin and ymax > ymin, got {list(arena)}"
        )
        arena = None
    found_robots, raw_robots = r.key(scenario, "robots", "scenario")
    robot_ids: list[str | None] = []
    goals: dict[str, tuple[float, float, float]] = {}
    if found_robots and (not isinstance(raw_robots, list) or not raw_robots):
        r.fail("scenario.robots", f"expected a non-empty list, got {_show(raw_robots)}")
    elif found_robots:
        for i, robot in enumerate(raw_robots):
            entry = r.obj(robot, f"scenario.robots[{i}]")
            has_id, ident = r.key(entry, "id", f"scenario.robots[{i}]") if entry is not None else (False, None)
            robot_id = r.string(ident, f"scenario.robots[{i}].id") if has_id else None
            robot_ids.append(robot_id)
            if entry is not None and entry.get("goal") is not None and robot_id is not None:
                goal = r.field_vector(entry, "goal", f"scenario.robots[{i}]", 3)
                if goal is not None:
                    goals[robot_id] = (goal[0], goal[1], goal[2])
    # A scenario needs blocks unless its robots have goals (navigation): the blocks' list may then be empty.
    found, raw_blocks = r.key(scenario, "blocks", "scenario") if not goals or "blocks" in scenario else (True, [])
    blocks: list[Any] = []
    if found and (not isinstance(raw_blocks, list) or (not raw_blocks and not goals)):
        r.fail("scenario.blocks", f"expected a non-empty list, got {_show(raw_blocks)}")
    elif found:
        blocks = [_read_block(b, f"scenario.blocks[{i}]", r) for i, b in enumerate(raw_blocks)]
    raw_obstacles = scenario.get("obstacles") or []
    obstacles: list[PlanObstacle | None] = []
    if not isinstance(raw_obstacles, list):
        r.fail("scenario.obstacles", f"expected a list, got {_show(raw_obstacles)}")
    else:
        obstacles = [_read_obstacle(o, f"scenario.obstacles[{i}]", r) for i, o in enumerate(raw_obstacles)]
    good_blocks = tuple(b for b in blocks if b is not None)
    good_robots = tuple(i for i in robot_ids if i is not None)
    _unique([b[0] for b in good_blocks], "scenario.blocks", r)
    _unique(good_robots, "scenario.robots", r)
    if arena is None or None in blocks or None in robot_ids or None in obstacles:
        return None
    xmin, ymin, xmax, ymax = arena
    kept = tuple(o for o in obstacles if o is not None)
    return _Scene((xmin, ymin, xmax, ymax), kept, good_blocks, good_robots, goals)


def _read_axle_to_block(plan: Mapping[str, Any], car: PlanCar, scene: _Scene, r: _Reader) -> dict[str, float]:
    """Per block id, rear axle to its centre flush on the bumper (m): the ``axle_to_block`` table (and its old
    name ``block_offsets``, checked alike where present), every block listed, each at car front + size / 2.  A
    file with neither (written before the tables existed) gets car front + size / 2: docs/plan-format.md."""
    sizes = {b[0]: b[3] for b in scene.blocks}
    tables: dict[str, dict[str, float]] = {}
    for key in AXLE_TO_BLOCK_KEYS:
        if key not in plan:
            continue
        table = r.obj(plan[key], key)
        if table is None:
            continue
        read: dict[str, float] = {}
        for ident in table:
            if ident not in sizes:
                r.fail(f"{key}.{ident}", "not a block of the scenario")
        for ident, size in sizes.items():
            if ident not in table:
                r.fail(key, f"missing block '{ident}'")
                continue
            value = r.number(table[ident], f"{key}.{ident}")
            expected = car.front + 0.5 * size
            if value is not None and abs(value - expected) > AXLE_TO_BLOCK_TOL:
                flush = f"a {size:g} m block flush on the bumper is at car.front + size/2 = {expected:g} m"
                r.fail(f"{key}.{ident}", f"{value:g} m, but {flush}")
            elif value is not None:
                read[ident] = value
        tables[key] = read
    for key in AXLE_TO_BLOCK_KEYS:
        if key in tables:
            return tables[key]
    return {ident: car.front + 0.5 * size for ident, size in sizes.items()}


_State = tuple[float, float, float, float, str, "str | None"]


def _read_state(raw: Any, where: str, defined: Collection[str], blocks: Sequence[str], r: _Reader) -> _State | None:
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


def _read_path(
    robot_id: str, raw: Any, defined: Collection[str], blocks: Sequence[str], r: _Reader
) -> RobotPath | None:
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
    return RobotPath(robot_id, times, poses, tuple(s[4] for s in good), tuple(s[5] for s in good))


def _read_paths(
    plan: Mapping[str, Any], scene: _Scene, defined: Collection[str], r: _Reader
) -> dict[str, RobotPath] | None:
    """The robots' states, in the file's order; every robot of the scenario, no other."""
    found, raw = r.key(plan, "robots", "plan")
    robots = r.obj(raw, "robots") if found else None
    if robots is None:
        return None
    for robot_id in robots:
        if robot_id not in scene.robot_ids:
            r.fail(f"robots.{robot_id}", "not a robot of the scenario")
    for robot_id in scene.robot_ids:
        if robot_id not in robots:
            r.fail("robots", f"missing robot '{robot_id}' of the scenario")
    block_ids = [b[0] for b in scene.blocks]
    out: dict[str, RobotPath | None] = {
        robot_id: _read_path(robot_id, value, defined, block_ids, r)
        for robot_id, value in robots.items()
        if robot_id in scene.robot_ids
    }
    if None in out.values() or len(out) != len(scene.robot_ids):
        return None
    return {k: v for k, v in out.items() if v is not None}


def _read_plan(plan: Any, r: _Reader) -> Plan | None:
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
    phases = _read_phases(plan, r)
    scene = _read_scene(plan, r)
    if scene is None:
        return None
    # Phases that are defined but malformed were reported already; a missing "phases" too.
    raw_phases = plan.get("phases")
    defined = list(raw_phases) if isinstance(raw_phases, Mapping) else PHASES
    paths = _read_paths(plan, scene, defined, r)
    found, raw = r.key(plan, "assignment", "plan")
    assignment = (
        _read_assignment(raw, "assignment", scene.robot_ids, [b[0] for b in scene.blocks], r) if found else None
    )
    axle_to_block = _read_axle_to_block(plan, car, scene, r) if car is not None else {}
    statistics = plan.get("statistics")
    if statistics is not None:
        statistics = r.obj(statistics, "statistics")
    if r.problems or dt is None or car is None or paths is None or assignment is None:
        return None
    blocks = tuple(
        PlanBlock(ident, start, goal, size, heading, axle_to_block[ident])
        for ident, start, goal, size, heading in scene.blocks
    )
    return Plan(
        scenario=copy.deepcopy(dict(plan["scenario"])),
        arena=scene.arena,
        obstacles=scene.obstacles,
        blocks=blocks,
        robot_ids=scene.robot_ids,
        dt=dt,
        assignment=assignment,
        car=car,
        phases=phases,
        paths=paths,
        statistics=None if statistics is None else copy.deepcopy(dict(statistics)),
        goals=dict(scene.goals),
    )
