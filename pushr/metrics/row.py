"""One trial's row for the results store (:mod:`experiments.store`'s schema), from simulation and from the lab.

The one builder of both: :func:`experiments.runner.run_group` (a simulated trial's) and
:class:`hardware_io.lab.LabCoordinator` (a lab trial's).  Here, below both, so that the lab coordinator (a
layer under experiments) needs nothing from above it.  A row holds every column of the store and, beside
them, ``warmup_ms`` ({robot: ms}, each controller's warm-up before t = 0: reported, not stored).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from typing import Any

from pushr.metrics.evaluate import TrialEvaluation


def trial_row(
    *,
    config_hash: str,
    scenario: str,
    system: str,
    plant: str,
    seed: int,
    evaluation: TrialEvaluation,
    assignment: Mapping[str, Sequence[str]],
    planning_s: float,
    wall_s: float,
    overrides: Mapping[str, Any],
    versions: Mapping[str, str],
    host: str,
    controller_statuses: Mapping[str, Mapping[str, int]],
    warmup_ms: Mapping[str, float | None],
    study_metrics: Mapping[str, Any] | None = None,
    repairs: Sequence[Mapping[str, Any]] = (),
    finished_at: str | None = None,
) -> dict[str, Any]:
    """The store row of one trial: its key (config hash, scenario, system, plant, seed), its evaluation, and
    what ran it; ``controller_statuses`` {robot: {solver status: control periods}}; ``study_metrics`` a study's
    own figures (``{}`` for a plain trial, :mod:`experiments.studies`); ``repairs`` the supervisor's repairs
    as JSON records (:meth:`pushr.control.supervisor.Repair.as_dict`, in time order; none without recovery);
    ``finished_at`` (UTC, ISO 8601) defaults to now."""
    return {
        "config_hash": config_hash,
        "scenario": scenario,
        "system": system,
        "plant": plant,
        "seed": seed,
        **evaluation.as_dict(),
        "assignment": assignment,
        "planning_s": planning_s,
        "wall_s": wall_s,
        "overrides": overrides,
        "versions": versions,
        "host": host,
        "finished_at": finished_at or datetime.now(UTC).isoformat(timespec="seconds"),
        "controller_statuses": {robot: dict(counts) for robot, counts in controller_statuses.items()},
        "study_metrics": dict(study_metrics or {}),
        "repairs": [dict(r) for r in repairs],
        "warmup_ms": dict(warmup_ms),
    }


__all__ = ["trial_row"]
