"""A robot's plan as a reference for tracking: the path densified, time <-> along-track position, phases.

The planned states are ``v_max * dt`` apart (0.2 m); each step is re-sampled
along the car's shortest feasible path between its two states (the path the
plan checker verifies; a single arc for the planner's primitives) at
``samples_per_step`` points, giving a dense polyline with, per point, its
along-track travel distance ``s`` (m, increasing also while reversing), its
heading, its direction of travel (+1 forward, -1 reverse) and its phase.

The plan's timing maps time to ``s`` linearly within each step (constant speed
per step), so ``pose_at(t)`` and ``s_at(t)`` give where the robot should be.
:meth:`Reference.project` maps measured or predicted positions onto the path
(cross-track error and along-track position), searching a window around an
``s`` hint so a path that crosses itself is not confused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushr.control.path_kernel import interpolate_poses
from pushr.control.projection_kernel import project_points
from pushr.models.curves import curve_poses
from pushr.models.pose import Pose, wrap_angle
from pushr.models.scenario import RUN_IN
from pushr.planning.plan import RobotPlan

_F = NDArray[np.float64]
_ProjectionArrays = tuple[_F, _F, _F, _F, _F]

EXTEND = 2.0  # m: straight extensions of the path beyond its ends, for projection
EXTEND_POINTS = 10  # points per extension
LIMIT_LOOKAHEAD = 0.1  # m: see Reference.steer_limit
CUSP_TOL = 0.05  # m: a projection hint this close before a cusp counts as having reached it ...
CUSP_TOL_FRACTION = 0.2  # ... or this fraction of its stretch, if less: short manoeuvres are driven to their end
SHORT_STRETCH_M = 0.05  # m: a stretch shorter than this is not driven at all (counts as reached from its start):
# its cusp is within the trackers' error, and driving a few centimetres back towards a robot standing behind is
# what the sampling MPC's collision term refuses (two cars back to back in an aisle stood for good; docs/mpc.md)


@dataclass(frozen=True)
class Goal:
    """A pose the robot must reach, for goal-seeking controllers (NH-TTC): phase, pose, block id."""

    phase: str
    pose: tuple[float, float, float]
    block: str | None


@dataclass(frozen=True)
class PushSegment:
    """One push of a plan: plan steps ``start .. end - 1`` push ``block``; the backoff right after it (if any)
    runs to ``backoff_end`` (``== end`` without one).  Indices into ``RobotPlan.phases`` (and states)."""

    start: int
    end: int
    backoff_end: int
    block: str | None


def push_runs(plan: RobotPlan) -> list[PushSegment]:
    """The plan's pushes in order: maximal runs of ``push`` steps on one block, with the backoff after each."""
    phases, blocks = plan.phases, plan.blocks
    out: list[PushSegment] = []
    k = 0
    while k < len(phases):
        if phases[k] != "push":
            k += 1
            continue
        end = k
        while end < len(phases) and phases[end] == "push" and blocks[end] == blocks[k]:
            end += 1
        stop = end
        while stop < len(phases) and phases[stop] == "backoff":
            stop += 1
        out.append(PushSegment(k, end, stop, blocks[k]))
        k = end
    return out


