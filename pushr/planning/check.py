"""An independent checker for ``pushr-plan/1`` plan files (docs/plan-format.md).

The checker re-derives every claim of a plan from its states alone, with the
project's footprint primitive (:mod:`pushr.models.footprint`) and the exact shortest
Dubins / Reeds-Shepp path lengths (:mod:`pushr.models.curves`).  It shares no
collision or search code with the planner, so a planner bug cannot vouch for
itself; it reads the plan with the one loader (:mod:`pushr.planning.plan`), which checks the format only.

Units and frames: metres, seconds, radians; world frame, CCW yaw; a state is
the rear-axle pose.  The phase of state k governs the motion k -> k+1.

Checks, in order (the :class:`Violation` kinds):

``format``
    what the one plan loader (:meth:`pushr.planning.plan.Plan.from_dict`, not planner code) refuses: required
    keys, types and finite numbers; known phases, robots and blocks; each block's ``axle_to_block`` entry (and
    its old name's, ``block_offsets``) is car front + half the block's ``size`` (within 1e-6 m).  Every problem
    the loader finds is one violation.  Nothing else is checked when the format is broken.
``time_grid``
    equal state counts for all robots (nothing else is checked otherwise) and
    ``t_k = k * dt``.
``kinematics``
    every moving step k -> k+1 has a shortest path (Dubins when the phase of
    state k forbids reversing, else Reeds-Shepp) with turning radius
    ``wheelbase / tan(steer_limit)`` no longer than ``v_max * dt``.  The length is
    OMPL's made robust to its degenerate exact poses (:func:`pushr.models.curves.robust_curve`:
    a straight 0.0969 m reverse step at radius 3 m is 0.234 m to OMPL at the exact poses).
``wait``
    a robot in phase ``wait`` does not move.
``collision_robot``, ``collision_block``
    at every state and at 1/4, 1/2 and 3/4 of every step (poses along the same
    shortest path), the robots' footprints (car, plus the pushed block while
    pushing) must not interpenetrate each other, the resting blocks or the
    scenario's static obstacles (reported as ``collision_block`` too; a disc obstacle as a disc: a footprint's
    distance to its centre below its radius).  Touching is allowed (:data:`pushr.models.footprint.DEFAULT_TOL`).
``arena``
    every footprint stays inside the scenario's arena.
``goal``
    a robot whose scenario entry has a ``goal`` pose (a navigation task) ends there: its last state within
    1 mm and 1 mrad of it.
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

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.models.car import CarParams
from pushr.models.curves import curve_poses, robust_curve
from pushr.models.footprint import Footprint, footprint_inside, footprints_hit_discs, footprints_overlap
from pushr.models.pose import wrap_scalar
from pushr.planning.plan import PhaseLimits, Plan, PlanBlock, PlanFormatError, RobotPath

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
    "goal",
)
GOAL_TOL = 1e-3  # m and rad: a robot's last state vs. its goal pose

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


# ---- the plan as the checker reads it ---------------------------------------------------
@dataclass(frozen=True)
class _Plan:
    """A plan whose format is valid (:meth:`pushr.planning.plan.Plan.from_dict`), with what the checks derive."""

    dt: float
    car: CarParams
    limits: dict[str, PhaseLimits]
    radius: dict[str, float]  # per phase: the rear axle's turning radius at its steering limit (m)
    arena: tuple[float, float, float, float]
    obstacles: tuple[tuple[str, NDArray[np.float64]], ...]  # id, placed footprint (1, 6): the rectangles
    discs: tuple[tuple[str, NDArray[np.float64]], ...]  # id, (x, y, radius) (m): the disc obstacles
    goals: Mapping[str, tuple[float, float, float]]  # robot id -> its goal pose, where it has one
    blocks: tuple[PlanBlock, ...]
    headings: Mapping[str, float]  # per block id: its resting yaw before a push (rad; the push heading)
    robots: tuple[RobotPath, ...]  # in the scenario's robot order
    assignment: Mapping[str, tuple[str, ...]]

    def block(self, block_id: str) -> PlanBlock:
        return next(b for b in self.blocks if b.id == block_id)

    def block_index(self, block_id: str) -> int:
        return next(i for i, b in enumerate(self.blocks) if b.id == block_id)

    def offset(self, block_id: str) -> float:
        """Rear axle to the centre of this block flush on the bumper (m): car front + half the block's size."""
        return self.car.front + 0.5 * self.block(block_id).size


