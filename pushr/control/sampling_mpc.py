"""The paper's MPC: discrete optimization over a fixed library of control sequences.

Library (as upstream ``mushr_pixelart_mpc``, trajgen "dispersion"): every
piecewise-constant steering sequence of ``blocks`` blocks over T steps with
``samples`` values in [-steer_range, steer_range] (9^3 = 729 sequences), rolled
out from the origin at constant speed; K of them chosen by max-min (Hausdorff)
dispersion, starting from straight ahead; plus a stop sequence.  Each call
rolls all of them out from the measured pose (vectorized, :func:`pushr.models.kinematics.rollout`)
and picks the cheapest under

    a_cte * J_cte + a_time * J_time + a_col * J_col          (paper: 200, 20, 15)

- J_cte: the rollout's cross-track error to the reference path, summed over the horizon (m);
- J_time: the rollout's along-track position minus where the plan's timing puts
  the robot at each step, in absolute value, summed (m);
- J_col: sum over steps and neighbours of max(d_thr - distance, 0) (m), the
  neighbours predicted at constant velocity (d_thr = 0.6 m).

Two things upstream did not do: the steering is clipped to the pushing limit
while the plan's phase is ``push`` (at the time or where the robot is along the
path; the plan's push limit unless ``push_steer`` sets a clip of its own), and
reverse segments of the plan are tracked by rolling the library out in reverse.
And a stall rule: with the paper's weights (cross-track error 10x the timing error) a
robot that stands on its path with a large heading error -- after a cusp it reached late, say -- finds every
motion costlier than standing still (motion adds cross-track error; the timing gain is bounded by the
horizon however late it is), and would wait forever.  When it has stopped for ``stall_s`` while behind the
plan and not because of a neighbour (the best moving sequence has no collision cost), the stop and brake
sequences are left out for ``unstick_s``.  ``gp`` (the GP baseline) is the same with a_col = 0.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from pushr.control.base import Command, CopyWarmUp, Diagnostics, Observation, Stopwatch
from pushr.control.reference import LIMIT_LOOKAHEAD, Reference
from pushr.control.sampling_kernel import sequence_costs
from pushr.models.kinematics import rollout
from pushr.planning.plan import RobotPlan


@dataclass(frozen=True)
class SamplingMPCParams:
    """The library's shape (upstream trajgen/dispersion.yaml) and the cost (the paper's weights)."""

    K: int = 30
    T: int = 12
    dt: float = 0.125  # s per step: a 1.5 s horizon
    samples: int = 9
    steer_range: float = 0.38  # rad (upstream min_delta / max_delta)
    blocks: int = 3  # piecewise-constant blocks per sequence
    speed: float | None = None  # m/s; default the car's v_max (upstream desired_speed 0.4)
    a_cte: float = 200.0
    a_time: float = 20.0
    a_col: float = 15.0
    d_thr: float = 0.6  # m
    creep: tuple[float, ...] = (0.95, 0.85, 0.5, 0.25)  # speed fractions of the lead sequence (see SamplingMPC)
    brake: tuple[int, ...] = (1, 2, 3, 4)  # extra straight sequences: full speed for this many steps, then stop
    stall_s: float = 0.5  # s stopped while behind the plan (and not for a neighbour) before moving is forced ...
    unstick_s: float = 1.5  # s ... for this long (one horizon)
    stall_lag: float = 0.1  # m behind the plan's timing that counts as behind
    push_steer: float | None = None  # rad: the pushing clip; default the plan's push limit (the paper's 0.17)


def hausdorff(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Hausdorff distances between point sets ``a`` ``(n, p, 2)`` and ``b`` ``(m, p, 2)`` -> ``(n, m)``."""
    d = np.linalg.norm(a[:, None, :, None, :] - b[None, :, None, :, :], axis=-1)  # (n, m, p, p)
    return np.maximum(d.min(axis=3).max(axis=2), d.min(axis=2).max(axis=2))


