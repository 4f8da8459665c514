"""Synthetic rows for the results store (experiments.store) and of ``pushr mpc bench --json``: tables and figures
tested on hand-made trials."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from experiments.config import ExperimentConfig, Overrides
from experiments.store import ResultsStore


def config_hash(plant: str, overrides: Overrides) -> str:
    """The config hash the runner stores trials of ``plant`` under ``overrides`` with."""
    return ExperimentConfig("synthetic", ("pushr",), ("S2.a",), plant, 1, overrides=overrides).config_hash


PAPER = Overrides(recovery=False)  # the paper's settings: the ablation's overrides (no recovery, the default else)

# Everything a stored trial needs besides its key, outcome and metrics (the setting: set by store_cells).
BASE_ROW: dict[str, Any] = {
    "config_hash": config_hash("kinematic", PAPER),
    "plant": "kinematic",
    "failure_detail": "",
    "block_errors_m": {},
    "tracking_error_m": {},
    "assignment": {},
    "planning_s": 0.0,
    "wall_s": 0.0,
    "overrides": PAPER.as_dict(),
    "versions": {},
    "host": "",
    "finished_at": "",
}

Cell = tuple[str, str, bool, float | None, float | None]  # (system, scenario, success, makespan s, min distance m)


def store_cells(
    db: Path, cells: list[Cell], plant: str = "kinematic", overrides: Overrides | None = None, first_seed: int = 0
) -> None:
    """One trial per cell (seeds first_seed, first_seed + 1, ...), run in ``plant`` under ``overrides`` (default
    none: with the kinematic plant, the paper's settings) and stored under their config hash, as the runner
    does; a failed one fails by collision."""
    overrides = overrides or PAPER
    with ResultsStore(db) as store:
        for seed, (system, scenario, ok, makespan, distance) in enumerate(cells, start=first_seed):
            store.add(
                BASE_ROW
                | {
                    "config_hash": config_hash(plant, overrides),
                    "overrides": overrides.as_dict(),
                    "plant": plant,
                    "scenario": scenario,
                    "system": system,
                    "seed": seed,
                    "success": ok,
                    "failure_reason": None if ok else "collision",
                    "makespan_s": makespan,
                    "min_distance_m": distance,
                }
            )


# (system, scenario, plant, delay steps, simulated mu, seed) -> (success, block errors {block: m})
Outcome = Callable[[str, str, str, int, float, int], tuple[bool, dict[str, float]]]


def store_study(db: Path, config: ExperimentConfig, outcome: Outcome) -> int:
    """A row for every trial of ``config`` (each case's, under its config hash, as the runner stores them) with
    the success and block errors ``outcome`` gives; a failed one fails by block_lost.  Returns the rows stored."""
    with ResultsStore(db) as store:
        for spec in config.trial_specs():
            o = spec.overrides
            ok, errors = outcome(
                spec.system, spec.scenario, spec.plant, o.delay_steps, float(o.sim_mu or 0.0), spec.seed
            )
            store.add(
                BASE_ROW
                | {
                    "config_hash": spec.config_hash,
                    "overrides": o.as_dict(),
                    "plant": spec.plant,
                    "scenario": spec.scenario,
                    "system": spec.system,
                    "seed": spec.seed,
                    "success": ok,
                    "failure_reason": None if ok else "block_lost",
                    "makespan_s": 20.0 if ok else None,
                    "min_distance_m": 0.5,
                    "block_errors_m": errors,
                }
            )
    return len(config.trial_specs())


# Rows of pushr mpc bench --json (with --solvers): the solvers figure's input (paper_figures.solvers).
BENCH = [
    {"controller": "nmpc", "solver": "ipopt", "solve_ms_median": 9.5, "solve_ms_p95": 15.0, "dv_median": 0.0,
     "dv_p95": 0.0, "dsteer_median": 0.0, "dsteer_p95": 0.0, "calls": 800},
    {"controller": "nmpc", "solver": "sqp-rti", "solve_ms_median": 0.9, "solve_ms_p95": 1.4, "dv_median": 0.01,
     "dv_p95": 0.04, "dsteer_median": 0.006, "dsteer_p95": 0.02},
    {"controller": "pushing-nmpc", "solver": "sqp", "solve_ms_median": 3.0, "solve_ms_p95": 5.0, "dv_median": 0.002,
     "dv_p95": 0.01, "dsteer_median": 0.001, "dsteer_p95": 0.004},
]  # fmt: skip
