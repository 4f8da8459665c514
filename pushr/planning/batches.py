"""Prioritised planning in batches with joint repair, for navigation and pushing alike.

The robots in scenario order, ``batch_size`` at a time: each batch is one conflict-based search
(:func:`pushr.planning.clcbs.plan_scenario`) whose robots keep out of every robot planned before them -- its
whole occupancy (car, pushed block, delivered blocks) at every planner sample, then where it rests, for good --
and out of the robots after them, parked at their starts for good (they have not moved yet).  A batch that finds
no plan is merged with the batch before it and the two are searched again as one, and so on back to the first:
at worst every robot in one search, so the batching loses no instance the joint search solves.

The code takes pushing instances as well (a robot's occupancy then includes its pushed and delivered blocks), but
parking the robots not planned yet at their starts for good is too strict where a scenario's robots start in each
other's way: S4.a in batches of two finds no plan (car1's push passes a later robot's start).  So only navigation
plans in batches (``pushr plan INSTANCE --clcbs-config``); pushing plans jointly.

:func:`refine_last_arrivals` then brings the last arrival forward where it can (anytime, within a time budget):
a robot planned in an early batch kept out of the later robots' starts for good, and one planned late waited for
robots that have long arrived by the time it leaves; with every robot planned, the latest-arriving one is planned
again alone, keeping out of all the others' final trajectories, and its new trajectory is kept when it arrives
earlier -- then the next latest, and so on.

Collision-free by construction: pairs within a batch are CBS's; a later robot keeps out of an earlier one at
every sample of the earlier's occupancy (the samples the conflict test uses, the same footprints), and an
earlier robot out of a later one until that one moves.  Blocks of other robots are resting obstacles at their
starts for every robot already (:mod:`pushr.planning.hybrid_astar`), so a batch does not drive through a block a
later robot has not pushed yet.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from pushr.models.footprint import Footprint, inflate
from pushr.models.scenario import Scenario
from pushr.planning.clcbs import PlanningFailed, PlanResult, plan_scenario
from pushr.planning.constraints import FOREVER, Constraint, moving, static
from pushr.planning.model import BlockGeometry, PlannerConfig, block_geometry
from pushr.planning.trajectory import SAMPLES_PER_STEP, Trajectory

DEFAULT_BATCH = 10  # robots per batch (CL-CBS's default)
REFINE_WEIGHT = 1.2  # the refinement's low-level heuristic weight: the batches' 2.0 finds long paths fast, and a
# robot's long path is what makes it the last to arrive (30-agent instances: none shorter at the batches' own
# weight; 1.2 against 1.0 on the 17 solved 100 m instances: makespans over C++'s by 5 % 0 against 1, the
# runtime 15.3 s against 18.5 s in all -- 1.0's searches are slower and run out of the budget sooner)


def arrival(trajectory: Trajectory) -> int:
    """The step at which the robot comes to rest for good (its last moving step's end; 0: it never moves)."""
    poses = trajectory.poses
    moved = np.flatnonzero(np.any(np.abs(np.diff(poses, axis=0)) > 1e-12, axis=1))
    return int(moved[-1]) + 1 if len(moved) else 0


def occupancy_constraints(
    trajectory: Trajectory, config: PlannerConfig, blocks: Sequence[BlockGeometry]
) -> list[Constraint]:
    """A planned robot as constraints for the others: its occupancy (car, the block on its bumper, its delivered
    blocks; grown by ``config.clearance``) at every planner sample until it comes to rest, then where it rests,
    for good."""
    settled = SAMPLES_PER_STEP * max(arrival(trajectory), trajectory.finish)
    boxes = trajectory.occupancy(settled + 1, Footprint.car(config.car), list(blocks))  # (settled + 1, nb, 6)
    grown = [inflate(row[~np.isnan(row[:, 0])], config.clearance) for row in boxes]
    rest = static(settled, FOREVER, grown[settled])
    return [moving((q, grown[q]) for q in range(settled)), rest] if settled else [rest]


def waiting_constraints(scenario: Scenario, robots: Sequence[int], config: PlannerConfig) -> list[Constraint]:
    """The robots not planned yet, at their start poses for good."""
    car = Footprint.car(config.car)
    return [
        static(0, FOREVER, inflate(car.place(scenario.robots[i].start.as_tuple()), config.clearance)) for i in robots
    ]


def plan_in_batches(
    scenario: Scenario,
    assignment: Mapping[str, Sequence[str]],
    config: PlannerConfig,
    time_limit: float,
    batch_size: int = DEFAULT_BATCH,
) -> tuple[PlanResult, bool]:
    """Plan ``scenario`` (``assignment``: robot id -> block ids, in order) in batches with joint repair (module
    docstring): the combined result, all trajectories the same length, and whether any batches were merged.
    :class:`PlanningFailed` when even the merged search fails, or at ``time_limit`` (s)."""
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    started = time.perf_counter()
    deadline = time.monotonic() + time_limit
    blocks = block_geometry(scenario, config.car)
    n = len(scenario.robots)
    bounds = [*range(0, n, batch_size), n]  # batch b: robots bounds[b] .. bounds[b + 1] - 1
    groups: list[tuple[int, int, PlanResult]] = []  # (first robot, end, result) of the groups planned, in order
    merged = False
    end_index = 1
    high = low = 0
    while end_index < len(bounds):
        first, end = bounds[end_index - 1], bounds[end_index]
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise PlanningFailed(f"time limit reached with {first} of {n} robots planned in batches")
            fixed = [
                c
                for _, _, done in groups
                for t in done.trajectories.values()
                for c in occupancy_constraints(t, config, blocks)
            ]
            fixed += waiting_constraints(scenario, range(end, n), config)
            robots = scenario.robots[first:end]
            part = replace(scenario, robots=robots)
            mine = {r.id: list(assignment.get(r.id, ())) for r in robots}
            try:
                result = plan_scenario(part, mine, config, "joint", left, fixed=fixed)
                break
            except PlanningFailed:
                if not groups or time.monotonic() >= deadline:
                    raise
                first = groups.pop()[0]  # merge with the group before and search the two as one
                merged = True
        high += result.high_level_expanded
        low += result.low_level_expanded
        groups.append((first, end, result))
        end_index += 1
    trajectories = [t for _, _, done in groups for t in done.trajectories.values()]
    length = max(t.length for t in trajectories)
    combined = PlanResult(
        scenario,
        config,
        {r.id: list(assignment.get(r.id, ())) for r in scenario.robots},
        {t.robot: t.padded(length) for t in trajectories},
        time.perf_counter() - started,
        sum(done.cost for _, _, done in groups),
        high,
        low,
        "joint",
    )
    return combined, merged


def refine_last_arrivals(
    result: PlanResult, config: PlannerConfig, budget_s: float, deadline: float, keep_cost: bool = False
) -> PlanResult:
    """``result`` (every robot planned, each trajectory its own work) with its last arrival brought forward where
    replanning the latest-arriving robot alone, out of every other robot's trajectory, finds an earlier arrival;
    again for the new latest one, until one cannot be brought forward or ``budget_s`` s (or the monotonic
    ``deadline``) have passed.  A robot brought forward is not tried again until another one has moved (its
    search would find the same).  ``keep_cost``: an earlier arrival is taken only where it costs no more than the
    trajectory it replaces, so the sum of costs (and a joint search's bound on it) holds.  The result's
    ``refined`` counts the robots brought forward, its runtime includes this.  Collision-free as the batches are:
    the replanned robot keeps out of every other robot's whole occupancy and rests only where none of them comes
    later; the others kept out of its old trajectory, which it leaves for one that avoids theirs."""
    started = time.perf_counter()
    stop = min(deadline, time.monotonic() + budget_s)
    scenario = result.scenario
    blocks = block_geometry(scenario, config.car)
    trajectories = dict(result.trajectories)
    high, low, refined = result.high_level_expanded, result.low_level_expanded, 0
    kept: set[str] = set()  # robots that cannot come forward while the others stay as they are
    refine_config = replace(config, heuristic_weight=REFINE_WEIGHT)
    while time.monotonic() < stop:
        latest = max(trajectories.values(), key=lambda t: t.finish)
        if latest.robot in kept or latest.finish == 0:
            break
        fixed = [
            c for r, t in trajectories.items() if r != latest.robot for c in occupancy_constraints(t, config, blocks)
        ]
        robot = next(r for r in scenario.robots if r.id == latest.robot)
        alone = replace(scenario, robots=(robot,))
        try:
            again = plan_scenario(
                alone, {robot.id: list(result.assignment.get(robot.id, ()))},
                replace(refine_config, max_steps=latest.finish - 1), "joint",
                stop - time.monotonic(), fixed=fixed,
            )  # fmt: skip
        except PlanningFailed:  # out of the budget, or no plan alone: the plan stands as it is
            break
        high += again.high_level_expanded
        low += again.low_level_expanded
        candidate = again.trajectories[robot.id]
        if candidate.finish < latest.finish and (not keep_cost or candidate.cost <= latest.cost):
            trajectories[robot.id] = candidate
            refined += 1
            # Its search was against the others as they are now, so it stays as it is until one of them moves;
            # the others may now come forward where it was in their way.
            kept = {robot.id}
        else:
            kept.add(robot.id)
    if not refined:
        return replace(result, runtime_s=result.runtime_s + time.perf_counter() - started)
    length = max(t.length for t in trajectories.values())
    return replace(
        result,
        trajectories={r: t.padded(length) for r, t in trajectories.items()},
        runtime_s=result.runtime_s + time.perf_counter() - started,
        cost=float(sum(t.cost for t in trajectories.values())),
        high_level_expanded=high,
        low_level_expanded=low,
        refined=refined,
    )
