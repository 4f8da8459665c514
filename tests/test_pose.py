"""SE(2) poses: angle wrapping, composition, inverse, point transforms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pushr.models.pose import Pose, compose, inverse, wrap_angle, wrap_scalar

angles = st.floats(-50.0, 50.0, allow_nan=False)
coords = st.floats(-10.0, 10.0, allow_nan=False)
poses = st.builds(Pose, coords, coords, angles)


@pytest.mark.parametrize(
    ("angle", "expected"),
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi, math.pi),
        (-3 * math.pi, math.pi),
        (1.5 * math.pi, -0.5 * math.pi),
        (-1.5 * math.pi, 0.5 * math.pi),
        (2 * math.pi, 0.0),
    ],
)
def test_wrap_closed_form(angle: float, expected: float) -> None:
    assert wrap_scalar(angle) == pytest.approx(expected, abs=1e-12)
    assert float(wrap_angle(angle)) == pytest.approx(expected, abs=1e-12)


@given(angles)
def test_wrap_range_and_equivalence(angle: float) -> None:
    for wrapped in (wrap_scalar(angle), float(wrap_angle(angle))):
        assert -math.pi < wrapped <= math.pi
        turns = (angle - wrapped) / (2 * math.pi)
        assert turns == pytest.approx(round(turns), abs=1e-9)


def test_wrap_keeps_in_range_values_exactly() -> None:
    values = np.array([-1.5708, 3.1415, 0.1, -3.14159, math.pi])
    assert np.array_equal(wrap_angle(values), values)
    assert all(wrap_scalar(v) == v for v in values)


def test_pose_wraps_yaw() -> None:
    assert Pose(0, 0, 3 * math.pi / 2).yaw == pytest.approx(-math.pi / 2)
    assert Pose(0, 0, -math.pi).yaw == math.pi


def test_forward_and_compose_closed_form() -> None:
    p = Pose(1.0, 2.0, math.pi / 2)
    assert p.forward(0.41).as_tuple() == pytest.approx((1.0, 2.41, math.pi / 2))
    assert p.forward(-0.5).as_tuple() == pytest.approx((1.0, 1.5, math.pi / 2))
    q = p.compose(Pose(1.0, 0.0, math.pi / 2))  # one metre ahead, turned left again
    assert q.as_tuple() == pytest.approx((1.0, 3.0, math.pi))


@given(poses, poses)
def test_compose_inverse_relative(a: Pose, b: Pose) -> None:
    ident = a.compose(a.inverse())
    assert ident.as_tuple() == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    rel = a.inverse().compose(b)  # b in a's frame
    back = a.compose(rel)
    assert back.x == pytest.approx(b.x, abs=1e-9) and back.y == pytest.approx(b.y, abs=1e-9)
    assert abs(wrap_scalar(back.yaw - b.yaw)) < 1e-9
    # the array helpers agree with the scalar methods
    c = compose(a.as_array(), b.as_array())
    assert c[:2] == pytest.approx(a.compose(b).as_array()[:2], abs=1e-9)
    assert abs(wrap_scalar(float(c[2]) - a.compose(b).yaw)) < 1e-9
    inv = inverse(a.as_array())
    assert inv[:2] == pytest.approx(a.inverse().as_array()[:2], abs=1e-9)
