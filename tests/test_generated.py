"""The generated warehouse instances (experiments.generated.warehouse_scenario): shelf rows as obstacles, every
push straight along a lane over a stretch of its own, reproducible from the seed."""

from __future__ import annotations

import math
from itertools import combinations

import pytest

from experiments.generated import SHELF_DEPTH, warehouse_scenario
from pushr.util.errors import ScenarioError


@pytest.mark.parametrize(("n_blocks", "seed"), [(16, 0), (16, 7), (32, 3)])
def test_every_push_runs_straight_along_a_lane_over_a_stretch_of_its_own(n_blocks: int, seed: int) -> None:
    scenario = warehouse_scenario(16, n_blocks, seed=seed)
    assert len(scenario.robots) == 16 and len(scenario.blocks) == n_blocks
    shelves = scenario.workspace.obstacles
    assert len(shelves) == 7 and all(o.size[1] == SHELF_DEPTH for o in shelves)
    for b in scenario.blocks:
        assert b.start[1] == b.goal[1]  # on its lane
        assert b.push_heading == (0.0 if b.goal[0] > b.start[0] else pytest.approx(math.pi))
        # a lane lies between two shelf rows (or beyond the outermost), clear of both by half a row's gap
        assert min(abs(b.start[1] - o.center[1]) for o in shelves) >= 0.5 * (1.8 - SHELF_DEPTH) + SHELF_DEPTH / 2 - 1e-9
    for a, b in combinations(scenario.blocks, 2):
        if a.start[1] == b.start[1]:  # same lane: the stretches are 1.4 m apart at least (tolerance: rounding)
            lo_a, hi_a = sorted((a.start[0], a.goal[0]))
            lo_b, hi_b = sorted((b.start[0], b.goal[0]))
            assert max(lo_b - hi_a, lo_a - hi_b) >= 1.4 - 2e-3


def test_the_seed_decides_the_instance() -> None:
    assert warehouse_scenario(16, 16, seed=4) == warehouse_scenario(16, 16, seed=4)
    assert warehouse_scenario(16, 16, seed=4).blocks != warehouse_scenario(16, 16, seed=5).blocks


def test_more_robots_than_the_cross_aisles_hold_is_a_one_line_error() -> None:
    with pytest.raises(ScenarioError, match="do not fit the cross-aisles"):
        warehouse_scenario(80, 16, seed=0)


@pytest.mark.parametrize(("n_blocks", "per_robot"), [(16, 1), (32, 2)])
def test_the_fixed_assignment_gives_every_block_once_in_rounds(n_blocks: int, per_robot: int) -> None:
    scenario = warehouse_scenario(16, n_blocks, seed=1)
    assert scenario.assignment is not None
    given = [b for blocks in scenario.assignment.values() for b in blocks]
    assert sorted(given) == sorted(b.id for b in scenario.blocks)
    assert {len(blocks) for blocks in scenario.assignment.values()} == {per_robot}
