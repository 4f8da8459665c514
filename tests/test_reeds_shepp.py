"""The compiled Reeds-Shepp paths (:mod:`pushr.models.reeds_shepp`) against OMPL's, on random poses and radii.

OMPL (:mod:`pushr.models.curves`) is the independent oracle: the same shortest length (to 1e-9 m), the same
poses along the path (to 1e-9 m and rad), and cusps exactly where the motion changes direction.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pushr.models.curves import curve_length, curve_poses
from pushr.models.reeds_shepp import cusp_fractions, path_between, path_poses

TOL = 1e-9  # m and rad: rounding
SEEDS = st.integers(min_value=0, max_value=2**32 - 1)


def _poses(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
    start = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-4, 4)])
    goal = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-4, 4)])
    return start, goal, float(rng.uniform(0.2, 3.0))


@settings(max_examples=300, deadline=None)
@given(seed=SEEDS)
def test_the_shortest_length_and_the_poses_are_ompls(seed: int) -> None:
    start, goal, radius = _poses(np.random.default_rng(seed))
    path = path_between(start, goal, radius)
    assert abs(path[6] * radius - curve_length(start, goal, radius, True)) < TOL
    fractions = np.linspace(0.0, 1.0, 11)
    mine, theirs = path_poses(start, path, radius, fractions), curve_poses(start, goal, radius, True, fractions)
    assert np.abs(mine[:, :2] - theirs[:, :2]).max() < TOL
    assert np.abs((mine[:, 2] - theirs[:, 2] + math.pi) % (2 * math.pi) - math.pi).max() < TOL
    assert np.abs(mine[-1, :2] - goal[:2]).max() < 1e-7  # and the path ends at the goal


@settings(max_examples=200, deadline=None)
@given(seed=SEEDS)
def test_cusps_are_where_the_motion_changes_direction(seed: int) -> None:
    """Sampled densely, the signed speed along the heading changes sign only within one sample of a cusp, and
    at every cusp."""
    start, goal, radius = _poses(np.random.default_rng(seed))
    path = path_between(start, goal, radius)
    fractions = np.linspace(0.0, 1.0, 4001)
    poses = path_poses(start, path, radius, fractions)
    step = np.diff(poses[:, :2], axis=0)
    along = np.cos(poses[:-1, 2]) * step[:, 0] + np.sin(poses[:-1, 2]) * step[:, 1]
    moving = np.abs(along) > 1e-12
    signs = np.sign(along[moving])
    where = fractions[:-1][moving]
    changes = where[1:][signs[1:] != signs[:-1]]
    cusps = cusp_fractions(path)
    assert len(changes) == len(cusps)
    for found, cusp in zip(changes, cusps, strict=True):
        assert abs(found - cusp) <= 2.0 / 4000


def test_a_straight_reverse_is_one_backward_segment() -> None:
    start, goal = np.zeros(3), np.array([-1.5, 0.0, 0.0])
    path = path_between(start, goal, 1.0)
    assert abs(path[6] - 1.5) < TOL
    assert len(cusp_fractions(path)) == 0
    assert np.allclose(path_poses(start, path, 1.0, np.array([0.5])), [[-0.75, 0.0, 0.0]], atol=TOL)
