"""A tracking trial (``study: tracking``, ``pushr mpc compare``): one controller per robot on a plan, closed loop.

One controller per robot is built from its part of the plan, the robots start at their planned starts, and
:func:`~pushr.sim.executor.execute` runs them at 50 Hz against a :class:`~pushr.sim.plant.KinematicPlant`
(seeded actuation and measurement noise, one-step actuation delay) for the plan's makespan plus a settling time.
Optionally some robots are held stopped at the start (``hold``), so they run late and the others meet them where
the plan did not: a test of the collision terms.  Blocks are not simulated here (that is the full trial): this
isolates tracking quality, timing and mutual avoidance of the controllers.

A run's figures (:data:`RUN_KEYS`): mean and max cross-track error, mean and max timing error, minimum distance
between robots' reference points, solve time per call (median, p95, max over every call of every robot), and
the contact poses (where a push starts) reached within 5 cm and 0.1 rad (:mod:`pushr.metrics.tracking`).  The
controllers are warmed up before the first period (:func:`~pushr.sim.executor.execute`): the compile/load time
is ``warmup_ms`` (the largest of the robots'), and no solve time includes it.

In the results store (:func:`run_spec`) a tracking trial is a row of system ``tracking`` whose setting names the
controller (``overrides.controller``); ``success`` is true (the run completed: tracking has no failure),
``min_distance_m`` and ``tracking_error_m`` (each robot's mean cross-track error) are the store's columns, and
``study_metrics`` holds the run's figures with every call's solve time (:meth:`RunResult.metrics`), from which
:func:`from_row` rebuilds the run.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from experiments.config import TRACKING, TrialSpec
from pushr.control.factory import make_controller
from pushr.control.reference import Reference
from pushr.metrics.evaluate import TrialEvaluation
from pushr.metrics.row import trial_row
from pushr.metrics.tracking import TrackingMetrics, cross_track_and_timing, tracking_metrics
from pushr.metrics.trial import finite_or_none
from pushr.planning.plan import Plan, RobotPlan
from pushr.sim.executor import TrialLog, execute
from pushr.sim.plant import KinematicPlant, PlantNoise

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
    """One controller, one seed (``log``: the run's, when it ran in this process)."""

    controller: str
    seed: int
    metrics: TrackingMetrics
    solve_ms: np.ndarray  # every call's solve time, ms
    wall_s: float
    warmup_ms: float  # the largest of the robots' controller warm-ups, ms
    log: TrialLog | None = None

    def row(self, plan_sha: str) -> dict[str, Any]:
        """The run's ``--csv`` row (:data:`RUN_KEYS`)."""
        m = asdict(self.metrics)
        return {
            "controller": self.controller,
            "seed": self.seed,
            **{k: m[k] for k in RUN_KEYS if k in m},
            "min_dist_m": finite_or_none(self.metrics.min_dist_m),
            "solve_ms_median": float(np.median(self.solve_ms)),
            "solve_ms_p95": float(np.percentile(self.solve_ms, 95)),
            "solve_ms_max": float(self.solve_ms.max()),
            "calls": int(self.solve_ms.size),
            "wall_s": self.wall_s,
            "plan_sha": plan_sha,
            "warmup_ms": self.warmup_ms,
        }

    def metrics_json(self) -> dict[str, Any]:
        """What the store keeps of the run (``study_metrics``): the tracking metrics, every solve time, the
        warm-up (JSON: an infinite minimum distance, one robot's, is null)."""
        m = asdict(self.metrics)
        m["min_dist_m"] = finite_or_none(self.metrics.min_dist_m)
        return m | {"solve_ms": [float(x) for x in self.solve_ms], "warmup_ms": self.warmup_ms}


def plan_sha(plan: Mapping[str, Any]) -> str:
    """A short content hash of a plan document (to tell runs on different plans apart)."""
    return hashlib.sha256(json.dumps(plan["robots"], sort_keys=True).encode()).hexdigest()[:12]


def robot_plans(plan: Mapping[str, Any]) -> list[RobotPlan]:
    return Plan.from_dict(plan).robot_plans()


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
    weights: Mapping[str, float] | None = None,
    options: Mapping[str, Any] | None = None,
) -> RunResult:
    """Run ``controller`` on every robot of ``plan`` (a ``pushr-plan/1`` document) with plant seed ``seed``.

    ``hold`` maps robot ids to seconds their motors are held stopped at the start (see :func:`execute`);
    ``weights`` and ``options``: the controller's (:func:`pushr.control.factory.make_controller`; none: its
    defaults).
    """
    plans = robot_plans(plan)
    controllers = [make_controller(controller, p, weights or None, options or None) for p in plans]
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
    warmup = float(log.warmup_ms.max(initial=0.0))
    return RunResult(controller, seed, metrics, log.solve_ms.ravel(), wall, warmup, log)


