"""Shortest curvature-bounded paths for the car: Dubins (forward only) and Reeds-Shepp (with reverse).

Thin wrappers over OMPL's state spaces (exact, about 2 microseconds per length):
:func:`curve_length` for heuristics and costs, :func:`curve_poses` for poses
along a path (the planner's analytic expansion, the plan checker's
interpolation).  Poses are rear-axle (x, y, CCW yaw).
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushr.models.pose import Pose, wrap_angle

_SCRATCH = threading.local()  # per thread: OMPL states are mutable scratch, and the lab runs threads


def _space(reverse: bool, radius: float) -> tuple[Any, Any, Any, Any]:
    """This thread's OMPL state space and three reusable states for (``reverse``, ``radius``): each thread
    its own, so two threads (the lab's robot nodes, a coordinator) never write each other's states.  (The
    Python wrapper owns and frees the states; calling ``freeState`` on them double-frees and crashes.)"""
    spaces: dict[tuple[bool, float], tuple[Any, Any, Any, Any]] | None = getattr(_SCRATCH, "spaces", None)
    if spaces is None:
        spaces = _SCRATCH.spaces = {}
    key = (reverse, radius)
    found = spaces.get(key)
    if found is None:
        from ompl import base as ob  # imported lazily: OMPL is only needed where curves are

        if len(spaces) >= 64:  # a few radii are in use at a time; do not grow without bound
            spaces.clear()
        space = ob.ReedsSheppStateSpace(radius) if reverse else ob.DubinsStateSpace(radius)
        found = spaces[key] = (space, space.allocState(), space.allocState(), space.allocState())
    return found


def _set(state: Any, pose: Pose | ArrayLike) -> None:
    if isinstance(pose, Pose):
        x, y, yaw = pose.as_tuple()
    elif isinstance(pose, (np.ndarray, tuple, list)) and len(pose) == 3:
        x, y, yaw = pose[0], pose[1], pose[2]  # the hot path: no array conversion
    else:
        x, y, yaw = np.asarray(pose, dtype=float).reshape(3)
    state.setX(float(x))
    state.setY(float(y))
    state.setYaw(float(yaw))


def curve_length(start: Pose | ArrayLike, goal: Pose | ArrayLike, radius: float, reverse: bool) -> float:
    """Length (m) of the shortest Dubins (``reverse`` False) or Reeds-Shepp path with turning ``radius`` (m)."""
    space, a, b, _ = _space(bool(reverse), float(radius))
    _set(a, start)
    _set(b, goal)
    return float(space.distance(a, b))


JITTER = 1e-9  # rad: how far :func:`robust_curve` turns a pose to step off OMPL's degenerate cases


def robust_curve(
    start: ArrayLike, goal: ArrayLike, radius: float, reverse: bool
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """The shortest path's length (m), robust to OMPL's degenerate cases, and the ``(start, goal)`` it holds for.

    OMPL's Reeds-Shepp distance is wrong at some exact poses: a straight move of 0.1418 m comes out 0.342 m (a
    path family's formula sits on the boundary of its domain there and is skipped).  Turning a pose in place by
    ``JITTER`` changes the true length by at most ``radius * JITTER`` (an arc of that angle joins the two poses;
    the triangle inequality), so the least of the lengths at the exact poses and with either pose turned by
    ``+-JITTER`` (5 in all) is the length to within that wherever one of them is off the degenerate set.  (Not
    moved along x or y: OMPL is imprecise for such tiny moves, 1e-9 m along the heading comes out 1.4e-6 m, and
    a car needs about ``sqrt(radius * d)`` of path to shift sideways by ``d``.)  Returned with the poses it was
    found at, for :func:`curve_poses` along the same path.  A plan checker's path: five times
    :func:`curve_length`'s cost."""
    a = np.asarray(start, dtype=float).reshape(3)
    b = np.asarray(goal, dtype=float).reshape(3)
    best = (curve_length(a, b, radius, reverse), a, b)
    turn = np.array([0.0, 0.0, JITTER])
    margin = 10.0 * radius * JITTER  # shorter than that is a wrong exact length; within it, a tie (Dubins'
    # left and right loops back) keeps the exact poses' path
    for pair in ((a + turn, b), (a - turn, b), (a, b + turn), (a, b - turn)):
        length = curve_length(pair[0], pair[1], radius, reverse)
        if length < best[0] - margin:
            best = (length, pair[0], pair[1])
    return best


def curve_lengths(
    starts: NDArray[np.float64], goal: Pose | ArrayLike, radius: float, reverse: bool
) -> NDArray[np.float64]:
    """:func:`curve_length` from each of ``starts`` ``(n, 3)`` to one ``goal`` (m): the goal is set once and the
    loop only moves the start state (a controller's hot path: NH-TTC's cost-to-go of every candidate)."""
    space, a, b, _ = _space(bool(reverse), float(radius))
    _set(b, goal)
    distance, set_x, set_y, set_yaw = space.distance, a.setX, a.setY, a.setYaw
    out = np.empty(len(starts))
    for i, (x, y, yaw) in enumerate(np.asarray(starts, dtype=float).tolist()):
        set_x(x)
        set_y(y)
        set_yaw(yaw)
        out[i] = distance(a, b)
    return out


def curve_poses(
    start: Pose | ArrayLike, goal: Pose | ArrayLike, radius: float, reverse: bool, fractions: ArrayLike
) -> NDArray[np.float64]:
    """Poses ``(k, 3)`` at the given fractions (0 = start, 1 = goal) of the path's length."""
    space, a, b, out = _space(bool(reverse), float(radius))
    _set(a, start)
    _set(b, goal)
    result = []
    for f in np.asarray(fractions, dtype=float).ravel():
        space.interpolate(a, b, float(f), out)
        result.append((out.getX(), out.getY(), out.getYaw()))
    poses = np.array(result, dtype=float).reshape(-1, 3)
    poses[:, 2] = wrap_angle(poses[:, 2])
    return poses
