"""Generated scenarios for scaling studies: n robots and m blocks in a square workspace.

Robots start along the bottom and top edges facing inwards; blocks sit in the
middle band; goals lie on the left and right edges.  A seed picks the
positions.  Instances are made *pushable* the way the planner models them:
blocks at least ``block_spacing`` apart, each block's run-in corridor (the car
from its pre-contact pose to contact) clear of every other block, goals at
least ``goal_spacing`` apart along the edges.  The result is validated like
any scenario.
"""

from __future__ import annotations

import math

import numpy as np

from pushr.models.car import CarParams
from pushr.models.footprint import Footprint, footprints_overlap
from pushr.models.pose import Pose
from pushr.models.scenario import RUN_IN, Block, Robot, Scenario, validate
from pushr.models.workspace import Rect, Workspace
from pushr.util.errors import ScenarioError


def _corridor_clear(blocks: list[Block], car: CarParams) -> bool:
    """Whether every block can be reached: the car from pre-contact to contact overlaps no other block."""
    footprint = Footprint.car(car)
    for b in blocks:
        task = b.task
        contact = task.contact_pose(car.axle_to_block(b.size))
        poses = np.array([contact.forward(-RUN_IN * f).as_tuple() for f in (0.0, 0.25, 0.5, 0.75, 1.0)])
        cars = footprint.place(poses)
        for other in blocks:
            if other is b:
                continue
            square = Footprint.square(other.size).place(np.array([*other.start, other.task.push_heading]))
            if footprints_overlap(cars, square).any():
                return False
    return True


def generated_scenario(
    n_robots: int,
    n_blocks: int,
    size: float = 8.0,
    seed: int = 0,
    tries: int = 500,
    block_spacing: float = 1.2,
    goal_spacing: float = 1.0,
) -> Scenario:
    """A valid, pushable random scenario with ``n_robots`` robots and ``n_blocks`` blocks in a ``size`` m square."""
    rng = np.random.default_rng(seed)
    car = CarParams()
    lattice = np.arange(0.5, size, 0.5)
    for _ in range(tries):
        xs = rng.choice(lattice[1:-1], n_robots, replace=False)
        # even-numbered robots on the bottom edge facing up, odd ones on the top edge facing down
        robots = tuple(
            Robot(f"car{i + 1}", Pose(float(x), size * (i % 2), math.pi / 2 * (1 - 2 * (i % 2))))
            for i, x in enumerate(xs)
        )
        starts: list[tuple[float, float]] = []
        for _ in range(50 * n_blocks):
            if len(starts) == n_blocks:
                break
            p = (float(rng.uniform(1.5, size - 1.5)), float(rng.uniform(0.3 * size, 0.7 * size)))
            if all(math.dist(p, q) >= block_spacing for q in starts):
                starts.append(p)
        goals: list[tuple[float, float]] = []
        for k in range(n_blocks):
            side = 0.0 if k % 2 == 0 else size
            for _ in range(100):
                g = (side, float(rng.choice(lattice)))
                if all(math.dist(g, h) >= goal_spacing for h in goals):
                    goals.append(g)
                    break
        if len(starts) < n_blocks or len(goals) < n_blocks:
            continue
        blocks = [
            Block(f"block{k + 1}", (round(starts[k][0], 3), round(starts[k][1], 3)), goals[k]) for k in range(n_blocks)
        ]
        if not _corridor_clear(blocks, car):
            continue
        scenario = Scenario(
            name=f"gen-{n_robots}r{n_blocks}b-{size:g}m-s{seed}",
            workspace=Workspace.from_bounds(Rect(0.0, 0.0, size, size)),
            robots=robots,
            blocks=tuple(blocks),
            cell_size=0.5,
            description=f"generated: {n_robots} robots, {n_blocks} blocks, {size:g} m square, seed {seed}",
            provenance={"generator": "experiments.generated", "seed": seed},
        )
        try:
            return validate(scenario)
        except ScenarioError:
            continue
    raise ScenarioError("generator", f"no valid scenario with {n_robots} robots and {n_blocks} blocks in {tries} tries")
