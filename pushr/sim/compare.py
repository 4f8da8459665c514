"""``pushr mpc compare``: every controller closed loop on the same plan, with the same seeded plant, compared.

For each controller and seed: one controller per robot is built from its part of the plan, the robots start at
their planned starts, and :func:`~pushr.sim.executor.execute` runs them at 50 Hz against a
:class:`~pushr.sim.plant.KinematicPlant` (seeded actuation and measurement noise, one-step actuation delay) for
the plan's makespan plus a settling time.  Optionally some robots are held stopped at the start (``--hold``),
so they run late and the others meet them where the plan did not: a test of the collision terms.  Blocks are
not simulated here (that is the full system's simulator): this isolates tracking quality, timing and mutual
avoidance of the controllers.

Rows (one per controller, over all seeds; :data:`SUMMARY_KEYS`): mean and max cross-track error, mean timing
error, minimum distance between robots' reference points, solve time per call (median, p95, max over every
call of every robot and seed), and ``reached_contact``: the fraction of contact poses (where a push starts)
reached within 5 cm and 0.1 rad (:mod:`pushr.metrics.tracking`).  The controllers are warmed up before each run's
first period (:func:`~pushr.sim.executor.execute`): the compile/load time is ``warmup_ms`` (per run: the largest of its
robots'; summary: the largest over the seeds), and no solve time includes it.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from pushr.control.base import RobotPlan
from pushr.control.factory import make_controller
from pushr.control.reference import Reference
from pushr.metrics.tracking import TrackingMetrics, tracking_metrics
from pushr.sim.executor import TrialLog, execute
from pushr.sim.plant import KinematicPlant, PlantNoise

SUMMARY_KEYS = (
    "controller",
    "cte_mean_m",
    "cte_max_m",
    "time_err_mean_s",
    "min_dist_m",
    "solve_ms_median",
    "solve_ms_p95",
    "solve_ms_max",
    "reached_contact",
    "warmup_ms_max",
)
RUN_KEYS = (
    "controller",
    "seed",
    "cte_mean_m",
    "cte_max_m",
    "time_err_mean_s",
    "time_err_max_s",
    "min_dist_m",
    "contacts_reached",
    "contacts_total",
    "solve_ms_median",
    "solve_ms_p95",
    "solve_ms_max",
    "calls",
    "wall_s",
    "plan_sha",
    "warmup_ms",
)


@dataclass(frozen=True)
class RunResult:
    """One controller, one seed."""

    controller: str
    seed: int
    metrics: TrackingMetrics
    solve_ms: np.ndarray  # every call's solve time, ms
    wall_s: float
    log: TrialLog

    def row(self, plan_sha: str) -> dict[str, Any]:
        m = asdict(self.metrics)
        return {
            "controller": self.controller,
            "seed": self.seed,
            **{k: m[k] for k in RUN_KEYS if k in m},
            "min_dist_m": _finite(self.metrics.min_dist_m),
            "solve_ms_median": float(np.median(self.solve_ms)),
            "solve_ms_p95": float(np.percentile(self.solve_ms, 95)),
            "solve_ms_max": float(self.solve_ms.max()),
            "calls": int(self.solve_ms.size),
            "wall_s": self.wall_s,
            "plan_sha": plan_sha,
            "warmup_ms": float(self.log.warmup_ms.max(initial=0.0)),
        }


def _finite(value: float) -> float | None:
    """JSON has no infinity: the minimum distance of a single robot is reported as null."""
    return float(value) if np.isfinite(value) else None


def plan_sha(plan: Mapping[str, Any]) -> str:
    """A short content hash of a plan document (to tell runs on different plans apart)."""
    return hashlib.sha256(json.dumps(plan["robots"], sort_keys=True).encode()).hexdigest()[:12]


def robot_plans(plan: Mapping[str, Any]) -> list[RobotPlan]:
    return [RobotPlan.from_plan(plan, robot) for robot in plan["robots"]]


def run_controller(
    plan: Mapping[str, Any],
    controller: str,
    seed: int,
    settle_s: float = 3.0,
    noise: PlantNoise | None = None,
    delay_steps: int = 1,
    rate_hz: float = 50.0,
    progress: Callable[[int], None] | None = None,
    hold: Mapping[str, float] | None = None,
) -> RunResult:
    """Run ``controller`` on every robot of ``plan`` (a ``pushr-plan/1`` document) with plant seed ``seed``.

    ``hold`` maps robot ids to seconds their motors are held stopped at the start (see :func:`execute`).
    """
    plans = robot_plans(plan)
    controllers = [make_controller(controller, p) for p in plans]
    starts = np.array([p.poses[0] for p in plans])
    plant = KinematicPlant(starts, plans[0].car, 1.0 / rate_hz, delay_steps, noise, seed)
    duration = max(p.duration for p in plans) + settle_s
    started = time.perf_counter()
    hold = hold or {}
    log = execute(
        [p.robot for p in plans], controllers, plant, duration, progress, [hold.get(p.robot, 0.0) for p in plans]
    )
    wall = time.perf_counter() - started
    metrics = tracking_metrics([Reference(p) for p in plans], log.times, log.poses)
    return RunResult(controller, seed, metrics, log.solve_ms.ravel(), wall, log)


def summarize(runs: Sequence[RunResult]) -> dict[str, Any]:
    """One controller's row over its seeds (:data:`SUMMARY_KEYS` plus counts)."""
    solve = np.concatenate([r.solve_ms for r in runs])
    reached = sum(r.metrics.contacts_reached for r in runs)
    total = sum(r.metrics.contacts_total for r in runs)
    return {
        "controller": runs[0].controller,
        "cte_mean_m": float(np.mean([r.metrics.cte_mean_m for r in runs])),
        "cte_max_m": float(max(r.metrics.cte_max_m for r in runs)),
        "time_err_mean_s": float(np.mean([r.metrics.time_err_mean_s for r in runs])),
        "min_dist_m": _finite(min(r.metrics.min_dist_m for r in runs)),
        "solve_ms_median": float(np.median(solve)),
        "solve_ms_p95": float(np.percentile(solve, 95)),
        "solve_ms_max": float(solve.max()),
        "reached_contact": reached / total if total else 1.0,
        "contacts_reached": reached,
        "contacts_total": total,
        "seeds": len(runs),
        "calls": int(solve.size),
        "warmup_ms_max": max(float(r.log.warmup_ms.max(initial=0.0)) for r in runs),
    }


def compare_controllers(
    plan: Mapping[str, Any],
    controllers: Sequence[str],
    seeds: int,
    settle_s: float = 3.0,
    noise: PlantNoise | None = None,
    delay_steps: int = 1,
    on_step: Callable[[int], None] | None = None,
    on_run: Callable[[RunResult], None] | None = None,
    hold: Mapping[str, float] | None = None,
) -> tuple[list[dict[str, Any]], list[RunResult]]:
    """(summary rows, every run) for ``controllers`` x seeds ``0 .. seeds-1``."""
    runs: list[RunResult] = []
    rows = []
    for name in controllers:
        mine = []
        for seed in range(seeds):
            result = run_controller(plan, name, seed, settle_s, noise, delay_steps, progress=on_step, hold=hold)
            mine.append(result)
            if on_run is not None:
                on_run(result)
        runs += mine
        rows.append(summarize(mine))
    return rows, runs