@lru_cache(maxsize=8)
def nominal_plan(scenario: str) -> dict[str, Any]:
    """The plan of a scenario (a built-in name or a file) as ``pushr plan`` makes it: ECBS-TA + CL-CBS from the
    unperturbed starts (planned once per process)."""
    from pushr.models.scenario_io import load_scenario
    from pushr.planning.pipeline import plan_document

    return plan_document(load_scenario(scenario))


def run_spec(spec: TrialSpec, versions: Mapping[str, str], host: str) -> dict[str, Any]:
    """Run a tracking trial; its store row (:func:`pushr.metrics.row.trial_row`, as every trial's).

    The plan is the spec's (a given plan) or the scenario's nominal one (:func:`nominal_plan`)."""
    o = spec.overrides
    if o.controller is None:
        raise ValueError("a tracking trial needs overrides.controller")  # parse_config and the CLI ensure it
    plan = spec.plan if spec.plan is not None else nominal_plan(spec.scenario)
    result = run_controller(
        plan,
        o.controller,
        spec.seed,
        o.settle_s,
        None if o.noise_scale == 1.0 else PlantNoise.scaled(o.noise_scale),
        o.delay_steps,
        hold=o.hold,
        weights=o.weights,
        options=o.controller_options,
    )
    log = result.log
    assert log is not None  # it ran here
    tracking = {}
    for i, p in enumerate(robot_plans(plan)):
        cte, _ = cross_track_and_timing(Reference(p), log.times, log.poses[:, i])
        tracking[p.robot] = float(cte.mean()) if len(cte) else None
    # tracking has no failure: the run completed; its figures are the study's own (study_metrics)
    evaluation = TrialEvaluation(
        success=True,
        failure_reason=None,
        failure_detail="",
        makespan_s=None,
        min_distance_m=finite_or_none(result.metrics.min_dist_m),
        block_errors_m={},
        tracking_error_m=tracking,
    )
    return trial_row(
        config_hash=spec.config_hash,
        scenario=spec.scenario,
        system=TRACKING,
        plant=spec.plant,
        seed=spec.seed,
        evaluation=evaluation,
        assignment={r: list(plan.get("assignment", {}).get(r, [])) for r in plan["robots"]},
        planning_s=0.0,
        wall_s=result.wall_s,
        overrides=spec.overrides.as_dict(),
        versions=versions,
        host=host,
        controller_statuses={r: dict(c) for r, c in zip(log.robots, log.statuses, strict=True)},
        warmup_ms={r: float(ms) for r, ms in zip(log.robots, log.warmup_ms, strict=True)},
        study_metrics=result.metrics_json(),
    )


def from_row(row: Mapping[str, Any]) -> RunResult:
    """The run of a stored tracking trial (no log)."""
    m = dict(row["study_metrics"])
    solve = np.array(m.pop("solve_ms"), dtype=float)
    warmup = float(m.pop("warmup_ms"))
    if m["min_dist_m"] is None:
        m["min_dist_m"] = math.inf
    controller = row["overrides"]["controller"]
    return RunResult(controller, int(row["seed"]), TrackingMetrics(**m), solve, float(row["wall_s"]), warmup)


__all__ = [
    "RUN_KEYS",
    "RunResult",
    "from_row",
    "nominal_plan",
    "plan_sha",
    "robot_plans",
    "run_controller",
    "run_spec",
]
