"""CL-CBS for car-like pushers: the body-conflict domain on :mod:`pushr.search.ecbs`, and the scenario driver.

High level (Wen et al. 2022): conflict-based search on the sum of costs.  The
first conflict is the earliest sample (quarter step) at which two robots' occupancies
overlap -- car footprints, blocks on bumpers and delivered blocks, with the
final time steps included (upstream skipped them).  It gives each robot a body
constraint (:mod:`.constraints`): "do not overlap the other robot's occupancy
along its trajectory during [t, t + window]" -- or its occupancy for ever
when it has finished and stays, or the delivered block for ever when the
overlap is with a delivered block, which does not move again.
Only the constrained robot is replanned.

:func:`plan_scenario` builds each robot's legs from the assignment and plans
all robots jointly, either their whole sequences at once (``joint``, the
default) or in the paper's stages: every robot's approach, then every robot's
push, block by block (``two-stage``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.models.footprint import Footprint, bounding_circles, could_overlap, footprints_overlap, inflate
from pushr.models.scenario import Scenario
from pushr.planning.constraints import FOREVER, Constraint, moving, static
from pushr.planning.holonomic import HolonomicHeuristic
from pushr.planning.hybrid_astar import AgentPlanner, Discs, LegFailure
from pushr.planning.model import AgentSpec, BlockGeometry, PlannerConfig, block_geometry, build_legs
from pushr.planning.trajectory import SAMPLES_PER_STEP, Trajectory
from pushr.search.ecbs import LowLevelPlan, RootSpec, SearchLimit, conflict_based_search
from pushr.util.errors import PushrError

STAGINGS = ("joint", "two-stage")


class PlanningFailed(PushrError):
    """No plan within the limits: exit code 3.

    ``failure`` (where known): the robot, the leg and the block whose low-level search failed, and why.
    """

    exit_code = 3

    def __init__(self, message: str, failure: LegFailure | None = None) -> None:
        super().__init__(" ".join(message.split()))  # one line
        self.failure = failure


@dataclass
class _Occupancy:
    boxes: NDArray[np.float64]  # (Q, nb, 6)
    settled_from: int  # first sample at which the robot rests for good
    circles: NDArray[np.float64]  # (Q, 3): a bounding circle of each sample's boxes (x, y, radius; m)


class BodyConflictDomain:
    """The CBS domain: robots' trajectories, body conflicts, body constraints."""

    def __init__(
        self,
        planners: list[AgentPlanner],
        config: PlannerConfig,
        blocks: list[BlockGeometry],
        fixed: tuple[Constraint, ...] = (),
    ) -> None:
        self.planners = planners
        self.fixed = frozenset(fixed)  # kept by every robot at every node, beside the node's own constraints
        self.config = config
        self.blocks = blocks
        self.car = Footprint.car(config.car)
        self._cache: dict[tuple[int, int], _Occupancy] = {}
        self.root_failure: LegFailure | None = None  # a robot that cannot plan even without constraints
        self.last_failure: LegFailure | None = None  # the latest low-level failure under constraints

    @property
    def num_agents(self) -> int:
        return len(self.planners)

    def plan(
        self,
        agent: int,
        tasks: Sequence[Any],
        constraints: frozenset[Constraint],
        paths: Sequence[Trajectory | None],
        w: float,
    ) -> LowLevelPlan[Trajectory] | None:
        trajectory, expanded = self.planners[agent].plan(sorted(constraints | self.fixed))
        if trajectory is None:
            failure = self.planners[agent].failure
            if constraints:
                self.last_failure = failure
            elif self.root_failure is None:
                self.root_failure = failure
            return None
        return LowLevelPlan(trajectory, trajectory.cost, trajectory.cost, expanded)

    # ---- conflicts ----------------------------------------------------------------------------
    def _occupancy(self, trajectory: Trajectory, n_samples: int) -> _Occupancy:
        key = (id(trajectory), n_samples)
        cached = self._cache.get(key)
        if cached is None:
            if len(self._cache) > 4096:
                self._cache.clear()
            settled = SAMPLES_PER_STEP * (trajectory.length - 1)
            boxes = trajectory.occupancy(n_samples, self.car, self.blocks)
            cached = _Occupancy(boxes, settled, bounding_circles(boxes))
            self._cache[key] = cached
        return cached

    def _overlaps(self, paths: Sequence[Trajectory]) -> list[tuple[int, int, NDArray[np.bool_]]]:
        n_samples = SAMPLES_PER_STEP * (max(p.length for p in paths) - 1) + 1
        occ = [self._occupancy(p, n_samples) for p in paths]
        out = []
        tol = -self.config.clearance
        for i in range(len(paths)):
            for j in range(i + 1, len(paths)):
                # Only the samples whose bounding circles could overlap go to the exact test: the same result,
                # without the separating-axis test of every pair of cars far apart (most of them, at scale).
                near = np.flatnonzero(could_overlap(occ[i].circles, occ[j].circles, tol))
                if not len(near):
                    continue
                hits = np.zeros(n_samples, dtype=bool)  # (Q,)
                hits[near] = footprints_overlap(occ[i].boxes[near], occ[j].boxes[near], tol)
                if hits.any():
                    out.append((i, j, hits))
        return out

    def first_conflict(self, paths: Sequence[Trajectory], tasks: Sequence[Any]) -> tuple[Any, ...] | None:
        best = None
        for i, j, hits in self._overlaps(paths):
            q = int(np.argmax(hits))
            if best is None or q < best[0]:
                best = (q, i, j)
        if best is None:
            return None
        q, i, j = best
        n_samples = SAMPLES_PER_STEP * (max(p.length for p in paths) - 1) + 1
        return (q, i, j, self._occupancy(paths[i], n_samples), self._occupancy(paths[j], n_samples))

    def count_conflicts(self, paths: Sequence[Trajectory], tasks: Sequence[Any]) -> int:
        return sum(int(h.sum()) for _, _, h in self._overlaps(paths))

    def _constraint_for(self, q: int, mine: _Occupancy, theirs: _Occupancy) -> Constraint:
        """What robot "mine" must avoid to resolve an overlap with robot "theirs" at sample q."""
        boxes = theirs.boxes
        real = boxes[q][~np.isnan(boxes[q][:, 0])]
        # Conflicts are overlaps within the clearance; the constraint keeps "mine" out of their boxes grown by
        # it (at least as strict as the conflict test on every separating axis, so the conflict is resolved).
        margin = self.config.clearance
        if q >= theirs.settled_from:
            return static(q, FOREVER, inflate(real, margin))  # they stay here for good
        hitting = real[footprints_overlap(mine.boxes[q], real[:, None, :], -margin)]
        if len(hitting) and all(_is_delivered(theirs, q, b) for b in hitting):
            return static(q, FOREVER, inflate(hitting, margin))  # delivered blocks do not move again
        window = int(round(SAMPLES_PER_STEP * self.config.constraint_window / self.config.dt))
        last = len(boxes) - 1
        entries = []
        for k in range(q, q + window + 1):
            row = boxes[min(k, last)]
            entries.append((k, inflate(row[~np.isnan(row[:, 0])], margin)))
        return moving(entries)

    def branches(self, conflict: tuple[Any, ...], tasks: Sequence[Any]) -> list[tuple[int, Constraint]]:
        q, i, j, occ_i, occ_j = conflict
        return [(i, self._constraint_for(q, occ_i, occ_j)), (j, self._constraint_for(q, occ_j, occ_i))]