@lru_cache(maxsize=16)
def dispersion_library(
    K: int, T: int, samples: int, steer_range: float, blocks: int, wheelbase: float, speed: float, dt: float
) -> NDArray[np.float64]:
    """K steering sequences ``(K, T)`` chosen by greedy max-min Hausdorff dispersion of their rollouts.

    Cached (the greedy choice takes ~0.1 s) and shared by every controller with the same arguments, so the array
    is read-only: a caller that wants to change it copies it."""
    if T % blocks:
        raise ValueError(f"T ({T}) must be a multiple of blocks ({blocks})")
    values = np.linspace(-steer_range, steer_range, samples)
    candidates = np.repeat(np.array(list(itertools.product(values, repeat=blocks))), T // blocks, axis=1)
    controls = np.stack([np.full(candidates.shape, speed), candidates], axis=-1)
    paths = rollout(np.zeros(3), controls, dt, wheelbase)[:, 1:, :2]  # (N, T, 2)
    chosen = [int(np.argmin(np.abs(candidates).sum(axis=1)))]  # straight ahead first
    nearest = hausdorff(paths, paths[chosen]).min(axis=1)
    while len(chosen) < min(K, len(candidates)):
        best = int(np.argmax(nearest))  # farthest from the chosen set (first index on ties: deterministic)
        chosen.append(best)
        nearest = np.minimum(nearest, hausdorff(paths, paths[best : best + 1])[:, 0])
    library = candidates[chosen]
    library.flags.writeable = False
    return library


class SamplingMPC(CopyWarmUp):
    """The paper's sampling MPC for one robot (``gp`` = the same with ``a_col = 0``)."""

    def __init__(self, plan: RobotPlan, params: SamplingMPCParams | None = None, name: str = "sampling") -> None:
        self.name = name
        self.plan = plan
        self.params = p = params or SamplingMPCParams()
        self.car = plan.car
        self.reference = Reference(plan)
        self.speed = p.speed if p.speed is not None else plan.car.v_max
        library = dispersion_library(p.K, p.T, p.samples, p.steer_range, p.blocks, plan.car.wheelbase, self.speed, p.dt)
        self.library = np.vstack([library, np.zeros((1, p.T))])  # the last row is the stop sequence
        # Beyond upstream: "creep" (slow) and "brake" (go for j steps, then stop) variants of the best full-speed
        # sequence, evaluated in the same pass.  With only full speed and stop, the summed time error makes
        # stopping cheaper than moving once the goal is within ~0.17 m, so the robot would halt short of its
        # contact and delivery poses; these let it arrive.  And the planner's steps are slightly slower than
        # v_max (0.19 m per 0.5 s, 0.167 m in the run-in before contact): with full speed and stop only the
        # robot runs ~0.15 s early and alternates; the 0.95 / 0.85 creeps let it keep the plan's pace.
        # Rows: speed per step as a fraction of full speed.
        self.variants = np.vstack(
            [*(np.full(p.T, f) for f in p.creep), *((np.arange(p.T) < j).astype(float) for j in p.brake)]
        )
        self.steps = np.arange(1, p.T + 1) * p.dt
        self.s_est = 0.0  # along-track estimate, the projection window's centre
        self.lead = 0  # the previous call's best moving library sequence (0: straight ahead)
        self.stalled_since: float | None = None  # when the robot last came to a stall (see the stall rule)
        self.unstick_until = -math.inf
        self._cache: dict[
            tuple[float, int, int], tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
        ] = {}
        self._weights = np.array([p.a_cte, p.a_time, p.a_col, p.d_thr])  # the compiled pass's cost weights
        self.diagnostics = Diagnostics()

    @classmethod
    def gp(cls, plan: RobotPlan, params: SamplingMPCParams | None = None) -> SamplingMPC:
        """The GP baseline: the same MPC without the collision term."""
        return cls(plan, replace(params or SamplingMPCParams(), a_col=0.0), name="gp")

    def _costs(
        self, obs: Observation, speed: NDArray[np.float64], steer: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], ...]:
        """(total, J_cte, J_time, J_col) of control sequences ``(n, T)`` rolled out from the measured pose."""
        controls = np.stack([speed, steer], axis=-1)
        traj = rollout(obs.pose, controls, self.params.dt, self.car.wheelbase)[:, 1:]  # (n, T, 3)
        return self._costs_xy(obs, traj[..., :2])

    def _costs_xy(self, obs: Observation, xy: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """(total, J_cte, J_time, J_col) of rollouts given by their world positions ``(n, T, 2)`` after each step."""
        return self._score(obs, xy, np.zeros(3))

    def _score(
        self, obs: Observation, body: NDArray[np.float64], pose: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], ...]:
        """(total, J_cte, J_time, J_col) of rollouts ``body`` ``(n, T, 2)`` given in the frame of ``pose`` ``(3,)``
        (the compiled pass :func:`pushr.control.sampling_kernel.sequence_costs`)."""
        p, ref = self.params, self.reference
        lo, hi = ref.projection_window(self.s_est, 0.5, p.T * p.dt * self.speed + 0.5)
        s_ref = ref.s_at(obs.t + self.steps)
        if p.a_col > 0 and len(obs.others):
            # the others at constant velocity, (T, n) per coordinate
            others_x = obs.others[:, 0] + self.steps[:, None] * obs.others_velocity[:, 0]
            others_y = obs.others[:, 1] + self.steps[:, None] * obs.others_velocity[:, 1]
        else:
            others_x = others_y = np.zeros((p.T, 0))
        out = np.empty((4, len(body)))
        sequence_costs(
            np.asarray(pose, dtype=np.float64),
            np.ascontiguousarray(body, dtype=np.float64),
            *ref.projection_arrays(),
            lo,
            hi,
            s_ref,
            np.ascontiguousarray(others_x),
            np.ascontiguousarray(others_y),
            self._weights,
            out,
        )
        total, j_cte, j_time, j_col = out
        return total, j_cte, j_time, j_col

    def _candidates(
        self, limit: float, direction: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(speed, steer, body-frame positions ``(n, T, 2)``) of this call's sequences, cached.

        The sequences depend only on the steering limit, the driving direction and the lead sequence, and their
        rollouts from the robot's own pose are the same every call: they are computed once per combination
        (a handful per plan) and only transformed to the measured pose each call.
        """
        key = (limit, direction, self.lead)
        hit = self._cache.get(key)
        if hit is None:
            base = np.clip(self.library, -limit, limit)
            steer = np.vstack([base, np.repeat(base[self.lead : self.lead + 1], len(self.variants), axis=0)])
            speed = np.empty(steer.shape)
            speed[: len(base)] = direction * self.speed
            speed[len(base) - 1] = 0.0  # the stop sequence
            speed[len(base) :] = direction * self.speed * self.variants
            body = rollout(np.zeros(3), np.stack([speed, steer], axis=-1), self.params.dt, self.car.wheelbase)
            hit = (speed, steer, np.ascontiguousarray(body[:, 1:, :2]))
            self._cache[key] = hit
        return hit

    def __call__(self, obs: Observation) -> Command:
        watch = Stopwatch()
        p, ref = self.params, self.reference
        s_now, cte_now = ref.project(obs.pose[:2], self.s_est, back=0.5, ahead=1.0)
        self.s_est = float(s_now)
        limit = ref.steer_limit(obs.t, self.s_est)
        if p.push_steer is not None and (
            ref.phase_at_s(self.s_est) == "push" or ref.phase_at_s(self.s_est + LIMIT_LOOKAHEAD) == "push"
        ):
            # A clip of its own, apart from the plan's limit (which also shapes the reference path): e.g. the
            # paper's constant 0.17 rad on a plan whose push turns are tighter.
            limit = min(limit, p.push_steer)
        direction = ref.direction_at_s(self.s_est)
        lim = ref.plan.limits.get(ref.phase_at_s(self.s_est))
        if direction < 0 and lim is not None and not lim.reverse:
            direction = 1
        # One vectorized pass: the library, the stop sequence, and the creep/brake variants of the previous
        # call's best moving sequence (at 50 Hz it rarely changes between calls; a second pass for the
        # current best would cost a whole extra rollout and projection).
        speed, steer, body = self._candidates(limit, direction)
        total, j_cte, j_time, j_col = self._score(obs, body, obs.pose)
        self.lead = int(np.argmin(total[: len(self.library) - 1]))
        best = int(np.argmin(total))
        moving = speed[:, -1] != 0.0  # the library's moving sequences and the creeps (no stop, no brakes)
        if self._stalled(obs, speed[best, 0] == 0.0, float(j_col[moving][np.argmin(total[moving])])):
            best = int(np.flatnonzero(moving)[np.argmin(total[moving])])
        command = Command(float(speed[best, 0]), float(steer[best, 0])).clipped(self.car, limit)
        self.diagnostics = Diagnostics(
            solve_ms=watch.ms(),
            status="stop" if speed[best, 0] == 0.0 else "ok",
            cost_terms={
                "cte": float(p.a_cte * j_cte[best]),
                "time": float(p.a_time * j_time[best]),
                "collision": float(p.a_col * j_col[best]),
                "total": float(total[best]),
            },
            extra={"sequence": best, "cte_now_m": float(cte_now), "s_m": self.s_est, "steer_limit": limit},
        )
        return command

    def _stalled(self, obs: Observation, stopping: bool, moving_collision: float) -> bool:
        """The stall rule (module docstring): whether this call must move."""
        p = self.params
        if obs.t < self.unstick_until:
            return moving_collision == 0.0
        behind = float(self.reference.s_at(obs.t)) - self.s_est > p.stall_lag
        if not (stopping and behind and moving_collision == 0.0 and abs(obs.speed) < 1e-6):
            self.stalled_since = None
            return False
        if self.stalled_since is None:
            self.stalled_since = obs.t
        if obs.t - self.stalled_since >= p.stall_s:
            self.unstick_until = obs.t + p.unstick_s
            self.stalled_since = None
            return True
        return False


__all__ = ["SamplingMPC", "SamplingMPCParams", "dispersion_library", "hausdorff"]