class Reference:
    """The tracking reference built from one robot's plan."""

    def __init__(self, plan: RobotPlan, samples_per_step: int = 4) -> None:
        self.plan = plan
        poses, phases = plan.poses, plan.phases
        pts, s_vals, heads, dirs, ph = [poses[:1, :2]], [0.0], [poses[0, 2]], [1], [phases[0]]
        state_s = [0.0]
        s = 0.0
        for k in range(len(poses) - 1):
            a, b = poses[k], poses[k + 1]
            lim = plan.limits.get(phases[k])
            moved = math.hypot(b[0] - a[0], b[1] - a[1]) > 1e-9 or abs(wrap_angle(b[2] - a[2])) > 1e-9
            if moved and lim is not None:
                radius = plan.car.wheelbase / math.tan(lim.steer_limit)
                sub = curve_poses(a, b, radius, lim.reverse, np.arange(1, samples_per_step + 1) / samples_per_step)
                prev = np.vstack([a[None], sub[:-1]])
                seg = np.hypot(*(sub[:, :2] - prev[:, :2]).T)
                forward = np.cos(prev[:, 2]) * (sub[:, 0] - prev[:, 0]) + np.sin(prev[:, 2]) * (sub[:, 1] - prev[:, 1])
                for j in range(samples_per_step):
                    s += float(seg[j])
                    pts.append(sub[j : j + 1, :2])
                    s_vals.append(s)
                    heads.append(float(sub[j, 2]))
                    dirs.append(-1 if forward[j] < -1e-12 else 1)
                    ph.append(phases[k])
            state_s.append(s)
        if len(dirs) > 1:
            # The start point drives the way the path leaves it: a car that overshoots the start of a path that
            # begins in reverse (moving forward when a repaired plan takes over) projects before s = 0, and a
            # forward direction there would leave it only forward rollouts, all worse than standing still.
            dirs[0] = dirs[1]
        self.points = np.vstack(pts)  # (M, 2)
        self.s = np.array(s_vals)  # (M,)
        self.headings = np.array(heads)
        self.directions = np.array(dirs)
        self.point_phases = tuple(ph)
        self.state_s = np.array(state_s)  # along-track position of every plan state
        self.length = s
        # Cusps: the dense points where the direction of travel flips (the reversing manoeuvres of an approach).
        flips = np.flatnonzero(self.directions[1:-1] != self.directions[2:]) + 1
        self.cusp_index = flips  # indices into ``points``
        self.cusp_s = self.s[flips]
        self._ext: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._proj: _ProjectionArrays | None = None
        self._point_limits: tuple[_F, NDArray[np.bool_]] | None = None

    # ---- time ------------------------------------------------------------------------------
    def s_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """Where the plan's timing puts the robot along its path at time(s) ``t`` (m)."""
        return np.interp(np.asarray(t, dtype=float), self.plan.times, self.state_s)

    def step_index(self, t: float) -> int:
        return int(min(max(math.floor(t / self.plan.dt + 1e-9), 0), len(self.plan.phases) - 1))

    def phase_at_time(self, t: float) -> str:
        return self.plan.phases[self.step_index(t)]

    # ---- along-track position ------------------------------------------------------------------
    def _index(self, s: ArrayLike) -> NDArray[np.int64]:
        return np.clip(np.searchsorted(self.s, np.asarray(s, dtype=float), side="right") - 1, 0, len(self.s) - 1)

    def pose_at_s(self, s: ArrayLike) -> NDArray[np.float64]:
        """Poses ``(..., 3)`` on the path at along-track positions ``s`` (linear between dense points)."""
        query = np.asarray(s, dtype=float)
        out = np.empty((query.size, 3))
        interpolate_poses(np.ascontiguousarray(query.ravel()), self.s, self.points, self.headings, self.length, out)
        return out.reshape(*query.shape, 3)

    def pose_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """The planned pose(s) at time(s) ``t``; the exact plan state at state times."""
        t_arr = np.asarray(t, dtype=float)
        return self.pose_at_s(self.s_at(t_arr))

    def direction_at_s(self, s: float) -> int:
        """+1 when the path is driven forward around ``s``, -1 in reverse (the segment ending after ``s``)."""
        i = int(np.searchsorted(self.s, s, side="right"))
        return int(self.directions[min(i, len(self.directions) - 1)])

    def phase_at_s(self, s: float) -> str:
        i = int(np.searchsorted(self.s, s, side="right"))
        return self.point_phases[min(i, len(self.point_phases) - 1)]

    def steer_limit(self, t: float, s: float | None = None) -> float:
        """The steering limit now: that of the phase where the robot is, the along-track position ``s`` (and
        ``LIMIT_LOOKAHEAD`` ahead of it, so the pushing limit holds from just before contact); without ``s``, that
        of the phase at time ``t``.  Where the robot is decides, not the clock: a robot that is late and has not
        reached its block yet keeps the approach's authority to line up with it."""
        names = [self.phase_at_time(t)] if s is None else [self.phase_at_s(s), self.phase_at_s(s + LIMIT_LOOKAHEAD)]
        limits = [self.plan.limits[n].steer_limit for n in names if n in self.plan.limits]
        return min(limits) if limits else self.plan.car.steer_max

    def point_limits(self) -> tuple[_F, NDArray[np.bool_]]:
        """Per dense point (``phase_at_s``'s): its phase's steering limit (rad; ``steer_max`` for a phase without
        limits) and whether it may reverse (True without limits); for compiled callers, built once."""
        if self._point_limits is None:
            lims = [self.plan.limits.get(p) for p in self.point_phases]
            steer = np.array([self.plan.car.steer_max if lim is None else lim.steer_limit for lim in lims])
            reverse = np.array([True if lim is None else lim.reverse for lim in lims], dtype=np.bool_)
            self._point_limits = (steer, reverse)
        return self._point_limits

    def pushing(self, t: float, s: float | None = None) -> bool:
        """Whether the block is (or should be) on the bumper: the phase at time ``t`` or at ``s`` is push."""
        return self.phase_at_time(t) == "push" or (s is not None and self.phase_at_s(s) == "push")

    # ---- projection --------------------------------------------------------------------------------
    def _extended(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The dense path with straight extensions (``EXTEND`` m) before its start and after its end.

        For projection only: a robot that overshoots the end (or starts behind the start) then has an
        along-track error beyond the path, not a growing cross-track error to the end point.
        """
        if self._ext is None:

            def outward(i: int, sign: int) -> NDArray[np.float64]:
                yaw = self.headings[i] + (math.pi if self.directions[i] * sign < 0 else 0.0)
                return np.array([math.cos(yaw), math.sin(yaw)])

            n = EXTEND_POINTS
            steps = EXTEND * np.arange(1, n + 1) / n
            after = self.points[-1] + steps[:, None] * outward(len(self.points) - 1, 1)
            before = self.points[0] - steps[::-1, None] * outward(min(1, len(self.points) - 1), 1)
            pts = np.vstack([before, self.points, after])
            s = np.concatenate([-steps[::-1], self.s, self.length + steps])
            self._ext = (pts, s)
        return self._ext

    def project(
        self, xy: ArrayLike, s_hint: float, back: float = 1.0, ahead: float = 2.0
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Along-track position and unsigned cross-track error (m) of points ``(..., 2)``.

        Only the part of the path with ``s`` in [s_hint - back, s_hint + ahead] is considered (so a path
        that crosses itself is not confused), and only the cusp-free stretch ``s_hint`` is on: a reversing
        manoeuvre retraces its own path, so points near a cusp would otherwise project onto the stretch after
        it (the robot would seem far ahead, or behind) and a tracker would stall there.  A hint within
        ``CUSP_TOL`` before a cusp (or on it; within a fifth of a short stretch, anywhere on a stretch shorter than
        ``SHORT_STRETCH_M``) counts as past it: the robot has arrived there, and from then on
        the stretch after the cusp is the reference.  The nearest dense point of the window is found, then the
        point is projected onto the segments before and after it and the nearer projection wins
        (:func:`pushr.control.projection_kernel.project_points`, compiled: this runs for every rollout point
        of the sampling MPC).
        """
        pts, s_all, pts_sq, seg, inv_len2 = self._projection_arrays()
        p = np.asarray(xy, dtype=float)
        flat = p.reshape(-1, 2)
        lo, hi = self.projection_window(s_hint, back, ahead)
        best_s = np.empty(len(flat))
        best_d = np.empty(len(flat))
        project_points(np.ascontiguousarray(flat), pts, s_all, pts_sq, seg, inv_len2, lo, hi, best_s, best_d)
        shape = p.shape[:-1]
        return best_s.reshape(shape), best_d.reshape(shape)

    def projection_window(self, s_hint: float, back: float, ahead: float) -> tuple[int, int]:
        """The index range ``[lo, hi)`` of :meth:`projection_arrays`' points that :meth:`project` searches."""
        s_all = self._projection_arrays()[1]
        lo = max(0, int(np.searchsorted(s_all, s_hint - back)) - 1)
        hi = min(len(s_all), int(np.searchsorted(s_all, s_hint + ahead)) + 2)
        if len(self.cusp_s):
            c = self.stretch_of(s_hint)
            offset = EXTEND_POINTS  # the extension before the path
            if c > 0:
                lo = max(lo, int(self.cusp_index[c - 1]) + offset)
            if c < len(self.cusp_s):
                hi = min(hi, int(self.cusp_index[c]) + offset + 1)
        if hi - lo < 2:
            lo, hi = max(0, hi - 2), max(2, hi)
        return lo, hi

    def stretch_of(self, s: float) -> int:
        """Index of the cusp-free stretch at along-track position ``s`` (0 before the first cusp), with
        :meth:`project`'s rule that ``CUSP_TOL`` before a cusp counts as past it."""
        c = int(np.searchsorted(self.cusp_s, s, side="right"))
        if c < len(self.cusp_s):
            begin = self.cusp_s[c - 1] if c > 0 else 0.0
            length = self.cusp_s[c] - begin
            tol = length + 1e-9 if length < SHORT_STRETCH_M else min(CUSP_TOL, CUSP_TOL_FRACTION * length)
            if self.cusp_s[c] - s < tol:
                c += 1
        return c

    def projection_arrays(self) -> _ProjectionArrays:
        """The extended path's points, ``s``, squared point norms, segment vectors and inverse squared lengths:
        the arguments of :func:`pushr.control.projection_kernel.project_points` (for compiled callers)."""
        return self._projection_arrays()

    def _projection_arrays(self) -> _ProjectionArrays:
        """The extended path's points and ``s``, squared point norms, segment vectors and inverse squared lengths."""
        if self._proj is None:
            pts, s_all = self._extended()
            seg = np.diff(pts, axis=0)
            len2 = (seg**2).sum(1)
            inv = np.where(len2 > 1e-18, 1.0 / np.maximum(len2, 1e-18), 0.0)
            self._proj = (pts, s_all, (pts**2).sum(1), seg, inv)
        return self._proj

    # ---- goals (for goal-seeking controllers) ---------------------------------------------------------
    def goals(self, run_in: float = RUN_IN) -> list[Goal]:
        """Per block: the pre-contact pose (``run_in`` behind contact), the contact pose, the delivery pose."""
        out: list[Goal] = []
        poses = self.plan.poses
        for run in push_runs(self.plan):
            contact = Pose.from_array(poses[run.start])
            delivery = Pose.from_array(poses[min(run.end, len(poses) - 1)])
            out += [
                Goal("approach", contact.forward(-run_in).as_tuple(), run.block),
                Goal("approach", contact.as_tuple(), run.block),
                Goal("push", delivery.as_tuple(), run.block),
            ]
        return out