def _checked(plan: Plan) -> _Plan:
    """The checker's view of a loaded plan: its own car, turning radii, placed obstacles and resting headings."""
    car = plan.car.params()  # the footprint and v_max (the steering limits are the phases')
    headings = {
        b.id: wrap_scalar(
            math.atan2(b.goal[1] - b.start[1], b.goal[0] - b.start[0]) if b.push_heading is None else b.push_heading
        )
        for b in plan.blocks
    }
    obstacles = tuple(
        (o.id, Footprint.rectangle(o.size[0], o.size[1]).place([o.center[0], o.center[1], o.yaw]))
        for o in plan.obstacles
        if o.radius is None
    )
    discs = tuple(
        (o.id, np.array([o.center[0], o.center[1], o.radius])) for o in plan.obstacles if o.radius is not None
    )
    return _Plan(
        plan.dt,
        car,
        dict(plan.phases),
        {name: car.wheelbase / math.tan(p.steer_limit) for name, p in plan.phases.items()},
        plan.arena,
        obstacles,
        discs,
        dict(plan.goals),
        plan.blocks,
        headings,
        tuple(plan.paths[r] for r in plan.robot_ids),
        plan.assignment,
    )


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
    counts = {r.robot: len(r.poses) for r in plan.robots}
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
            out.append(Violation("time_grid", robot.robot, float(expected[k]), msg))
    return out, True


# ---- kinematics and interpolation -----------------------------------------------------
def _check_step(plan: _Plan, robot: RobotPath, k: int) -> tuple[list[Violation], NDArray[np.float64]]:
    """Violations of step k -> k+1 and its interpolated poses ``(3, 3)`` at :data:`FRACTIONS`."""
    a, b = robot.poses[k], robot.poses[k + 1]
    if _same_pose(a, b):
        return [], np.repeat(a[None], len(FRACTIONS), axis=0)
    phase, t = robot.phases[k], k * plan.dt
    radius, reverse = plan.radius[phase], plan.limits[phase].reverse
    length, start, end = robust_curve(a, b, radius, reverse)  # not OMPL's raw length: it is wrong at some poses
    samples = curve_poses(start, end, radius, reverse, FRACTIONS)
    distance, turn = math.hypot(b[0] - a[0], b[1] - a[1]), wrap_scalar(b[2] - a[2])
    if phase == "wait":
        msg = f"step {k}->{k + 1} in phase wait moves {distance:.4g} m and turns {turn:.4g} rad (must stay still)"
        return [Violation("wait", robot.robot, t, msg)], samples
    limit = plan.car.v_max * plan.dt
    if length <= limit + LENGTH_TOL:
        return [], samples
    curve = "Reeds-Shepp" if reverse else "Dubins"
    msg = (
        f"step {k}->{k + 1} ({phase}): shortest {curve} path with turning radius {radius:.4g} m is "
        f"{length:.4g} m > v_max*dt = {limit:.4g} m (moves {distance:.4g} m, turns {turn:.4g} rad)"
    )
    return [Violation("kinematics", robot.robot, t, msg)], samples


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
        yaw = plan.robots[runs[0].robot].poses[runs[0].first, 2] if runs else plan.headings[block.id]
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
                a, b = plan.robots[i].robot, plan.robots[j].robot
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
    placed = np.array([Footprint.square(b.size).place(rest[i, step]) for i, b in enumerate(plan.blocks)])
    if len(plan.blocks):
        hits = footprints_overlap(boxes[:, None], placed[None]) & resting[None]  # (R, B, S)
    else:
        hits = np.zeros((len(plan.robots), 0, samples.shape[1]), dtype=bool)
    for i, robot in enumerate(plan.robots):
        for j, block in enumerate(plan.blocks):
            for first, last in _runs(hits[i, j]):
                msg = (
                    f"{robot.robot}{_pushing(plan, i, first)} at {_xy(samples[i, first])} penetrates resting block "
                    f"{block.id} at {_xy(rest[j, step[first]])} {_when(first, last, plan.dt)}"
                )
                out.append(Violation("collision_block", robot.robot, _step_time(first, plan.dt), msg))
        for ident, obstacle in plan.obstacles:
            for first, last in _runs(footprints_overlap(boxes[i], obstacle[None])):
                msg = (
                    f"{robot.robot}{_pushing(plan, i, first)} at {_xy(samples[i, first])} penetrates obstacle "
                    f"{ident} {_when(first, last, plan.dt)}"
                )
                out.append(Violation("collision_block", robot.robot, _step_time(first, plan.dt), msg))
        for ident, disc in plan.discs:
            for first, last in _runs(footprints_hit_discs(boxes[i], disc[None])[:, 0]):
                msg = (
                    f"{robot.robot}{_pushing(plan, i, first)} at {_xy(samples[i, first])} is within {disc[2]:g} m "
                    f"of obstacle {ident} at {_xy(disc[:2])} {_when(first, last, plan.dt)}"
                )
                out.append(Violation("collision_block", robot.robot, _step_time(first, plan.dt), msg))
    return out


