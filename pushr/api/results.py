"""Experiments: run a config's trials into a results store, read the store back, table it
(``pushr experiment run``, ``pushr experiment tables``).

A store is one SQLite file, one row per trial (its columns: :mod:`experiments.store`, docs/experiments.md); a
config says which systems, scenarios, plant, seeds and overrides (:mod:`experiments.config`).  A run is resumable:
running the same config into the same store again runs only the trials not yet in it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pushr.api._fields import keyword_fields
from pushr.util.errors import FieldError

if TYPE_CHECKING:
    import pandas as pd

    from experiments.config import ExperimentConfig
    from experiments.runner import RunSummary
    from experiments.settings import Selection


def load_config(config: str | os.PathLike[str] | Mapping[str, Any] | ExperimentConfig) -> ExperimentConfig:
    """An experiment config: a file, the name of a built-in one (``ablation``, ``ablation-quick``, ``faults``,
    ``robustness``, ...), a mapping with the file's keys (``format: pushr-experiment/1``, ``name``, ``systems``,
    ``scenarios``, ``plant``, ``trials``, ...; docs/experiments.md), or an ``ExperimentConfig`` (returned as it
    is).  A ``FieldError`` on ``CONFIG`` for a missing one, on the key at fault for bad content."""
    from experiments.config import ExperimentConfig as _Config
    from experiments.config import load_config as _load
    from experiments.config import parse_config

    if isinstance(config, _Config):
        return config
    if isinstance(config, Mapping):
        return parse_config(dict(config))
    return _load(os.fspath(config))


def run_experiment(
    config: str | os.PathLike[str] | Mapping[str, Any] | ExperimentConfig,
    db: str | os.PathLike[str] = "results.sqlite",
    *,
    trials: int | None = None,
    systems: str | Sequence[str] | None = None,
    scenarios: str | Sequence[str] | None = None,
    workers: int | None = None,
    backend: str = "local",
    ray_address: str | None = None,
    progress: bool = False,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> RunSummary:
    """Run every trial of ``config`` (see :func:`load_config`) not yet in the store ``db`` (``pushr experiment
    run``), storing each as it finishes.

    ``trials``: per (system, scenario) instead of the config's; ``systems``, ``scenarios``: only these of the
    config's (the same trials, the same store); ``workers``: processes (``local``) or CPUs (``ray``), default
    all; ``backend``: ``local`` process pool or ``ray`` (``ray_address``: an existing cluster); ``progress``:
    progress lines on stderr; ``on_row(row)``: called with each stored row.  The summary counts the trials in
    the config (``total``), found in the store (``already_done``), run now (``ran``) and failed of those
    (``failures``); ``as_dict()`` is the ``--json`` record.  Ctrl-C raises ``KeyboardInterrupt`` with the
    finished trials stored."""
    from experiments.runner import run_experiment as _run

    loaded = load_config(config)
    with keyword_fields():
        loaded = loaded.subset(_names(systems), _names(scenarios))
    if workers is not None and workers < 1:  # (the runner reads 0 as "all")
        raise FieldError("workers", f"must be >= 1, got {workers}")
    with keyword_fields():  # the runner checks the rest, on the flags' names: renamed to the keywords
        return _run(
            loaded,
            os.fspath(db),
            trials=trials,
            workers=workers,
            backend=backend,
            ray_address=ray_address,
            progress=progress,
            on_row=on_row,
        )


def _names(names: str | Sequence[str] | None) -> list[str] | None:
    """A list of names (a single name given alone: a list of one; None: None)."""
    if names is None:
        return None
    return [names] if isinstance(names, str) else list(names)


def _where_items(where: Mapping[str, Any] | Sequence[str] | None) -> list[str]:
    """``where`` as ``FIELD=VALUE`` strings: a mapping's values written as the command line takes them (None:
    ``default``; booleans ``true``/``false``; mappings and lists as JSON)."""
    if where is None:
        return []
    if isinstance(where, str):
        return [where]
    if not isinstance(where, Mapping):
        return [str(item) for item in where]
    out = []
    for name, value in where.items():
        if value is None:
            text = "default"
        elif isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, Mapping | list | tuple):
            text = json.dumps(value)
        else:
            text = str(value)
        out.append(f"{name}={text}")
    return out


def selection(config_hash: str | None = None, where: Mapping[str, Any] | Sequence[str] | None = None) -> Selection:
    """Which stored trials to use: those whose config hash starts with ``config_hash`` and whose plant and
    overrides have the ``where`` values (``{"sim_mu": 0.1, "plant": "kinematic"}`` or ``["sim_mu=0.1"]``; all
    must hold; a value None means the field's default)."""
    from experiments.settings import Selection as _Selection

    with keyword_fields():
        return _Selection.from_flags(config_hash, _where_items(where))


def _store_rows(
    db: str | os.PathLike[str],
    config: str | os.PathLike[str] | Mapping[str, Any] | ExperimentConfig | None,
    chosen: Selection,
) -> tuple[list[dict[str, Any]], ExperimentConfig | None]:
    """The store's rows (of ``config``'s trials only, when given) that ``chosen`` keeps, and the config."""
    from experiments.store import KEY, ResultsStore

    path = os.fspath(db)
    if not Path(path).is_file():
        raise FieldError("db", f"no such database {path!r} (pushr experiment run writes one)")
    loaded = None
    with ResultsStore(path, "db") as store:
        if config is not None:  # exactly the config's trials (its systems, scenarios and seeds; each case's)
            loaded = load_config(config)
            wanted = {spec.key for spec in loaded.trial_specs()}
            rows = [r for h in loaded.config_hashes for r in store.rows(h) if tuple(r[k] for k in KEY) in wanted]
        else:
            rows = store.rows()
    with keyword_fields():
        return chosen.apply(rows, path), loaded


def read_results(
    db: str | os.PathLike[str],
    *,
    config: str | os.PathLike[str] | Mapping[str, Any] | ExperimentConfig | None = None,
    config_hash: str | None = None,
    where: Mapping[str, Any] | Sequence[str] | None = None,
) -> pd.DataFrame:
    """The stored trials of ``db`` as a pandas DataFrame, one row per trial, the store's columns
    (:data:`experiments.store.COLUMNS`: ``config_hash``, ``scenario``, ``system``, ``plant``, ``seed``,
    ``success``, ``failure_reason``, ``makespan_s``, ``min_distance_m``, ``block_errors_m`` (a dict: block id ->
    m), ``planning_s``, ``wall_s``, ``overrides`` (a dict), ...), in key order.  ``config``: only its trials;
    ``config_hash``, ``where``: as :func:`selection`."""
    import pandas as pd

    from experiments.store import COLUMNS

    chosen = selection(config_hash, where)
    rows, _ = _store_rows(db, config, chosen)
    return pd.DataFrame(rows, columns=list(COLUMNS))


@dataclass(frozen=True)
class ExperimentTables:
    """The tables of a store (:func:`experiment_tables`): ``records``, one per cell (setting, config hash,
    system, scenario: trials of different settings are never pooled), keyed as ``pushr experiment tables --json``
    prints them; ``sweep``: they are a study's sweep records (n, success rate with its Wilson 95 % interval,
    block error) instead of the paper's three tables (success, makespan, minimum distance)."""

    records: list[dict[str, Any]]
    sweep: bool = False

    def render(self, format: str = "markdown") -> str:
        """The tables as ``markdown``, ``latex`` (booktabs) or ``csv`` text, as the command prints them."""
        from experiments.tables import FORMATS

        if format not in FORMATS:
            raise FieldError("format", f"unknown format {format!r}; choose from {', '.join(FORMATS)}")
        if self.sweep:
            from experiments.sweep import render_sweep

            return render_sweep(self.records, format)
        from experiments.tables import render

        return render(self.records, format)

    def frame(self) -> pd.DataFrame:
        """The records as a DataFrame (one row per cell; a sweep's swept fields as columns of their own)."""
        import pandas as pd

        if self.sweep:
            return pd.DataFrame([{**r["sweep"], **{k: v for k, v in r.items() if k != "sweep"}} for r in self.records])
        return pd.DataFrame(self.records)

    def to_json(self) -> str:
        """:attr:`records` as strict JSON, two-space indent."""
        return json.dumps(self.records, indent=2, allow_nan=False)


# The leading keys of a table record in ``--json``, in this order (the rest follow as summarize gives them).
TABLE_KEYS = (
    "system",
    "scenario",
    "trials",
    "success_rate",
    "makespan_mean_s",
    "makespan_std_s",
    "min_distance_mean_m",
    "min_distance_std_m",
    "paper_success_rate",
)


def experiment_tables(
    db: str | os.PathLike[str],
    *,
    config: str | os.PathLike[str] | Mapping[str, Any] | ExperimentConfig | None = None,
    config_hash: str | None = None,
    where: Mapping[str, Any] | Sequence[str] | None = None,
    sweep: bool | str | Sequence[str] = False,
) -> ExperimentTables:
    """The tables of the trials in ``db`` (``pushr experiment tables``): per cell the success rate, makespan and
    minimum distance (mean and standard deviation, s and m), n, and the paper's values beside cells run with the
    paper's settings.  ``config``, ``config_hash``, ``where`` choose the trials (as :func:`read_results`).
    ``sweep``: a study's table instead, one row per (swept fields' values, scenario, system) -- ``True``: swept
    over the config's grid keys, or the fields to put first (e.g. ``["plant", "sim_mu"]``); every other field
    the trials' settings differ in follows."""
    from experiments.tables import summarize

    chosen = selection(config_hash, where)
    rows, loaded = _store_rows(db, config, chosen)
    cases = {c.config_hash: c.case for c in loaded.expand() if c.case} if loaded is not None else {}
    if sweep is not False:
        from experiments.sweep import sweep as _sweep

        grid = list(loaded.grid) if loaded is not None else []
        given = grid if sweep is True else (_names(sweep) or grid)
        with keyword_fields():
            return ExperimentTables(_sweep(rows, given, cases), sweep=True)
    records = summarize(rows, cases)
    ordered = [{k: r[k] for k in TABLE_KEYS} | {k: v for k, v in r.items() if k not in TABLE_KEYS} for r in records]
    return ExperimentTables(ordered)
