"""Spatiotemporal hybrid A* for one robot's whole sequence of legs (the CL-CBS low level).

State: (x, y, yaw, t, leg).  Each expansion applies the leg profile's motion
primitives -- forward / reverse (where the profile allows) x straight / left /
right on arcs of the profile's minimum radius, each one time step of
``v_max * dt`` metres -- and a wait, integrated exactly
(:func:`pushr.models.kinematics.arc_step`) and checked at its quarter steps and end:
the footprint (the car, or car and block while pushing) inside the arena,
clear of the leg's resting blocks and obstacles, and clear of the robot's CBS
constraints (:mod:`.constraints`).  A leg ends only by an *analytic
expansion*: wait d steps, then the shortest Dubins / Reeds-Shepp path to the
leg's goal pose cut into time steps of at most ``v_max * dt``, then the leg's
fixed run-in -- every step checked; the geometry once, the constraints for
every delay d by cheap time masks.

Closed set: keyed by (leg, t, x-bin, y-bin, yaw-bin) tuples (the upstream
index formula collided distinct cells).  Heuristic, in time steps:
ceil(max(Dubins / Reeds-Shepp length with the CCW yaw, holonomic distance) /
step) for the current leg plus exact lower bounds for the later legs.  A
robot that has finished waits at its final pose and is accepted once no
constraint can reach it there.

Before it searches, the planner checks each leg's fixed end -- its goal pose and
its run-in -- against the arena and the resting blocks and obstacles: these do
not depend on time or on CBS constraints, so a leg whose end is blocked can
never be finished and the search fails at once (:attr:`AgentPlanner.failure`
says which leg and why) instead of spending its expansion limit.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.models.curves import curve_length, curve_poses
from pushr.models.footprint import Footprint, footprint_inside, footprints_hit_discs, footprints_overlap, inflate
from pushr.models.kinematics import arc_step
from pushr.models.pose import wrap_angle, wrap_scalar
from pushr.models.reeds_shepp import cusp_fractions, path_between, path_poses
from pushr.planning.collision_kernel import static_free
from pushr.planning.constraints import Constraint, ConstraintSet
from pushr.planning.holonomic import HolonomicHeuristic
from pushr.planning.model import AgentSpec, BlockGeometry, Leg, PlannerConfig, PoseTuple, block_box
from pushr.planning.trajectory import SAMPLES_PER_STEP, Trajectory
from pushr.search.ecbs import SearchLimit

PER = SAMPLES_PER_STEP
CUSP_MIN_STEPS = 0.1  # the grid (fraction of a step) a shot's cusps are placed on; shorter segments set no direction
CACHE_BYTES = 16 << 20  # per planner: the pose caches are emptied when their arrays pass this (100 planners of a
# CL-CBS benchmark instance stay under 2 GB; the repeats they serve are within one CBS, a few thousand poses)
INTERIOR = np.arange(1, PER) / PER  # fractions of a step at its interior samples

_Motions = tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64]]  # :meth:`AgentPlanner._motions`
Delivery = tuple[int, int, PoseTuple]  # (block, delivery state index, resting pose of the block)


@dataclass(frozen=True)
class LegFailure:
    """Why a robot's low-level search found no trajectory: its robot, the leg it could not finish, the reason.

    ``leg`` is ``approach``, ``push``, ``backoff`` (an approach that starts by backing away from a delivered
    block), ``goto`` (the drive to the robot's own goal pose) or ``wait`` (every leg done, but the final pose
    stays blocked by constraints); ``block`` is the id of the block the leg approaches or pushes (None for
    ``goto`` and ``wait``).  ``before_search``: found by the checks of the
    legs' fixed ends, with no node expanded.
    """

    robot: str
    leg: str
    block: str | None
    reason: str
    before_search: bool = False

    def __str__(self) -> str:
        if self.leg == "goto":
            where = "drive to its goal pose"
        elif self.block is None:
            where = "after its last leg"
        elif self.leg == "push":
            where = f"push leg of block '{self.block}'"
        else:
            where = f"{self.leg} leg to block '{self.block}'"
        return f"robot '{self.robot}', {where}: {self.reason}"


@dataclass(slots=True)
class _Node:
    pose: NDArray[np.float64]
    t: int
    leg: int
    g: float
    parent: _Node | None
    # How this node was reached: poses after each step and at its interior samples, each step's phase.
    steps: NDArray[np.float64] | None = None  # (n, 3)
    step_subs: NDArray[np.float64] | None = None  # (n, PER - 1, 3)
    step_phases: tuple[str, ...] = ()
    step_block: int = -1
    reversing: bool = False
    delivered: tuple[Delivery, ...] = ()
    finish: int = 0
    to_goal: float = math.inf  # shortest-curve distance (m) to the leg's goal, set when queued


@dataclass
class LegContext:
    """Everything about one leg the search needs, precomputed (``leg`` None: the robot has finished)."""

    leg: Leg | None
    footprint: Footprint
    obstacles: NDArray[np.float64]  # (n, 6) placed boxes of resting blocks and scenario obstacles
    radius: float
    reverse: bool
    primitives: NDArray[np.float64]  # (P, 2): (signed arc length m, curvature 1/m); the zero row is the wait
    delivered_boxes: NDArray[np.float64]  # (k, 6) this robot's delivered blocks during this leg
    rest: float = 0.0  # lower bound (steps) on the legs after this one
    run_in_obstacles: NDArray[np.float64] | None = None  # (n, 6) for the run-in: all but the block it meets
    labels: tuple[str, ...] = ()  # what each row of ``obstacles`` is, for failure messages
    run_in_labels: tuple[str, ...] = ()  # the same for ``run_in_obstacles``
    reach: float = field(init=False)  # bounding radius of the footprint about its car box's centre
    motions: NDArray[np.float64] = field(init=False)  # (P, PER, 3) body-frame poses of each primitive's samples
    _radii: NDArray[np.float64] = field(init=False, repr=False)  # half-diagonals (m) of ``obstacles``' boxes
    _run_in_radii: NDArray[np.float64] = field(init=False, repr=False)  # the same of ``run_in_obstacles``

    def obstacle_radii(self, obstacles: NDArray[np.float64]) -> NDArray[np.float64]:
        """The half-diagonals (m) of ``obstacles`` ``(n, 6)``: this leg's two sets precomputed, others worked out."""
        if obstacles is self.obstacles:
            return self._radii
        if obstacles is self.run_in_obstacles:
            return self._run_in_radii
        return np.hypot(obstacles[:, 4], obstacles[:, 5])

    def __post_init__(self) -> None:
        self._radii = np.hypot(self.obstacles[:, 4], self.obstacles[:, 5])
        run_in = self.run_in_obstacles if self.run_in_obstacles is not None else np.zeros((0, 6))
        self._run_in_radii = np.hypot(run_in[:, 4], run_in[:, 5])
        boxes = self.footprint.place(np.zeros(3))
        offset = np.abs(boxes[:, :2] - boxes[0, :2])
        self.reach = float(np.hypot(offset[:, 0] + boxes[:, 4], offset[:, 1] + boxes[:, 5]).max())
        # The primitives' sample poses relative to the start pose: the same for every expansion.
        fractions = np.arange(1, PER + 1) / PER
        self.motions = arc_step(np.zeros(3), self.primitives[:, :1] * fractions, self.primitives[:, 1:2])