def _check_goals(plan: _Plan) -> list[Violation]:
    """Robots with a goal pose end on it."""
    out = []
    for robot in plan.robots:
        goal = plan.goals.get(robot.robot)
        if goal is None:
            continue
        last = robot.poses[-1]
        off = math.hypot(last[0] - goal[0], last[1] - goal[1])
        turn = abs(wrap_scalar(float(last[2] - goal[2])))
        if off > GOAL_TOL or turn > GOAL_TOL:
            msg = (
                f"{robot.robot} ends at {_xy(last)} yaw {last[2]:.4f}, {off:.4f} m and {turn:.4f} rad from its goal "
                f"{_xy(goal)} yaw {goal[2]:.4f}"
            )
            out.append(Violation("goal", robot.robot, float(robot.times[-1]), msg))
    return out


def _check_arena(plan: _Plan, boxes: NDArray[np.float64], samples: NDArray[np.float64]) -> list[Violation]:
    inside = footprint_inside(boxes, plan.arena)  # (R, S)
    out = []
    for i, robot in enumerate(plan.robots):
        for first, last in _runs(~inside[i]):
            msg = (
                f"{robot.robot}{_pushing(plan, i, first)} at {_xy(samples[i, first])} leaves the arena "
                f"{list(plan.arena)} {_when(first, last, plan.dt)}"
            )
            out.append(Violation("arena", robot.robot, _step_time(first, plan.dt), msg))
    return out


# ---- pushes: contact, delivery, assignment --------------------------------------------
def _check_contact(plan: _Plan, pushes: Sequence[_Push], rest: NDArray[np.float64]) -> list[Violation]:
    """Each push must start with the bumper's block point on the block (``rest`` from :func:`_block_states`)."""
    out = []
    for p in pushes:
        robot = plan.robots[p.robot]
        centre = _ahead(robot.poses[p.first], plan.offset(p.block))
        lies = rest[plan.block_index(p.block), p.first]
        where = f"push of {p.block} starts at state {p.first} with the bumper's block point"
        out += _misplaced("contact", robot.robot, p.first * plan.dt, where, centre, "the block at", lies, CONTACT_TOL)
    return out


def _misplaced(
    kind: str,
    robot: str,
    t: float,
    where: str,
    point: Sequence[float] | NDArray[np.float64],
    target_name: str,
    target: Sequence[float] | NDArray[np.float64],
    tol: float,
) -> list[Violation]:
    """The violation (or none) of ``point`` farther than ``tol`` (m) from ``target``; ``where`` and
    ``target_name`` word the message."""
    gap = math.hypot(point[0] - target[0], point[1] - target[1])
    if gap <= tol + POSE_EPS:
        return []
    msg = f"{where} at {_xy(point)}, {gap:.3g} m from {target_name} {_xy(target)} (tolerance {tol:g} m)"
    return [Violation(kind, robot, t, msg)]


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
            out.append(Violation("delivery", robot.robot, last * plan.dt, msg))
            continue
        centre, goal = _ahead(robot.poses[p.delivery], plan.offset(p.block)), plan.block(p.block).goal
        where = f"push of {p.block} ends at state {p.delivery} with the block"
        out += _misplaced("delivery", robot.robot, p.delivery * plan.dt, where, centre, "its goal", goal, DELIVERY_TOL)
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
        listed = list(plan.assignment.get(robot.robot, ()))
        if done != listed:
            out.append(Violation("assignment", robot.robot, None, f"pushes {done} but the assignment lists {listed}"))
    for block in plan.blocks:
        times = [f"{plan.robots[p.robot].robot} at t={p.first * plan.dt:g} s" for p in pushes if p.block == block.id]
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
    try:
        parsed = _checked(Plan.from_dict(plan))
    except PlanFormatError as err:
        return _cap([Violation("format", None, None, line) for line in err.lines()])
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
        out += _check_goals(parsed)
    return _cap(out)


def summarize(violations: Sequence[Violation]) -> str:
    """One line per violation, ``kind [robot] t=T s: message`` (an empty string when there are none)."""
    lines = []
    for v in violations:
        who = f" [{v.robot}]" if v.robot is not None else ""
        when = f" t={v.t:g} s" if v.t is not None else ""
        lines.append(f"{v.kind}{who}{when}: {v.message}")
    return "\n".join(lines)