def _is_delivered(occ: _Occupancy, q: int, box: NDArray[np.float64]) -> bool:
    """Whether ``box`` is one of the robot's delivered blocks (columns 2.. of its occupancy) at sample q."""
    return bool(np.any(np.all(np.isclose(occ.boxes[q, 2:], box), axis=-1)))


# ---- the plan -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlanResult:
    scenario: Scenario
    config: PlannerConfig
    assignment: dict[str, list[str]]
    trajectories: dict[str, Trajectory]  # all the same length
    runtime_s: float
    cost: float
    high_level_expanded: int
    low_level_expanded: int
    staging: str
    refined: int = 0  # robots whose arrival a makespan refinement brought forward (pushr.planning.batches)

    @property
    def makespan_steps(self) -> int:
        return max((t.finish for t in self.trajectories.values()), default=0)

    @property
    def makespan_s(self) -> float:
        return self.makespan_steps * self.config.dt


def _specs(scenario: Scenario, assignment: dict[str, list[str]], config: PlannerConfig) -> list[AgentSpec]:
    index = {b.id: i for i, b in enumerate(scenario.blocks)}
    return [
        AgentSpec(
            r.id,
            k,
            r.start.as_tuple(),
            0,
            build_legs(scenario, assignment.get(r.id, []), config, goal=r.goal),
            tuple(index[b] for b in assignment.get(r.id, [])),
        )
        for k, r in enumerate(scenario.robots)
    ]


def _search(
    planners: list[AgentPlanner],
    config: PlannerConfig,
    blocks: list[BlockGeometry],
    deadline: float,
    fixed: tuple[Constraint, ...] = (),
):
    """CBS over ``planners`` (each also keeping the ``fixed`` constraints); :class:`PlanningFailed` naming the
    robot, leg and block that failed."""
    for p in planners:  # a leg whose fixed end is blocked fails now, before any search
        if p.unreachable is not None:
            raise PlanningFailed(f"no plan: {p.unreachable}", p.unreachable)
    domain = BodyConflictDomain(planners, config, blocks, fixed)
    left = deadline - time.monotonic()
    if left <= 0:
        raise PlanningFailed("time limit reached")
    try:
        result = conflict_based_search(
            domain, [RootSpec(0.0, (None,) * len(planners))], config.high_level_weight, time_limit=left
        )
    except SearchLimit as exc:
        last = domain.last_failure
        raise PlanningFailed(f"{exc}" + (f"; last low-level failure: {last}" if last else ""), last) from None
    if result is None:
        if domain.root_failure is not None:
            raise PlanningFailed(f"no plan even without other robots: {domain.root_failure}", domain.root_failure)
        last = domain.last_failure
        raise PlanningFailed(
            "no collision-free plan: every branch of the conflict-based search failed"
            + (f"; the last: {last}" if last else ""),
            last,
        )
    return result


