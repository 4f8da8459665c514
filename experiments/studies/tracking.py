"""``pushr mpc compare``: every controller closed loop on the same plan, with the same seeded plant, compared.

Each run is a tracking trial (:mod:`experiments.studies.tracking_trial`): one controller per robot on the plan,
a seeded kinematic plant, no blocks.  The comparison is an experiment: one config per controller -- study
``tracking``, system ``tracking``, with the controller, the plant's noise scale and delay, the settling time, the
held robots and (for a given plan) the plan's hash in the overrides -- run by
:func:`experiments.runner.run_experiments` into the results store, one controller after the other.  So a
comparison resumes (the runs already stored are reused), runs on a process pool or Ray, and its trials are read
by ``pushr experiment tables`` like any other.

Rows (one per controller, over all seeds; :data:`SUMMARY_KEYS`): mean and max cross-track error, mean timing
error, minimum distance between robots' reference points, solve time per call (median, p95, max over every
call of every robot and seed), and ``reached_contact``: the fraction of contact poses (where a push starts)
reached within 5 cm and 0.1 rad (:mod:`pushr.metrics.tracking`).  The compile/load time of the controllers'
warm-up is ``warmup_ms_max`` (the largest over the seeds), and no solve time includes it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from experiments.config import TRACKING, ExperimentConfig, Overrides
from experiments.runner import run_experiments
from experiments.store import ResultsStore
from experiments.studies.tracking_trial import RUN_KEYS, RunResult, from_row, plan_sha
from pushr.control.factory import controller_spec, option_names
from pushr.metrics.trial import finite_or_none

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
        "min_dist_m": finite_or_none(min(r.metrics.min_dist_m for r in runs)),
        "solve_ms_median": float(np.median(solve)),
        "solve_ms_p95": float(np.percentile(solve, 95)),
        "solve_ms_max": float(solve.max()),
        "reached_contact": reached / total if total else 1.0,
        "contacts_reached": reached,
        "contacts_total": total,
        "seeds": len(runs),
        "calls": int(solve.size),
        "warmup_ms_max": max(r.warmup_ms for r in runs),
    }


def config(
    scenario: str,
    controller: str,
    seeds: int,
    plan: Mapping[str, Any],
    given: bool = False,
    settle_s: float = 3.0,
    noise_scale: float = 1.0,
    delay_steps: int = 1,
    hold: Mapping[str, float] | None = None,
    options: Mapping[str, Any] | None = None,
) -> ExperimentConfig:
    """The tracking config of one controller on ``plan`` (``given``: a plan the user gave, told apart by its
    hash; else the scenario's nominal plan, which the config's trials would make themselves), with its
    ``options`` (:func:`pushr.control.factory.make_controller`; none: its defaults)."""
    overrides = Overrides(
        noise_scale=noise_scale,
        delay_steps=delay_steps,
        controller=controller,
        controller_options=dict(options or {}),
        settle_s=settle_s,
        hold=dict(hold or {}),
        plan_sha=plan_sha(plan) if given else None,
        recovery=False,  # a tracking trial has no supervisor (and so keeps the hash of the stores before)
    )
    name = f"compare {controller}"
    return ExperimentConfig(name, (TRACKING,), (scenario,), "kinematic", seeds, 0, overrides, study=TRACKING, plan=plan)


def compare_controllers(
    scenario: str,
    plan: Mapping[str, Any],
    controllers: Sequence[str],
    seeds: int,
    db: str,
    given: bool = False,
    settle_s: float = 3.0,
    noise_scale: float = 1.0,
    delay_steps: int = 1,
    hold: Mapping[str, float] | None = None,
    on_run: Callable[[RunResult, bool], None] | None = None,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    solver: str | None = None,
) -> tuple[list[dict[str, Any]], list[RunResult]]:
    """(summary rows, every run) for ``controllers`` x seeds ``0 .. seeds-1`` on ``plan``, the runs not yet in
    the store at ``db`` run there, controller after controller; ``on_run(run, reused)`` for each run (the
    stored ones first, per controller).  ``solver``: the NLP solver of the controllers that have one (the NMPCs;
    their rows then carry ``solver``); None: each controller's default."""
    runs: list[RunResult] = []
    rows = []

    def stored(row: dict[str, Any], reused: bool = False) -> None:
        if on_run is not None:
            on_run(from_row(row), reused)

    for name in controllers:
        options = solver_options(name, solver)
        cfg = config(scenario, name, seeds, plan, given, settle_s, noise_scale, delay_steps, hold, options)
        run_experiments(
            [cfg], db, None, workers, backend, ray_address, False, on_row=stored, on_done=lambda r: stored(r, True)
        )
        with ResultsStore(db) as store:
            mine = [from_row(r) for r in store.rows(cfg.config_hash) if r["scenario"] == scenario and r["seed"] < seeds]
        runs += mine
        rows.append(summarize(mine) | options)
    return rows, runs


def solver_options(controller: str, solver: str | None) -> dict[str, Any]:
    """``{"solver": solver}`` for a controller with an NLP solver option (the NMPCs), else nothing."""
    if solver is None or "solver" not in option_names(controller_spec(controller).params):
        return {}
    return {"solver": solver}


__all__ = ["RUN_KEYS", "SUMMARY_KEYS", "compare_controllers", "config", "summarize"]
