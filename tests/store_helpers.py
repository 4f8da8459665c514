"""Synthetic rows for the results store (experiments.store): tables and figures tested on hand-made trials."""

from __future__ import annotations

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
