"""Footprints and collision tests: hand-made cases and a property test against shapely."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given
from hypothesis import strategies as st
from numpy.typing import NDArray
from shapely.geometry import Polygon, box

from pushr.models.car import CarParams
from pushr.models.footprint import (
    Footprint,
    bounding_circles,
    box_corners,
    boxes_gap,
    boxes_overlap,
    could_overlap,
    footprint_inside,
    footprints_gap,
    footprints_overlap,
    pairwise_overlap,
)

UNIT = Footprint.square(1.0)


def rect(x: float, y: float, yaw: float = 0.0, fp: Footprint = UNIT) -> np.ndarray:
    return fp.place(np.array([x, y, yaw]))


@pytest.mark.parametrize(
    ("other", "expected"),
    [
        ((0.5, 0.5, 0.0), True),  # overlapping by half
        ((1.0, 0.0, 0.0), False),  # edges touching exactly
        ((1.0, 1.0, 0.0), False),  # corners touching exactly
        ((0.999, 0.0, 0.0), True),  # 1 mm of penetration
        ((1.001, 0.0, 0.0), False),  # 1 mm gap
        ((3.0, -2.0, 0.3), False),  # far apart
        ((0.0, 0.0, math.pi / 4), True),  # same centre, rotated
        ((1.2, 1.2, math.pi / 4), False),  # diagonal gap; axis-aligned bounding boxes overlap
        ((1.2, 0.0, math.pi / 4), True),  # rotated corner pokes into the square
    ],
)
def test_hand_made_rectangles(other: tuple[float, float, float], expected: bool) -> None:
    a, b = rect(0.0, 0.0), rect(*other)
    assert bool(footprints_overlap(a, b)) is expected
    assert bool(footprints_overlap(b, a)) is expected


def test_car_footprint_extents() -> None:
    car = CarParams()
    corners = Footprint.car(car).corners(np.zeros(3))[0]
    assert corners.min(axis=0) == pytest.approx([-0.08, -0.125])
    assert corners.max(axis=0) == pytest.approx([0.36, 0.125])
    pushing = Footprint.car_pushing(car, block_size=0.1, lateral_offset=0.02)
    assert len(pushing.boxes) == 2
    assert pushing.boxes[1] == pytest.approx((0.36, 0.46, -0.03, 0.07))
    assert Footprint.car(car).bounding_radius == pytest.approx(math.hypot(0.36, 0.125))
    assert pushing.bounding_radius == pytest.approx(math.hypot(0.46, 0.07))


def test_block_flush_on_bumper_touches_but_does_not_overlap() -> None:
    car = CarParams()
    car_at = Footprint.car(car).place(np.array([1.0, 1.0, math.pi / 3]))
    block = Footprint.square(0.1)
    d = car.axle_to_block(0.1)
    centre = np.array([1.0 + d * math.cos(math.pi / 3), 1.0 + d * math.sin(math.pi / 3), math.pi / 3])
    assert not footprints_overlap(car_at, block.place(centre), tol=1e-9)
    pressed = centre.copy()
    pressed[:2] -= 0.005 * np.array([math.cos(math.pi / 3), math.sin(math.pi / 3)])
    assert footprints_overlap(car_at, block.place(pressed))


def test_inside_rect_cases() -> None:
    arena = [0.0, 0.0, 4.0, 6.0]
    assert footprint_inside(rect(2.0, 3.0), arena)
    assert footprint_inside(rect(0.5, 0.5), arena)  # touching the boundary counts as inside
    assert not footprint_inside(rect(0.49, 3.0), arena)
    assert not footprint_inside(rect(2.0, 3.0, math.pi / 4, Footprint.square(5.0)), arena)


def test_broadcasting_and_pairwise_match_loops() -> None:
    rng = np.random.default_rng(3)
    fp = Footprint.car_pushing(CarParams())
    poses = rng.uniform([0, 0, -math.pi], [2, 2, math.pi], size=(12, 3))
    placed = fp.place(poses)
    assert placed.shape == (12, 2, 6)
    assert fp.corners(poses).shape == (12, 2, 4, 2)
    matrix = pairwise_overlap(placed)
    assert matrix.shape == (12, 12) and not matrix.diagonal().any()
    assert np.array_equal(matrix, matrix.T)
    for i in range(12):
        for j in range(12):
            if i != j:
                assert matrix[i, j] == bool(footprints_overlap(placed[i], placed[j]))


def _polygon(placed_box: np.ndarray) -> Polygon:
    return Polygon(box_corners(placed_box))


rect_params = st.tuples(
    st.floats(-2, 2), st.floats(-2, 2), st.floats(-math.pi, math.pi), st.floats(0.05, 2.0), st.floats(0.05, 2.0)
)


@given(rect_params, rect_params)
def test_overlap_agrees_with_shapely(p: tuple[float, ...], q: tuple[float, ...]) -> None:
    a = Footprint.rectangle(p[3], p[4]).place(np.array(p[:3]))[0]
    b = Footprint.rectangle(q[3], q[4]).place(np.array(q[:3]))[0]
    pa, pb = _polygon(a), _polygon(b)
    area = pa.intersection(pb).area
    # Skip the measure-zero band of near-touching shapes where the two definitions round differently.
    assume(area > 1e-6 or pa.distance(pb) > 1e-6)
    assert bool(boxes_overlap(a, b)) is (area > 1e-6)
    assert bool(boxes_overlap(b, a)) is (area > 1e-6)


@given(rect_params, rect_params)
def test_gap_bounds_the_distance_and_signs_the_overlap(p: tuple[float, ...], q: tuple[float, ...]) -> None:
    """The separating-axis gap is a lower bound on shapely's distance (within 1e-9 m) where the boxes are apart,
    negative where they interpenetrate, and overlap at tol is a gap below -tol."""
    a = Footprint.rectangle(p[3], p[4]).place(np.array(p[:3]))[0]
    b = Footprint.rectangle(q[3], q[4]).place(np.array(q[:3]))[0]
    pa, pb = _polygon(a), _polygon(b)
    gap = float(boxes_gap(a, b))
    assert gap == pytest.approx(float(boxes_gap(b, a)), abs=1e-12)
    assert gap <= pa.distance(pb) + 1e-9
    area = pa.intersection(pb).area
    assume(area > 1e-6 or pa.distance(pb) > 1e-6)
    assert (gap < 0.0) is (area > 1e-6)
    for tol in (0.0, 0.01):
        assert bool(boxes_overlap(a, b, tol)) is (gap < -tol)


def test_gap_of_facing_boxes_is_their_distance() -> None:
    """Parallel faces: the gap is the distance between them (1 m squares 0.3 m apart, and 0.2 m deep into each
    other); a footprint's gap is its nearest box's."""
    assert float(boxes_gap(rect(0, 0)[0], rect(1.3, 0.4)[0])) == pytest.approx(0.3, abs=1e-12)
    assert float(boxes_gap(rect(0, 0)[0], rect(0.8, 0.0)[0])) == pytest.approx(-0.2, abs=1e-12)
    two = Footprint(((-0.5, 0.5, -0.5, 0.5), (2.0, 3.0, -0.5, 0.5)))
    assert float(footprints_gap(two.place(np.zeros(3)), rect(4.5, 0.0))) == pytest.approx(1.0, abs=1e-12)


@given(rect_params)
def test_inside_agrees_with_shapely(p: tuple[float, ...]) -> None:
    placed = Footprint.rectangle(p[3], p[4]).place(np.array(p[:3]))
    arena = box(-1.5, -1.0, 1.5, 1.0)
    poly = _polygon(placed[0])
    margin = shapely.distance(poly.exterior, arena.exterior)
    assume(margin > 1e-6)
    assert bool(footprint_inside(placed, [-1.5, -1.0, 1.5, 1.0])) is arena.contains(poly)


@given(rect_params, rect_params)
def test_offset_boxes_match_corner_geometry(p: tuple[float, ...], q: tuple[float, ...]) -> None:
    """A box away from the body origin (the pushed block) is placed where its corners say."""
    fp = Footprint(((p[3], p[3] + p[4], -0.2, 0.3),))
    pose = np.array(q[:3])
    placed = fp.place(pose)[0]
    corners = fp.corners(pose)[0]
    c, s = math.cos(q[2]), math.sin(q[2])
    body = np.array([[p[3], -0.2], [p[3] + p[4], -0.2], [p[3] + p[4], 0.3], [p[3], 0.3]])
    expected = np.stack([q[0] + c * body[:, 0] - s * body[:, 1], q[1] + s * body[:, 0] + c * body[:, 1]], -1)
    assert corners == pytest.approx(expected, abs=1e-12)
    assert placed[:2] == pytest.approx(expected.mean(axis=0), abs=1e-12)


def test_arena_clearance_is_the_least_corner_distance_to_an_edge() -> None:
    from pushr.models.footprint import arena_clearance

    rect = (0.0, 0.0, 4.0, 2.0)
    square = Footprint.square(0.2)
    assert arena_clearance(square.place(np.array([1.0, 1.0, 0.0])), rect) == pytest.approx(0.9)
    assert arena_clearance(square.place(np.array([3.95, 1.0, 0.0])), rect) == pytest.approx(-0.05)  # 5 cm out
    # turned 45 degrees, its corner reaches 0.1 * sqrt(2) from its centre
    turned = square.place(np.array([[1.0, 1.8, np.pi / 4], [1.0, 1.0, np.pi / 4]]))
    assert arena_clearance(turned, rect) == pytest.approx([0.2 - 0.1 * np.sqrt(2), 1.0 - 0.1 * np.sqrt(2)])
    assert (footprint_inside(turned, rect) == (arena_clearance(turned, rect) >= 0.0)).all()


PUSHING = Footprint.car_pushing(CarParams(), 0.1)  # two boxes: the car and a block on its bumper


@given(
    st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-math.pi, math.pi)),
    st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-math.pi, math.pi)),
    st.floats(-0.2, 0.01),
)
def test_the_bounding_circle_prefilter_never_drops_an_overlap(
    p: tuple[float, float, float], q: tuple[float, float, float], tol: float
) -> None:
    """Where the separating-axis test says two footprints overlap at ``tol`` (negative: a clearance), their
    bounding circles say they could: the pre-filter of the planner's conflict test changes no result."""
    a, b = PUSHING.place(np.array(p)), PUSHING.place(np.array(q))
    ca, cb = bounding_circles(a), bounding_circles(b)
    corners = box_corners(a).reshape(-1, 2)  # every corner within its circle (tolerance: round-off)
    assert (np.hypot(*(corners - ca[:2]).T) <= ca[2] + 1e-9).all()
    if footprints_overlap(a, b, tol):
        assert could_overlap(ca, cb, tol)


