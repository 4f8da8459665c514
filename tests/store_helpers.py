"""Synthetic rows for the results store (experiments.store): tables and figures tested on hand-made trials."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from experiments.store import ResultsStore

# Everything a stored trial needs besides its key, outcome and metrics.
BASE_ROW: dict[str, Any] = {
    "config_hash": "h",
    "plant": "kinematic",
    "failure_detail": "",
    "block_errors_m": {},
    "tracking_error_m": {},
    "assignment": {},
    "planning_s": 0.0,
    "wall_s": 0.0,
    "overrides": {},
    "versions": {},
    "host": "",
    "finished_at": "",
}

Cell = tuple[str, str, bool, float | None, float | None]  # (system, scenario, success, makespan s, min distance m)


def store_cells(db: Path, cells: list[Cell], plant: str = "kinematic") -> None:
    """One trial per cell (seeds 0, 1, ...); a failed one fails by collision."""
    with ResultsStore(db) as store:
        for seed, (system, scenario, ok, makespan, distance) in enumerate(cells):
            store.add(
                BASE_ROW
                | {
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