def plan_scenario(
    scenario: Scenario,
    assignment: dict[str, list[str]],
    config: PlannerConfig | None = None,
    staging: str = "joint",
    time_limit: float = 60.0,
    specs: Sequence[AgentSpec] | None = None,
    fixed: Sequence[Constraint] = (),
    strict_deadline: bool = True,
) -> PlanResult:
    """Plan every robot's pushes for ``assignment`` (robot id -> block ids in order).

    ``specs``: the robots' work given directly instead of built from the assignment (a repair's legs from the
    current state, :mod:`pushr.planning.repair`); ``fixed``: constraints every robot keeps at every node of the
    search (the occupancy of robots that are not planned here and keep their plans); ``strict_deadline``: the
    low-level searches stop at the time limit too, not only the high level between them, so the limit holds to
    within one low-level check (32 expansions); False lets a low-level search started in time run to its
    expansion limit (the behaviour before: a 30 s limit ran to 30.3 s on a generated 6-robot instance, and
    further on larger ones)."""
    if staging not in STAGINGS:
        raise ValueError(f"staging must be one of {STAGINGS}, got {staging!r}")
    config = config or PlannerConfig()
    started = time.perf_counter()
    deadline = time.monotonic() + time_limit
    blocks = block_geometry(scenario, config.car)
    ws = scenario.workspace
    obstacles = ws.placed_rectangles()
    obstacle_ids = [o.id for o in ws.rectangles]
    discs = Discs(ws.disc_array(), tuple(o.id for o in ws.discs))
    arena = ws.arena.as_array()
    holonomic = HolonomicHeuristic(ws, config.xy_resolution) if ws.obstacles else None
    specs = list(specs) if specs is not None else _specs(scenario, assignment, config)
    bounds = ws.bounds.as_array() if config.bound_reference_point else None

    def planner(spec: AgentSpec, prefix: Trajectory | None = None) -> AgentPlanner:
        made = AgentPlanner(spec, config, blocks, obstacles, arena, holonomic, prefix, obstacle_ids, discs, bounds)
        made.deadline = deadline if strict_deadline else None
        return made

    if staging == "joint":
        result = _search([planner(s) for s in specs], config, blocks, deadline, tuple(fixed))
        trajectories = list(result.paths)
        high, low, cost = result.high_level_expanded, result.low_level_expanded, result.cost
    else:
        trajectories, high, low, cost = _plan_in_stages(specs, planner, config, blocks, deadline)
    n_states = max(t.length for t in trajectories)
    padded = {t.robot: t.padded(n_states) for t in trajectories}
    return PlanResult(
        scenario,
        config,
        {r.id: list(assignment.get(r.id, [])) for r in scenario.robots},
        padded,
        time.perf_counter() - started,
        float(cost),
        high,
        low,
        staging,
    )


def _plan_in_stages(
    specs: list[AgentSpec], planner: Any, config: PlannerConfig, blocks: list[BlockGeometry], deadline: float
) -> tuple[list[Trajectory], int, int, float]:
    """The paper's staging: all robots' k-th leg together (approaches, then pushes, block by block);
    a stage starts when every robot has finished the previous one."""
    previous: list[Trajectory | None] = [None] * len(specs)
    trajectories: list[Trajectory] = []
    high = low = 0
    cost = 0.0
    t0 = 0
    for stage in range(max((len(s.legs) for s in specs), default=0)):
        stage_planners = []
        for k, spec in enumerate(specs):
            prefix = previous[k]
            legs = spec.legs[stage : stage + 1]
            start = spec.start if prefix is None else tuple(prefix.poses[-1])
            delivered = tuple(b for b, _, _ in prefix.deliveries) if prefix is not None else ()
            if prefix is not None and legs:
                prefix = _hold_for(prefix, legs[0].kind, legs[0].block)
            stage_spec = replace(spec, start=start, start_time=t0, legs=legs, delivered_before=delivered)
            stage_planners.append(planner(stage_spec, prefix))
        result = _search(stage_planners, config, blocks, deadline)
        trajectories = list(result.paths)
        previous = list(trajectories)
        high += result.high_level_expanded
        low += result.low_level_expanded
        cost = result.cost
        t0 = max(t.length - 1 for t in trajectories)
    return trajectories, high, low, cost


def _hold_for(prefix: Trajectory, kind: str, block: int) -> Trajectory:
    """A finished stage's trajectory whose final waiting is relabelled as part of the next leg."""
    phases = list(prefix.phases)
    blocks_ = list(prefix.blocks)
    k = len(phases) - 1
    while k >= 0 and phases[k] == "wait":
        phases[k] = kind
        blocks_[k] = block
        k -= 1
    return replace(prefix, phases=tuple(phases), blocks=tuple(blocks_))