def test_bounding_circles_leave_out_absent_boxes_and_filter_far_pairs() -> None:
    car = Footprint.car(CarParams()).place(np.array([0.0, 0.0, 0.0]))  # (1, 6)
    with_gap = np.concatenate([car, np.full((1, 6), np.nan)])  # a block slot, empty
    assert bounding_circles(with_gap) == pytest.approx(bounding_circles(car))
    far = Footprint.car(CarParams()).place(np.array([3.0, 0.0, 0.0]))
    near = Footprint.car(CarParams()).place(np.array([0.3, 0.0, 0.0]))
    assert not could_overlap(bounding_circles(car), bounding_circles(far), -0.05)
    assert could_overlap(bounding_circles(car), bounding_circles(near), -0.05)


poses = st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-math.pi, math.pi, allow_subnormal=False)).map(
    np.array
)


@given(st.lists(poses, min_size=1, max_size=5), st.lists(poses, min_size=1, max_size=4), st.booleans())
def test_the_compiled_footprint_gap_is_the_numpy_expression_bit_for_bit(
    steps: list[NDArray[np.float64]], others: list[NDArray[np.float64]], per_step: bool
) -> None:
    """A car pushing a block (two boxes) rolled out over steps against others (a car each, one box) -- fixed, or
    each at every step, the guard's two shapes -- and a NaN box (no block on the bumper) poisoning its pairs."""
    car = CarParams()
    own = Footprint.car_pushing(car, 0.1).place(np.array(steps))  # (K, 2, 6)
    other = Footprint.car(car).place(np.array(others))  # (m, 1, 6)
    b = np.repeat(other[None], len(steps), axis=0) if per_step else other[None]  # (K or 1, m, 1, 6)
    a = own[:, None]  # (K, 1, 2, 6)
    reference = np.min(boxes_gap(a[..., :, None, :], b[..., None, :, :]), axis=(-2, -1))
    assert np.array_equal(footprints_gap(a, b), reference)
    a_nan = a.copy()
    a_nan[0, 0, 1] = np.nan
    reference = np.min(boxes_gap(a_nan[..., :, None, :], b[..., None, :, :]), axis=(-2, -1))
    assert np.array_equal(footprints_gap(a_nan, b), reference, equal_nan=True)
    assert np.isnan(reference[0]).all() and not np.isnan(reference[1:]).any()
