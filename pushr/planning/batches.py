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