@dataclass(frozen=True)
class Discs:
    """Disc obstacles (CL-CBS's): rows ``(x, y, radius)`` (m) and their ids, for messages."""

    rows: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    ids: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.rows)


@dataclass(frozen=True)
class _ShotGeometry:
    """A shot's time-independent part (:meth:`AgentPlanner._shot_geometry`)."""

    both: NDArray[np.float64]  # (m, PER, 3) each step's interior sample poses and its end (curve, then run-in)
    boxes: NDArray[np.float64]  # (m, PER, nb, 6) the footprint placed at each of them
    forward: NDArray[np.float64]  # (m,) signed distance (m) each step moves along the heading it starts with
    moving: NDArray[np.bool_]  # (m,) whether the step moves at all


@dataclass
class SearchStats:
    expanded: int = 0
    shots: int = 0


class AgentPlanner:
    """Plans one robot (its :class:`AgentSpec`) under CBS constraints; build once per robot, call :meth:`plan`."""

    def __init__(
        self,
        spec: AgentSpec,
        config: PlannerConfig,
        blocks: list[BlockGeometry],
        scenario_obstacles: NDArray[np.float64],  # (n, 1, 6)
        arena: NDArray[np.float64],  # [xmin, ymin, xmax, ymax]
        holonomic: HolonomicHeuristic | None = None,
        prefix: Trajectory | None = None,
        obstacle_ids: Sequence[str] = (),
        discs: Discs | None = None,
        reference_bounds: NDArray[np.float64] | None = None,
    ) -> None:
        """``prefix``: what the robot did before ``spec.start_time`` (an earlier planning stage), kept as is;
        ``obstacle_ids``: the scenario obstacles' ids, in the order of ``scenario_obstacles`` (for messages);
        ``discs``: disc obstacles, tested exactly (kept ``config.clearance`` away like the rectangles);
        ``reference_bounds`` ``[xmin, ymin, xmax, ymax]`` (m): where given, the rear axle must stay inside it too
        (CL-CBS bounds the reference point, not the footprint)."""
        self.spec = spec
        discs = discs or Discs()
        self.discs = np.array(discs.rows, dtype=float).reshape(-1, 3).copy()
        self.discs[:, 2] += config.clearance
        self.disc_labels = tuple(f"obstacle '{i}'" for i in discs.ids)
        self.reference_bounds = reference_bounds
        self._bounds = np.zeros(0) if reference_bounds is None else np.asarray(reference_bounds, dtype=np.float64)
        self.config = config
        self.blocks = blocks
        self.arena = np.ascontiguousarray(arena, dtype=np.float64)
        self.holonomic = holonomic
        self.prefix = prefix
        self.car = Footprint.car(config.car)
        self.step = config.step
        n_obstacles = len(scenario_obstacles.reshape(-1, 6))
        ids = list(obstacle_ids) if len(obstacle_ids) == n_obstacles else [str(k) for k in range(n_obstacles)]
        self.contexts = self._contexts(scenario_obstacles.reshape(-1, 6), tuple(f"obstacle '{i}'" for i in ids))
        self.unreachable = self._unreachable_leg()  # a leg whose fixed end is blocked, or None
        self.failure: LegFailure | None = None  # why the last call of plan() found nothing
        self.deadline: float | None = None  # time.monotonic() after which plan() raises SearchLimit (None: only its
        # expansion limit)
        self._rest_from = 0  # set by plan()
        # What does not depend on time or constraints, by (leg, pose bytes): a CBS replans the same robot from the
        # same start many times and its searches expand mostly the same poses again (a generated 8-robot instance:
        # 13,326 expansions of 1,300 distinct poses), so each pose's motions, shot and curve distance are worked out
        # once per planner.  The values are exactly what would be recomputed.
        self._motion_cache: dict[tuple[int, bytes], _Motions] = {}
        self._shot_cache: dict[tuple[int, bytes], _ShotGeometry | None] = {}
        self._cache_bytes = 0  # the arrays held by the two caches above; emptied past CACHE_BYTES
        self._distance_cache: dict[tuple[int, bytes], tuple[float, float]] = {}  # (curve, lower bound)

    # ---- precomputation ---------------------------------------------------------------------
    def _primitives(self, radius: float, reverse: bool) -> NDArray[np.float64]:
        k = 1.0 / radius
        rows = [(self.step, 0.0), (self.step, k), (self.step, -k)]
        if reverse:
            rows += [(-self.step, 0.0), (-self.step, k), (-self.step, -k)]
        rows.append((0.0, 0.0))
        return np.array(rows)

    def _delivered_pose(self, leg: Leg) -> PoseTuple:
        """Where a push leg leaves its block: centre ``axle_to_block`` ahead of the delivery pose, aligned with it."""
        d = self.config.car.axle_to_block(self.blocks[leg.block].size)
        x, y, yaw = leg.goal
        return (x + d * math.cos(yaw), y + d * math.sin(yaw), yaw)

    @staticmethod
    def _leg_end(leg: Leg) -> PoseTuple:
        return leg.connector[-1] if leg.connector else leg.goal

    def _contexts(self, scenario_obstacles: NDArray[np.float64], obstacle_labels: tuple[str, ...]) -> list[LegContext]:
        spec, car = self.spec, self.config.car
        mine = [b for b in spec.blocks if b not in spec.delivered_before]
        others = [b for b in range(len(self.blocks)) if b not in spec.blocks]
        delivered = [(b, pose) for b, _, pose in (self.prefix.deliveries if self.prefix is not None else ())]

        def boxes(rows: list[NDArray[np.float64]]) -> NDArray[np.float64]:
            return np.concatenate(rows).reshape(-1, 6) if rows else np.zeros((0, 6))

        contexts: list[LegContext] = []
        for leg in spec.legs:
            # Resting blocks: everybody else's at their starts (conservatively, even after they are picked up),
            # this robot's own blocks not pushed yet, and its delivered ones where it left them.  Resting blocks and
            # obstacles are kept ``clearance`` away, for the trackers' errors -- not the delivered blocks, which the
            # robot backs off from flush.  The run-in to the block a leg approaches meets it flush (and only heads at
            # it): it is checked without that block.
            if leg.block < 0:  # a goto leg: every block of this robot not yet pushed is still resting
                pending = list(mine)
            else:
                pending = [b for b in mine[mine.index(leg.block) :] if not (leg.kind == "push" and b == leg.block)]
            margin = self.config.clearance
            resting = [inflate(scenario_obstacles, margin)]
            resting += [inflate(self.blocks[b].start_box(), margin) for b in others + pending if b != leg.block]
            target = [inflate(self.blocks[leg.block].start_box(), margin)] if leg.block in pending else []
            at_goal = [block_box(pose, self.blocks[b].square) for b, pose in delivered]
            resting_labels = obstacle_labels + tuple(
                f"block '{self.blocks[b].id}' resting at its start" for b in others + pending if b != leg.block
            )
            target_labels = (f"block '{self.blocks[leg.block].id}' resting at its start",) if target else ()
            at_goal_labels = tuple(f"block '{self.blocks[b].id}' where it was delivered" for b, _ in delivered)
            radius = leg.profile.radius(car)
            footprint = self.blocks[leg.block].on_bumper if leg.profile.with_block else self.car
            contexts.append(
                LegContext(
                    leg,
                    footprint,
                    boxes([*resting, *target, *at_goal]),
                    radius,
                    leg.profile.reverse,
                    self._primitives(radius, leg.profile.reverse),
                    boxes(at_goal),
                    run_in_obstacles=boxes([*resting, *at_goal]),
                    labels=resting_labels + target_labels + at_goal_labels,
                    run_in_labels=resting_labels + at_goal_labels,
                )
            )
            if leg.kind == "push":
                mine.remove(leg.block)
                delivered.append((leg.block, self._delivered_pose(leg)))
        at_goal = [block_box(pose, self.blocks[b].square) for b, pose in delivered]
        contexts.append(LegContext(None, self.car, np.zeros((0, 6)), 1.0, False, np.zeros((1, 2)), boxes(at_goal)))
        # Lower bounds for the legs after each one (steps): the run-in plus the shortest path of each later leg.
        total = 0.0
        for i in range(len(spec.legs) - 1, -1, -1):
            contexts[i].rest = total
            leg = spec.legs[i]
            start = spec.start if i == 0 else self._leg_end(spec.legs[i - 1])
            length = curve_length(start, leg.goal, contexts[i].radius, contexts[i].reverse)
            if self.holonomic is not None:  # round the obstacles too: both are lower bounds, take the larger
                around = self.holonomic.distance(leg.goal, start)
                length = max(length, around) if math.isfinite(around) else length  # (inf: the search finds out)
            total += len(leg.connector) + math.ceil(length / self.step - 1e-9)
        return contexts

    # ---- collision tests ------------------------------------------------------------------------
    def _free(
        self, ctx: LegContext, poses: NDArray[np.float64], obstacles: NDArray[np.float64] | None = None
    ) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        """Time-independent validity of ``poses`` (``(..., 3)``): in the arena, clear of resting blocks (the leg's,
        or ``obstacles``) and disc obstacles, the rear axle in the reference bounds where they are kept; and the
        placed boxes.  (One compiled loop, :func:`pushr.planning.collision_kernel.static_free`.)"""
        obstacles = ctx.obstacles if obstacles is None else obstacles
        boxes = ctx.footprint.place(poses)
        lead = boxes.shape[:-2]
        flat = boxes.reshape(-1, *boxes.shape[-2:])
        ok = np.empty(len(flat), dtype=bool)
        static_free(
            flat,
            np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3),
            ctx.reach,
            self.arena,
            obstacles,
            ctx.obstacle_radii(obstacles),
            self.discs,
            self._bounds,
            ok,
        )
        return ok.reshape(lead), boxes

    @staticmethod
    def _run_in_samples(start: NDArray[np.float64], run: NDArray[np.float64]) -> NDArray[np.float64]:
        """The run-in's sample poses ``(n, PER, 3)`` from ``start`` through the connector poses ``run`` ``(n, 3)``:
        the run-in is straight, so it is interpolated linearly."""
        run_prev = np.vstack([start[None], run[:-1]])
        return run_prev[:, None] + (run - run_prev)[:, None] * (np.arange(1, PER + 1) / PER)[:, None]

    def _blocked(
        self, ctx: LegContext, poses: NDArray[np.float64], obstacles: NDArray[np.float64], labels: tuple[str, ...]
    ) -> str | None:
        """What keeps the leg's footprint at ``poses`` (``(..., 3)``) from being free: leaving the arena, or the
        first resting block or obstacle it overlaps; None if every pose is free."""
        free, boxes = self._free(ctx, poses, obstacles)
        if free.all():
            return None
        bad = boxes[~free]  # (k, nb, 6)
        if not footprint_inside(bad, self.arena).all():
            return f"leaves the arena {[float(v) for v in self.arena]}"
        if self.reference_bounds is not None:
            p = poses.reshape(-1, 3)
            x0, y0, x1, y1 = self.reference_bounds
            if ((p[:, 0] < x0) | (p[:, 0] > x1) | (p[:, 1] < y0) | (p[:, 1] > y1)).any():
                return f"puts the rear axle outside the bounds {[float(v) for v in self.reference_bounds]}"
        if len(self.discs):
            disc_hits = footprints_hit_discs(bad, self.discs).any(axis=0)
            if disc_hits.any():
                return f"overlaps {self.disc_labels[int(np.argmax(disc_hits))]}"
        hits = footprints_overlap(bad[:, None], obstacles[None, :, None, :]).any(axis=0)  # (n,)
        k = int(np.argmax(hits))
        return f"overlaps {labels[k]}" if hits.any() and k < len(labels) else "overlaps a resting block or obstacle"

    def _unreachable_leg(self) -> LegFailure | None:
        """The first leg whose goal pose or run-in can never be free (time- and constraint-independent), or None.

        A leg ends only at its goal pose, followed by its fixed run-in, checked against the same arena and resting
        blocks as in :meth:`_shot`: if either is blocked no search can finish the leg.
        """
        for i, ctx in enumerate(self.contexts[:-1]):
            leg = ctx.leg
            assert leg is not None
            goal = np.array(leg.goal, dtype=float)
            name = {"push": "delivery pose", "goto": "goal pose"}.get(leg.kind, "pre-contact pose")
            what = self._blocked(ctx, goal[None], ctx.obstacles, ctx.labels)
            if what is not None:
                pose = ", ".join(f"{v:.3f}" for v in goal)
                return self._leg_failure(i, f"its {name} [{pose}] {what} (found before searching)", True)
            if leg.connector:
                run = np.array(leg.connector, dtype=float).reshape(-1, 3)
                obstacles = ctx.run_in_obstacles if ctx.run_in_obstacles is not None else ctx.obstacles
                labels = ctx.run_in_labels if ctx.run_in_obstacles is not None else ctx.labels
                what = self._blocked(ctx, self._run_in_samples(goal, run), obstacles, labels)
                if what is not None:
                    return self._leg_failure(i, f"its run-in to contact {what} (found before searching)", True)
        return None

    def _leg_failure(self, leg: int, reason: str, before_search: bool = False) -> LegFailure:
        """A :class:`LegFailure` for leg index ``leg`` of this robot (``len(legs)``: after its last leg)."""
        if leg >= len(self.spec.legs):
            return LegFailure(self.spec.robot, "wait", None, reason, before_search)
        info = self.spec.legs[leg]
        name = "backoff" if info.kind == "approach" and info.profile.name == "backoff" else info.kind
        block = self.blocks[info.block].id if info.block >= 0 else None
        return LegFailure(self.spec.robot, name, block, reason, before_search)

    # ---- heuristic -------------------------------------------------------------------------------
    def _h(self, ctx: LegContext, node: _Node) -> float:
        """Lower bound (steps) from ``node`` to the end of its last leg; records the curve distance on the node."""
        if ctx.leg is None:
            return 0.0
        key = (node.leg, node.pose.tobytes())
        known = self._distance_cache.get(key)
        if known is None:
            curve = curve_length(node.pose, ctx.leg.goal, ctx.radius, ctx.reverse)
            around = self.holonomic.distance(ctx.leg.goal, node.pose) if self.holonomic is not None else curve
            if len(self._distance_cache) > 1_000_000:  # two floats an entry: about 200 MB, then start again
                self._distance_cache.clear()
            known = self._distance_cache[key] = (curve, max(curve, around))
        node.to_goal, d = known
        if not math.isfinite(d):
            return math.inf  # walled off from the leg's goal (the grid heuristic is admissible): never expanded
        # Every step covers at most one step length, so a whole number of steps is still a lower bound.
        steps = math.ceil(d / self.step - 1e-9) + len(ctx.leg.connector) + ctx.rest
        # ... and so is the time left until the robot may rest at its final pose for good (time pruning).
        return max(steps, self._rest_from - node.t)

    def _key(self, pose: NDArray[np.float64], t: int, leg: int) -> tuple[int, int, int, int, int]:
        res = self.config.xy_resolution
        bins = self.config.yaw_bins
        return (
            leg,
            t,
            math.floor(pose[0] / res),
            math.floor(pose[1] / res),
            math.floor((pose[2] + math.pi) / (2 * math.pi) * bins) % bins,
        )

    # ---- analytic expansion ------------------------------------------------------------------------
    def _step_fractions(self, path: NDArray[np.float64], length: float) -> NDArray[np.float64]:
        """Where a Reeds-Shepp shot (``path``, :func:`pushr.models.reeds_shepp.path_between`, ``length`` m) is cut
        into steps: ``(n, PER)`` fractions of its length (interior..., end).

        Each stretch between cusps is cut on its own into steps of at most one primitive's length, so a cusp is
        always a plan state: a step never drives forward and back within itself (which would hide a change of
        direction from the switch penalty and leave a tracker a manoeuvre of a few centimetres inside a step).
        The cusps are where the path's segments change sign, rounded to a grid of ``CUSP_MIN_STEPS`` of a step
        along the path (below).
        """
        # Each cusp is taken at the nearest point of a grid of a tenth of a step along the path, where sampling the
        # curve there put it before the exact cusps: an exact cusp can need one step more for the same stretch (S4.a
        # with its file's assignment: 27.5 s -> 29.0 s makespan), a step may carry up to half a grid cell (1 cm) of
        # the other direction.  A segment shorter than a grid cell sets no direction (the words leave segments of
        # 1e-15 of either sign).
        radius = length / float(path[6]) if path[6] > 0 else 1.0
        m = max(8, math.ceil(length / (CUSP_MIN_STEPS * self.step)))
        exact = cusp_fractions(path, CUSP_MIN_STEPS * self.step / radius)
        cuts = [0.0, *sorted({round(float(c) * m) / m for c in exact} - {0.0, 1.0}), 1.0]
        rows = []
        sub = np.arange(1, PER + 1) / PER
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            k = max(1, math.ceil((b - a) * length / self.step - 1e-9))
            rows.append(a + (b - a) * (np.arange(k)[:, None] + sub) / k)
        out = np.vstack(rows)
        out[-1, -1] = 1.0
        return out

    def _shot_geometry(self, pose: NDArray[np.float64], ctx: LegContext) -> _ShotGeometry | None:
        """The time-independent part of a shot from ``pose``: the shortest curve to the leg's goal cut into steps,
        then the run-in, with every sample's boxes; None where a sample is not free (arena, resting blocks,
        obstacles), whatever the time."""
        leg = ctx.leg
        assert leg is not None
        if ctx.reverse:  # Reeds-Shepp: computed once, its cusps from its segments, its poses in one loop
            path = path_between(pose, np.asarray(leg.goal, dtype=np.float64), ctx.radius)
            length = float(path[6]) * ctx.radius
        else:
            length = curve_length(pose, leg.goal, ctx.radius, ctx.reverse)
        n = math.ceil(length / self.step - 1e-9) if length > 1e-9 else 0
        if n:
            if ctx.reverse:
                fractions = self._step_fractions(path, length)
                n = len(fractions)
                both = path_poses(pose, path, ctx.radius, fractions.ravel()).reshape(n, PER, 3)
            else:
                fractions = (np.arange(n)[:, None] + np.arange(1, PER + 1) / PER) / n  # (n, PER): interior..., end
                both = curve_poses(pose, leg.goal, ctx.radius, False, fractions.ravel()).reshape(n, PER, 3)
            both[-1, -1] = leg.goal  # exact
        else:
            both = np.zeros((0, PER, 3))
        run = np.array(leg.connector).reshape(-1, 3)
        free, boxes = self._free(ctx, both)  # (n, PER)
        if n and not free.all():
            return None
        if len(run):
            straight = self._run_in_samples(both[-1, -1] if n else pose, run)
            free, run_boxes = self._free(ctx, straight, ctx.run_in_obstacles)
            if not free.all():
                return None
            both = np.concatenate([both, straight])  # the run-in is straight: interpolate linearly
            boxes = np.concatenate([boxes, run_boxes]) if n else run_boxes
        ends = both[:, -1]
        prev = np.vstack([pose[None], ends[:-1]]) if len(both) else np.zeros((0, 3))
        forward = np.cos(prev[:, 2]) * (ends[:, 0] - prev[:, 0]) + np.sin(prev[:, 2]) * (ends[:, 1] - prev[:, 1])
        moving = np.hypot(ends[:, 0] - prev[:, 0], ends[:, 1] - prev[:, 1]) > 1e-12
        for a in (both, boxes, forward, moving):
            a.flags.writeable = False  # shared by every search that shoots from this pose
        return _ShotGeometry(both, boxes, forward, moving)

    def _shot(self, node: _Node, ctx: LegContext, cons: ConstraintSet, stats: SearchStats) -> _Node | None:
        """Finish the leg from ``node``: wait d steps, the shortest curve to the leg's goal, then its run-in.

        The smallest delay d in 0 .. ``max_delay`` that clears every constraint is taken; None if none does.
        """
        leg = ctx.leg
        assert leg is not None
        stats.shots += 1
        cfg = self.config
        key = (node.leg, node.pose.tobytes())
        if key in self._shot_cache:
            geometry = self._shot_cache[key]
        else:
            geometry = self._shot_geometry(node.pose, ctx)
            self._remember(self._shot_cache, key, geometry, geometry.boxes.nbytes if geometry is not None else 0)
        if geometry is None:
            return None
        both, boxes, forward, moving = geometry.both, geometry.boxes, geometry.forward, geometry.moving
        m = len(both)
        ends, subs = both[:, -1], both[:, :-1]
        earliest = 0
        if cfg.time_pruning and cons and node.leg == len(self.spec.legs) - 1:
            # The robot's last leg: it must arrive after the last sample at which resting at its final pose is
            # forbidden, or it cannot stay there (the finished robot only waits) -- arriving earlier is a dead end.
            done = self.contexts[-1]
            settle = cons.settle_q(done.footprint.place(both[-1, -1] if m else node.pose), done.delivered_boxes)
            earliest = max(0, settle // PER + 1 - node.t - m)
        delay = self._delay(node, ctx, cons, boxes.reshape(PER * m, *boxes.shape[2:]), earliest) if cons and m else 0
        if delay is None:
            return None
        # Phases and costs: reversing away from a delivered block is "backoff"; other steps take the leg's kind.
        backing = leg.profile.name == "backoff"
        phases = [leg.kind] * delay + ["backoff" if backing and f < -1e-12 else leg.kind for f in forward]
        reversing = node.reversing
        cost = float(delay + m)
        for f, mv in zip(forward, moving, strict=True):
            if mv:
                rev = bool(f < -1e-12)
                cost += (cfg.reverse_penalty if rev else 0.0) + (cfg.switch_penalty if rev != reversing else 0.0)
                reversing = rev
        if delay:
            ends = np.vstack([np.repeat(node.pose[None], delay, axis=0), ends])
            subs = np.concatenate([np.broadcast_to(node.pose, (delay, PER - 1, 3)), subs])
        t_end = node.t + len(ends)
        delivered, finish = node.delivered, node.finish
        if leg.kind == "push":
            delivered = delivered + ((leg.block, t_end, self._delivered_pose(leg)),)
        if leg.kind in ("push", "goto"):  # a robot's work ends with its last delivery or its arrival
            finish = t_end
        final = np.array(ends[-1]) if len(ends) else node.pose.copy()
        return _Node(
            final,
            t_end,
            node.leg + 1,
            node.g + cost,
            node,
            ends,
            subs,
            tuple(phases),
            leg.block,
            reversing,
            delivered,
            finish,
        )

    def _delay(
        self, node: _Node, ctx: LegContext, cons: ConstraintSet, boxes: NDArray[np.float64], earliest: int = 0
    ) -> int | None:
        """The smallest wait d, ``earliest`` <= d <= ``max_delay`` steps, before a shot (its sample boxes
        ``(PER * m, nb, 6)``) such that waiting d steps at the node and then driving the shot violates no
        constraint; None if there is none.

        Asked of where the constraints are, not of every delay: each (sample, row) pair that overlaps in space
        (:meth:`ConstraintSet.overlapping_windows`) rules out the delays that put the sample inside the row's
        time window, an interval of d; the first d no interval covers is the answer.  (The same answer as trying
        the delays one by one, at a cost independent of ``max_delay``.)"""
        cap = self.config.max_delay
        q0 = PER * node.t
        here = ctx.footprint.place(node.pose)
        _, w_from, w_to = cons.overlapping_windows(here[None], ctx.reach, ctx.delivered_boxes)
        future = w_to >= q0 + 1
        if future.any():  # waiting d steps covers samples q0 + 1 .. q0 + PER * d
            first_bad = max(q0 + 1, int(w_from[future].min()))
            cap = min(cap, (first_bad - q0 - 1) // PER)
        if cap < earliest:
            return None
        i, f, t = cons.overlapping_windows(boxes, ctx.reach, ctx.delivered_boxes)
        rel = i + 1  # sample i of the shot is at q0 + PER * d + rel
        lo = np.maximum(-((q0 + rel - f) // PER), earliest)  # ceil((f - q0 - rel) / PER)
        hi = np.minimum((t - q0 - rel) // PER, cap)
        keep = lo <= hi
        marks = np.zeros(cap + 2, dtype=np.int64)  # a difference array over d = 0 .. cap
        np.add.at(marks, lo[keep], 1)
        np.add.at(marks, hi[keep] + 1, -1)
        ruled_out = np.cumsum(marks)[: cap + 1] > 0
        free = np.flatnonzero(~ruled_out[earliest:])
        return int(free[0]) + earliest if len(free) else None

    # ---- the search -----------------------------------------------------------------------------------
    def plan(self, constraints: Iterable[Constraint]) -> tuple[Trajectory | None, int]:
        """The cheapest trajectory under ``constraints`` (None if none within the limits), and the expansions used.

        On None, :attr:`failure` says which leg could not be finished and why: a leg whose fixed end is blocked
        fails before any expansion; otherwise the leg is the furthest one the search reached.
        """
        cfg = self.config
        self.failure = None
        if self.unreachable is not None:
            self.failure = self.unreachable
            return None, 0
        constraints = list(constraints)
        cons = ConstraintSet(constraints)
        self._rest_from = 0  # the first step at which the robot may rest at its final pose for good (a bound)
        if cfg.time_pruning and cons and self.spec.legs:
            done = self.contexts[-1]
            final = np.array(self._leg_end(self.spec.legs[-1]), dtype=float)
            self._rest_from = cons.settle_q(done.footprint.place(final), done.delivered_boxes) // PER + 1
        stats = SearchStats()
        counter = itertools.count()
        prefix = self.prefix
        start = _Node(
            np.array(self.spec.start, dtype=float),
            self.spec.start_time,
            0,
            0.0,
            None,
            delivered=prefix.deliveries if prefix is not None else (),
            finish=prefix.finish if prefix is not None else 0,
        )
        n_legs = len(self.spec.legs)
        heap: list[tuple[float, float, int, _Node]] = []
        closed: set[tuple[int, int, int, int, int]] = set()

        def push(child: _Node) -> None:
            if self._key(child.pose, child.t, child.leg) in closed:
                return
            h = self._h(self.contexts[child.leg], child)
            if h == math.inf:
                return
            f = child.g + cfg.heuristic_weight * h
            heapq.heappush(heap, (f, -child.g, next(counter), child))

        first = self.contexts[0]
        at_start = first.footprint.place(start.pose)[None]
        if n_legs and cons.violated(at_start, np.array([PER * start.t]), first.reach, first.delivered_boxes).any():
            self.failure = self._leg_failure(0, "a constraint forbids its start pose")
            return None, 0
        push(start)
        since_shot: dict[int, int] = {}
        t_limit = self.spec.start_time + cfg.max_steps
        done = self.contexts[n_legs]
        furthest = 0  # the furthest leg any expanded node was on
        while heap:
            node = heapq.heappop(heap)[3]
            ctx = self.contexts[node.leg]
            if node.leg == n_legs and PER * node.t > cons.settle_q(
                done.footprint.place(node.pose), done.delivered_boxes
            ):
                return self._trajectory(node), stats.expanded
            key = self._key(node.pose, node.t, node.leg)
            if key in closed:
                continue
            closed.add(key)
            stats.expanded += 1
            furthest = max(furthest, node.leg)
            if stats.expanded > cfg.max_expansions:
                self.failure = self._leg_failure(
                    furthest,
                    f"the search gave up after {cfg.max_expansions} expansions under {len(constraints)} constraint(s)",
                )
                return None, stats.expanded
            if self.deadline is not None and stats.expanded % 32 == 1 and time.monotonic() > self.deadline:
                # Raised, not a None: out of time is not "no path", and the conflict-based search must not prune
                # the node (or report the robot as unable to finish its legs) for it.
                self.failure = self._leg_failure(furthest, f"the time limit ran out after {stats.expanded} expansions")
                raise SearchLimit(f"the time limit ran out in {self.spec.robot}'s search ({stats.expanded} expansions)")
            if node.t >= t_limit:
                continue
            if ctx.leg is not None:
                since = since_shot.get(node.leg, cfg.shot_every)
                near = node.to_goal < cfg.shot_distance
                if since >= cfg.shot_every or near:
                    since_shot[node.leg] = 0
                    finished = self._shot(node, ctx, cons, stats)
                    if finished is not None:
                        push(finished)
                else:
                    since_shot[node.leg] = since + 1
            for child in self._children(node, ctx, cons):
                push(child)
        self.failure = self._leg_failure(
            furthest,
            f"no state left to expand after {stats.expanded} expansions under {len(constraints)} constraint(s)"
            f" within {cfg.max_steps} steps",
        )
        return None, stats.expanded

    def _remember(self, cache: dict[Any, Any], key: tuple[int, bytes], value: Any, nbytes: int) -> None:
        """Keep ``value`` in ``cache``; past :data:`CACHE_BYTES` both pose caches start again empty."""
        self._cache_bytes += nbytes + 200  # and the key and the entry
        if self._cache_bytes > CACHE_BYTES:
            self._motion_cache.clear()
            self._shot_cache.clear()
            self._cache_bytes = nbytes + 200
        cache[key] = value

    def _motions(self, pose: NDArray[np.float64], ctx: LegContext) -> _Motions:
        """Every primitive of the leg from ``pose``: its samples' poses ``(P, PER, 3)``, whether each is free of the
        arena's edges, resting blocks and obstacles ``(P, PER)``, and the placed footprints; time-independent."""
        rel = ctx.motions  # the precomputed body-frame motions, composed here
        x, y, yaw = pose
        c, sn = math.cos(yaw), math.sin(yaw)
        both = np.empty_like(rel)
        both[..., 0] = x + c * rel[..., 0] - sn * rel[..., 1]
        both[..., 1] = y + sn * rel[..., 0] + c * rel[..., 1]
        both[..., 2] = yaw + rel[..., 2]
        free, boxes = self._free(ctx, both)
        for a in (both, free, boxes):
            a.flags.writeable = False  # shared by every search that expands this pose
        return both, free, boxes

    def _children(self, node: _Node, ctx: LegContext, cons: ConstraintSet) -> list[_Node]:
        """The valid successors of ``node`` by the leg's motion primitives (and the wait)."""
        cfg = self.config
        primitives = ctx.primitives
        if cfg.time_pruning and ctx.leg is not None and PER * node.t >= cons.last_change_q:
            # No constraint goes away after now, so the world is static from here on: a wait only costs, and
            # every state it leads to is reached as cheaply without it.  (The last row is the wait.)
            primitives = primitives[:-1]
        s, k = primitives[:, 0], primitives[:, 1]
        key = (node.leg, node.pose.tobytes())
        cached = self._motion_cache.get(key)
        if cached is None:
            cached = self._motions(node.pose, ctx)
            self._remember(self._motion_cache, key, cached, sum(a.nbytes for a in cached))
        both, free, boxes = cached
        n_prims = len(primitives)  # all of them, or all but the wait
        both, free, boxes = both[:n_prims], free[:n_prims], boxes[:n_prims]
        ends, subs = both[:, -1], both[:, :-1]
        if cons:
            # Only the motions free of the static world can be ruled out by a constraint: test those.
            static_ok = np.flatnonzero(free.all(axis=1))
            free = free.copy()
            if len(static_ok):
                qs = np.tile(PER * node.t + np.arange(1, PER + 1), len(static_ok))
                flat = boxes[static_ok].reshape(len(static_ok) * PER, *boxes.shape[2:])
                hit = cons.violated(flat, qs, ctx.reach, ctx.delivered_boxes).reshape(len(static_ok), PER)
                free[static_ok] &= ~hit
        ok = np.asarray(free).all(axis=1)
        phase = "wait" if ctx.leg is None else ctx.leg.kind
        reverse_phase = "backoff" if ctx.leg is not None and ctx.leg.profile.name == "backoff" else phase
        block = -1 if ctx.leg is None else ctx.leg.block
        out = []
        for i in np.flatnonzero(ok):
            si, ki = float(s[i]), float(k[i])
            moving = si != 0.0
            rev = si < 0.0
            cost = 1.0
            if moving:
                cost += (cfg.reverse_penalty if rev else 0.0) + (cfg.turn_penalty if ki != 0.0 else 0.0)
                cost += cfg.switch_penalty if rev != node.reversing else 0.0
            pose = ends[i].copy()
            pose[2] = wrap_scalar(float(pose[2]))
            out.append(
                _Node(
                    pose,
                    node.t + 1,
                    node.leg,
                    node.g + cost,
                    node,
                    ends[i : i + 1],
                    subs[i : i + 1],
                    (reverse_phase if rev else phase,),
                    block,
                    rev if moving else node.reversing,
                    node.delivered,
                    node.finish,
                )
            )
        return out

    # ---- reconstruction ----------------------------------------------------------------------------------
    def _trajectory(self, node: _Node) -> Trajectory:
        """The states from the search (after ``prefix``, if any) as a :class:`Trajectory`."""
        chain: list[_Node] = []
        n: _Node | None = node
        while n is not None:
            chain.append(n)
            n = n.parent
        chain.reverse()
        poses = [chain[0].pose[None]]
        subs: list[NDArray[np.float64]] = []
        phases: list[str] = []
        blocks: list[int] = []
        for n in chain[1:]:
            assert n.steps is not None and n.step_subs is not None
            poses.append(n.steps)
            subs.append(n.step_subs)
            phases.extend(n.step_phases)
            blocks.extend([n.step_block] * len(n.step_phases))
        phases.append("wait")  # accepted: the robot stays
        blocks.append(-1)
        all_poses = np.vstack(poses)
        all_subs = np.concatenate(subs) if subs else np.zeros((0, PER - 1, 3))
        all_poses[:, 2] = wrap_angle(all_poses[:, 2])
        if len(all_subs):
            all_subs[..., 2] = wrap_angle(all_subs[..., 2])
        if self.prefix is not None:
            k0 = self.spec.start_time
            head = self.prefix.padded(k0 + 1)
            all_poses = np.vstack([head.poses[:k0], all_poses])
            all_subs = np.concatenate([head.subs[:k0], all_subs])
            phases = list(head.phases[:k0]) + phases
            blocks = list(head.blocks[:k0]) + blocks
        return Trajectory(
            self.spec.robot, all_poses, all_subs, tuple(phases), tuple(blocks), node.delivered, node.finish, node.g
        )
