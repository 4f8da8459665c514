"""Generated scenarios for scaling studies: n robots and m blocks in a square workspace.

Robots start along the bottom and top edges facing inwards; blocks sit on a
0.5 m lattice in the middle band; goals lie on the left and right edges.  A
seed picks the positions; the result is validated like any scenario.
"""

from __future__ import annotations

import math

import numpy as np

from pushr.errors import ScenarioError
from pushr.pose import Pose
from pushr.scenario import Block, Robot, Scenario, validate
from pushr.workspace import Rect, Workspace


def generated_scenario(n_robots: int, n_blocks: int, size: float = 8.0, seed: int = 0, tries: int = 200) -> Scenario:
    """A valid random scenario with ``n_robots`` robots and ``n_blocks`` blocks in a ``size`` x ``size`` m workspace."""
    rng = np.random.default_rng(seed)
    lattice = np.arange(0.5, size, 0.5)
    for _ in range(tries):
        xs = rng.choice(lattice[1:-1], n_robots, replace=False)
        robots = tuple(
            Robot(
                f"car{i + 1}", Pose(float(x), 0.0 if i % 2 == 0 else size, math.pi / 2 if i % 2 == 0 else -math.pi / 2)
            )
            for i, x in enumerate(xs)
        )
        band = [(float(x), float(y)) for x in lattice[1:-1] for y in lattice if size * 0.3 <= y <= size * 0.7]
        picks = rng.choice(len(band), n_blocks, replace=False)
        goal_ys = rng.choice(lattice, n_blocks, replace=False)
        blocks = tuple(
            Block(f"block{k + 1}", band[p], (0.0 if k % 2 == 0 else size, float(goal_ys[k])))
            for k, p in enumerate(picks)
        )
        scenario = Scenario(
            name=f"gen-{n_robots}r{n_blocks}b-{size:g}m-s{seed}",
            workspace=Workspace.from_bounds(Rect(0.0, 0.0, size, size)),
            robots=robots,
            blocks=blocks,
            cell_size=0.5,
            description=f"generated: {n_robots} robots, {n_blocks} blocks, {size:g} m square, seed {seed}",
            provenance={"generator": "experiments.generated", "seed": seed},
        )
        try:
            return validate(scenario)
        except ScenarioError:
            continue
    raise ScenarioError("generator", f"no valid scenario with {n_robots} robots and {n_blocks} blocks in {tries} tries")
