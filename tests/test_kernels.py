"""The compiled (numba) hot loops against independent numpy oracles, on random inputs.

Each kernel replaced a vectorized numpy computation for speed; the oracles below are those computations
(written out here, or the library's numpy reference functions) and the kernels must agree with them to
rounding on every random instance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from experiments.studies.synthetic import plan_from_arcs
from pushr.control import nhttc_kernel as nk
from pushr.control.nhttc import arc_poses, time_to_collision
from pushr.control.projection_kernel import project_points
from pushr.control.reference import Reference
from pushr.control.sampling_kernel import sequence_costs
from pushr.models.car import CarParams
from pushr.models.footprint import (
    Footprint,
    boxes_overlap,
    footprint_inside,
    footprints_hit_discs,
    footprints_overlap,
    overlap_matrix,
)
from pushr.planning.collision_kernel import static_free

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)
TOL = 1e-9  # m, s: agreement to rounding


@settings(max_examples=60, deadline=None)
@given(seed=SEEDS)
def test_nhttc_kernel_matches_the_numpy_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    wheelbase, v_max, steer_max = 0.29, 0.4, 0.34
    times = np.linspace(0.0, 1.5, 16)
    arc_times = np.concatenate([[0.3], times])
    n, k, n_obstacles = int(rng.integers(1, 12)), int(rng.integers(1, 3)), int(rng.integers(0, 5))
    pose = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-math.pi, math.pi)])
    u = np.column_stack([rng.uniform(-v_max, v_max, n), rng.uniform(-steer_max, steer_max, n)])
    u[0] = (0.0, 0.0)  # standing still: numpy's sinc at 0
    offsets = np.sort(rng.uniform(-0.05, 0.3, k))
    discs = rng.integers(1, 3, n_obstacles)  # discs per obstacle, consecutive
    starts = np.cumsum([0, *discs[:-1]]).astype(np.intp) if n_obstacles else np.zeros(0, dtype=np.intp)
    d = int(discs.sum()) if n_obstacles else 0
    centres = rng.uniform(-1.0, 1.0, (d, 1, 2)) + rng.uniform(-0.5, 0.5, (d, 1, 2)) * times[None, :, None]
    radius = rng.uniform(0.2, 0.6, d)
    weights = dict(effort=0.005, smooth=0.01, speed=0.05, ttc=0.3, floor=0.05)
    prev, goal_yaw, heading_weight = rng.uniform(-0.3, 0.3, 2), rng.uniform(-3, 3), rng.uniform(0, 0.1)

    scalars = np.zeros(nk.N_SCALARS)
    for index, value in {
        nk.WHEELBASE: wheelbase,
        nk.GOAL_YAW: goal_yaw,
        nk.HEADING_WEIGHT: heading_weight,
        nk.PREV_V: prev[0],
        nk.PREV_STEER: prev[1],
        nk.V_MAX: v_max,
        nk.STEER_MAX: steer_max,
        nk.EFFORT_WEIGHT: weights["effort"],
        nk.SMOOTHNESS_WEIGHT: weights["smooth"],
        nk.SPEED_WEIGHT: weights["speed"],
        nk.TTC_WEIGHT: weights["ttc"],
        nk.TAU_FLOOR: weights["floor"],
        nk.MAX_TTC: 1.5,
    }.items():
        scalars[index] = value
    out = np.empty((7, n))
    nk.evaluate_candidates(pose, u, scalars, arc_times, offsets, np.ascontiguousarray(centres), radius, starts, out)

    # The oracle: numpy arcs, TTC per disc pair, the cost formulas of NHTTCController.
    v, steer = u[:, 0], u[:, 1]
    kappa = np.tan(steer) / wheelbase
    xs, ys, yaws = arc_poses(pose, v[:, None], kappa[:, None], arc_times[None, :])
    np.testing.assert_allclose(out[:3], [xs[:, 0], ys[:, 0], yaws[:, 0]], rtol=0, atol=TOL)
    error = yaws[:, 0] - goal_yaw
    heading = heading_weight * np.abs(np.arctan2(np.sin(error), np.cos(error)))
    effort = (
        weights["effort"] * (steer / steer_max) ** 2
        + weights["smooth"] * (((v - prev[0]) / v_max) ** 2 + ((steer - prev[1]) / steer_max) ** 2)
        + weights["speed"] * (1.0 - np.abs(v) / v_max)
    )
    np.testing.assert_allclose(out[3], heading, rtol=0, atol=TOL)
    np.testing.assert_allclose(out[4], effort, rtol=0, atol=TOL)
    if d == 0:
        assert (out[5] == 0.0).all() and np.isinf(out[6]).all()
        return
    own_x = xs[:, None, 1:] + offsets[None, :, None] * np.cos(yaws[:, None, 1:])
    own_y = ys[:, None, 1:] + offsets[None, :, None] * np.sin(yaws[:, None, 1:])
    tau = np.minimum.reduceat(time_to_collision(own_x, own_y, centres, radius, times), starts, axis=1)
    ttc = weights["ttc"] * np.maximum(1.0 / np.maximum(tau, weights["floor"]) - 1.0 / 1.5, 0.0).sum(axis=1)
    np.testing.assert_allclose(out[5], ttc, rtol=1e-12, atol=TOL)
    finite = np.isfinite(tau.min(axis=1))
    assert (np.isfinite(out[6]) == finite).all()
    np.testing.assert_allclose(out[6][finite], tau.min(axis=1)[finite], rtol=0, atol=TOL)


def _project_oracle(
    points: NDArray[np.float64], path: NDArray[np.float64], s_path: NDArray[np.float64], lo: int, hi: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Brute force: the nearest point of every segment of ``path[lo:hi]`` (an independent oracle)."""
    a, b = path[lo : hi - 1], path[lo + 1 : hi]
    ab = b - a
    f = np.clip(((points[:, None, :] - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-18), 0.0, 1.0)
    nearest = a + f[..., None] * ab
    dist = np.linalg.norm(points[:, None, :] - nearest, axis=-1)
    j = np.argmin(dist, axis=1)
    rows = np.arange(len(points))
    s = s_path[lo + j] + f[rows, j] * (s_path[lo + j + 1] - s_path[lo + j])
    return s, dist[rows, j]


@settings(max_examples=60, deadline=None)
@given(seed=SEEDS)
def test_projection_kernel_finds_the_nearest_point_of_a_smooth_path(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # A smooth curve of 1 cm steps with slowly varying curvature (turn rate <= 0.008 rad/cm: radius > 1.25 m and
    # at most 3.2 rad of turning over 4 m, so the curve never comes back near itself): the nearest segment is
    # one of the two around the nearest vertex for points within 0.3 m.  (A faster-turning curve spirals back
    # on itself, and a vertex of another loop can then be nearer than the ends of the nearest segment.)
    steps = 400
    yaw = np.cumsum(rng.uniform(-0.006, 0.006) + 0.002 * np.sin(np.arange(steps) / rng.uniform(20, 60)))
    path = np.vstack([[0.0, 0.0], np.cumsum(0.01 * np.column_stack([np.cos(yaw), np.sin(yaw)]), axis=0)])
    s_path = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    lo, hi = int(rng.integers(0, 100)), int(rng.integers(200, len(path) + 1))
    points = path[rng.integers(lo + 20, hi - 20, 50)] + rng.uniform(-0.2, 0.2, (50, 2))
    seg = np.diff(path, axis=0)
    len2 = (seg**2).sum(1)
    inv = np.where(len2 > 1e-18, 1.0 / np.maximum(len2, 1e-18), 0.0)
    s, dist = np.empty(50), np.empty(50)
    project_points(points, path, s_path, (path**2).sum(1), seg, inv, lo, hi, s, dist)
    s_ref, d_ref = _project_oracle(points, path, s_path, lo, hi)
    np.testing.assert_allclose(dist, d_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(s, s_ref, rtol=0, atol=1e-6)


def test_projection_kernel_ends_and_degenerate_segments() -> None:
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0]])  # a repeated vertex: a zero-length segment
    s_path = np.array([0.0, 1.0, 1.0, 2.0])
    seg = np.diff(path, axis=0)
    len2 = (seg**2).sum(1)
    inv = np.where(len2 > 1e-18, 1.0 / np.maximum(len2, 1e-18), 0.0)
    points = np.array([[-1.0, 0.5], [0.5, -0.25], [1.0, 1.0], [3.0, 0.0]])
    s, d = np.empty(4), np.empty(4)
    project_points(points, path, s_path, (path**2).sum(1), seg, inv, 0, 4, s, d)
    np.testing.assert_allclose(s, [0.0, 0.5, 1.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(d, [math.hypot(1.0, 0.5), 0.25, 1.0, 1.0], atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(seed=SEEDS)
def test_overlap_matrix_matches_boxes_overlap(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    poses = np.column_stack([rng.uniform(0, 1.5, n), rng.uniform(0, 1.5, n), rng.uniform(-math.pi, math.pi, n)])
    shapes = np.concatenate(
        [Footprint.car(CarParams()).place(poses[: n // 2])[:, 0], Footprint.square(0.1).place(poses[n // 2 :])[:, 0]]
    )
    tol = float(rng.choice([0.0, 1e-3]))
    expected = boxes_overlap(shapes[:, None], shapes[None, :], tol)
    np.fill_diagonal(expected, False)
    assert (overlap_matrix(shapes, tol) == expected).all()


@settings(max_examples=30, deadline=None)
@given(seed=SEEDS)
def test_sequence_costs_match_the_numpy_formulas(seed: int) -> None:
    rng = np.random.default_rng(seed)
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(1.0, 0.0, "approach"), (1.5, 0.5, "approach")])
    ref = Reference(plan)
    n, steps, others = int(rng.integers(1, 20)), 12, int(rng.integers(0, 4))
    pose = np.array([rng.uniform(0.0, 1.0), rng.uniform(-0.2, 0.2), rng.uniform(-0.3, 0.3)])
    body = np.cumsum(rng.uniform(0.0, 0.05, (n, steps, 2)) * (1.0, 0.2), axis=1)
    s_hint = float(rng.uniform(0.0, 1.0))
    lo, hi = ref.projection_window(s_hint, 0.5, 2.0)
    s_ref = rng.uniform(0.0, 2.0, steps)
    fx, fy = rng.uniform(0.0, 2.0, (steps, others)), rng.uniform(-0.5, 0.5, (steps, others))
    weights = np.array([1.0, 2.0, 15.0, 0.4])
    out = np.empty((4, n))
    sequence_costs(pose, body, *ref.projection_arrays(), lo, hi, s_ref, fx, fy, weights, out)

    c, s = math.cos(pose[2]), math.sin(pose[2])
    xy = np.stack(
        [pose[0] + c * body[..., 0] - s * body[..., 1], pose[1] + s * body[..., 0] + c * body[..., 1]], axis=-1
    )
    along, cross = ref.project(xy, s_hint, back=0.5, ahead=2.0)
    j_cte = cross.sum(axis=1)
    j_time = np.abs(along - s_ref).sum(axis=1)
    gaps = np.hypot(xy[:, :, 0, None] - fx, xy[:, :, 1, None] - fy)
    j_col = np.maximum(0.4 - gaps, 0.0).sum(axis=(1, 2))
    np.testing.assert_allclose(out[1], j_cte, rtol=1e-12, atol=TOL)
    np.testing.assert_allclose(out[2], j_time, rtol=1e-12, atol=TOL)
    np.testing.assert_allclose(out[3], j_col, rtol=1e-12, atol=TOL)
    np.testing.assert_allclose(out[0], j_cte + 2.0 * j_time + 15.0 * j_col, rtol=1e-12, atol=TOL)


@pytest.mark.parametrize(("a_col", "expected"), [(0.0, 0.0), (15.0, 12 * 0.4)])
def test_sequence_costs_collision_term_only_with_its_weight(a_col: float, expected: float) -> None:
    # A rollout standing still on a neighbour standing still: the gap is 0 at all 12 steps.
    ref = Reference(plan_from_arcs((0.0, 0.0, 0.0), [(2.0, 0.0, "approach")]))
    lo, hi = ref.projection_window(0.0, 0.5, 2.0)
    out = np.empty((4, 1))
    neighbour = np.zeros((12, 1))
    weights = np.array([1.0, 1.0, a_col, 0.4])
    sequence_costs(
        np.zeros(3),
        np.zeros((1, 12, 2)),
        *ref.projection_arrays(),
        lo,
        hi,
        np.zeros(12),
        neighbour,
        neighbour,
        weights,
        out,
    )
    assert out[3, 0] == pytest.approx(expected, abs=1e-12)
    assert out[1, 0] == pytest.approx(0.0, abs=1e-12) and out[2, 0] == pytest.approx(0.0, abs=1e-12)


@settings(max_examples=80, deadline=None)
@given(seed=SEEDS)
def test_static_free_matches_the_numpy_footprint_tests(seed: int) -> None:
    """The planner's compiled static check against :mod:`pushr.models.footprint`'s numpy tests: inside the arena
    (corners up to 1e-9 m out allowed), clear of every obstacle box and disc, the rear axle inside the bounds."""
    rng = np.random.default_rng(seed)
    car = CarParams()
    footprint = Footprint.car(car) if rng.random() < 0.5 else Footprint.car_pushing(car, 0.1)
    n = int(rng.integers(1, 60))
    poses = np.column_stack([rng.uniform(-0.3, 2.3, n), rng.uniform(-0.3, 2.3, n), rng.uniform(-4.0, 4.0, n)])
    boxes = footprint.place(poses)
    arena = np.array([0.0, 0.0, 2.0, 2.0])
    obstacles = Footprint.rectangle(0.4, 0.2).place(rng.uniform(0.0, 2.0, (int(rng.integers(0, 6)), 3)))[:, 0]
    discs = np.zeros((0, 3))
    if rng.random() < 0.7:
        m = int(rng.integers(1, 5))
        discs = np.column_stack([rng.uniform(0, 2, (m, 2)), rng.uniform(0.05, 0.3, m)])
    bounds = np.array([0.2, 0.2, 1.8, 1.8]) if rng.random() < 0.5 else np.zeros(0)
    at_origin = footprint.place(np.zeros(3))  # the reach is about the car box's centre, as the planner's
    offset = np.abs(at_origin[:, :2] - at_origin[0, :2])
    reach = float(np.hypot(offset[:, 0] + at_origin[:, 4], offset[:, 1] + at_origin[:, 5]).max())
    got = np.empty(n, dtype=bool)
    radii = np.hypot(obstacles[:, 4], obstacles[:, 5])
    static_free(boxes, poses, reach, arena, obstacles, radii, discs.reshape(-1, 3), bounds, got)
    want = footprint_inside(boxes, arena)
    if len(obstacles):
        want &= ~footprints_overlap(boxes[:, None], obstacles[None, :, None, :]).any(axis=1)
    if len(discs):
        want &= ~footprints_hits_discs_any(boxes, discs)
    if len(bounds):
        want &= (poses[:, 0] >= 0.2) & (poses[:, 0] <= 1.8) & (poses[:, 1] >= 0.2) & (poses[:, 1] <= 1.8)
    assert (got == want).all()


def footprints_hits_discs_any(boxes: NDArray[np.float64], discs: NDArray[np.float64]) -> NDArray[np.bool_]:
    return np.asarray(footprints_hit_discs(boxes, discs).any(axis=-1))
