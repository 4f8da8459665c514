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
from pushr.models.workspace import Obstacle, Rect, Workspace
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


# ---- warehouse-like instances --------------------------------------------------------------------------------
SHELF_DEPTH = 0.5  # m: a shelf row's depth (along y)
SHELF_PERIOD = 1.8  # m: shelf row to shelf row, so the aisles are 1.3 m clear (five car widths)
CROSS_AISLE = 3.0  # m: open columns at both ends of the rows, where the robots start and turn into the aisles


def warehouse_scenario(
    n_robots: int = 16, n_blocks: int = 16, size: float = 16.0, seed: int = 0, tries: int = 200
) -> Scenario:
    """A warehouse-like pushing instance: shelf rows (static obstacles) across a ``size`` m square with aisles
    between them, and open cross-aisles at both ends and bands along the top and bottom.

    Every block lies on a lane (an aisle's centre line or a band's) and is pushed along it, straight, to a goal on
    the same lane, left or right; on each lane the pushes cover disjoint stretches, so no push runs through
    another block, and each block's run-in (the car's approach from its pre-contact pose) is clear of every other
    block.  The robots start in the cross-aisles facing up or down, and the fixed assignment matches them to the
    blocks by distance (:func:`_nearest_assignment`).  A seed picks the stretches, directions and
    starts; the result is validated like any scenario.  Raises ScenarioError when the lanes cannot hold
    ``n_blocks`` pushes (six per lane fit in 16 m)."""
    rng = np.random.default_rng(seed)
    car = CarParams()
    rows = np.arange(CROSS_AISLE - 0.4, size - CROSS_AISLE + 0.41, SHELF_PERIOD)  # shelf row centres (y)
    obstacles = tuple(
        Obstacle(f"shelf{k + 1}", (size / 2, float(y)), (size - 2 * CROSS_AISLE, SHELF_DEPTH))
        for k, y in enumerate(rows)
    )
    lanes = [float(y) for y in (rows[:-1] + rows[1:]) / 2] + [float(rows[0]) / 2, float(rows[-1] + size) / 2]
    x_min, x_max = CROSS_AISLE + 0.3, size - CROSS_AISLE - 0.3
    for _ in range(tries):
        per_lane = np.full(len(lanes), n_blocks // len(lanes))
        per_lane[rng.choice(len(lanes), n_blocks % len(lanes), replace=False)] += 1  # as even as can be
        blocks: list[Block] = []
        for lane, count in zip(lanes, per_lane, strict=True):
            # count stretches of 0.8-2.0 m (shorter where more share the lane), 1.4 m apart at least (the next
            # car's run-in and the block's side)
            longest = min(2.0, ((x_max - x_min) - 1.4 * max(count - 1, 0)) / max(count, 1))
            if longest < 0.8:
                break
            lengths = rng.uniform(0.8, longest, count)
            slack = (x_max - x_min) - lengths.sum() - 1.4 * max(count - 1, 0)
            cuts = np.sort(rng.uniform(0.0, slack, count))
            x = x_min
            for k in range(count):
                a = x + (cuts[k] - (cuts[k - 1] if k else 0.0))
                b = a + lengths[k]
                start, goal = ((a, lane), (b, lane)) if rng.random() < 0.5 else ((b, lane), (a, lane))
                heading = 0.0 if goal[0] > start[0] else math.pi
                blocks.append(Block(f"block{len(blocks) + 1}", _r(start), _r(goal), heading, heading))
                x = b + 1.4
        if len(blocks) < n_blocks or not _corridor_clear(blocks, car):
            continue
        spots = [(x, y) for x in (0.8, 2.2, size - 2.2, size - 0.8) for y in np.arange(1.0, size - 0.5, 1.0)]
        picked = rng.choice(len(spots), n_robots, replace=False) if n_robots <= len(spots) else None
        if picked is None:
            raise ScenarioError("generator", f"{n_robots} robots do not fit the cross-aisles of a {size:g} m warehouse")
        robots = tuple(
            Robot(
                f"car{i + 1}",
                Pose(float(spots[k][0]), float(spots[k][1]), math.pi / 2 * (1 if rng.random() < 0.5 else -1)),
            )
            for i, k in enumerate(picked)
        )
        scenario = Scenario(
            assignment=_nearest_assignment(robots, blocks),
            name=f"warehouse-{n_robots}r{n_blocks}b-{size:g}m-s{seed}",
            workspace=Workspace.from_bounds(Rect(0.0, 0.0, size, size), obstacles=obstacles),
            robots=robots,
            blocks=tuple(blocks),
            cell_size=0.5,
            description=f"generated warehouse: {n_robots} robots, {n_blocks} blocks, {len(rows)} shelf rows, "
            f"seed {seed}",
            provenance={"generator": "experiments.generated.warehouse_scenario", "seed": seed},
        )
        try:
            return validate(scenario)
        except ScenarioError:
            continue
    raise ScenarioError(
        "generator", f"no valid warehouse with {n_robots} robots and {n_blocks} blocks in {tries} tries"
    )


def _nearest_assignment(robots: tuple[Robot, ...], blocks: list[Block]) -> dict[str, tuple[str, ...]]:
    """Robots matched to blocks by straight-line distance, in rounds of one block per robot (the least total
    distance each round, scipy's Hungarian method; a robot's later blocks measured from its previous block's goal).

    The instances' fixed assignment: ECBS-TA does not finish 16 robots x 16 blocks in a warehouse within 60 s
    (BENCHMARKS.md), and the planner's scale is what these instances measure."""
    from scipy.optimize import linear_sum_assignment

    where = {r.id: (r.start.x, r.start.y) for r in robots}
    out: dict[str, list[str]] = {r.id: [] for r in robots}
    left = list(blocks)
    while left:
        ids = list(where)
        cost = np.array([[math.dist(where[r], b.start) for b in left] for r in ids])
        rows, cols = linear_sum_assignment(cost)
        for i, j in zip(rows, cols, strict=True):
            out[ids[i]].append(left[j].id)
            where[ids[i]] = left[j].goal
        taken = {int(j) for j in cols}
        left = [b for k, b in enumerate(left) if k not in taken]
    return {r: tuple(b) for r, b in out.items() if b}


def _r(p: tuple[float, float]) -> tuple[float, float]:
    return (round(float(p[0]), 3), round(float(p[1]), 3))
