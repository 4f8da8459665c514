"""The trial runner: every trial of an experiment config, on a local process pool or a Ray cluster, into the store.

Trials already in the store (same config hash, scenario, system, plant, seed) are skipped, so an interrupted
run resumes where it stopped, and each finished trial is stored at once in its own transaction (the parent
process is the only writer).  Work is sent out in *groups*: the trials of one (scenario, seed) whose systems
share assignment and planning (``gp`` and ``gp-ca``; ``pushr`` and ``pushr-nmpc``: :func:`pushr.trial.run.plan_key`)
plan once and execute twice -- exact, since the plan depends on nothing else.  Plans are not shared across
seeds: each seed perturbs the starts differently.  :func:`run_experiments` runs several configs as one (a
study's cells, e.g. ``pushr mpc compare-push``'s controllers and frictions; a config's cases): their trials of
one (scenario, seed) share the plan too when nothing the planner reads differs (:func:`plan_group`), in chunks
of at most :data:`MAX_GROUP` trials.

What a trial runs and records is its config's *study* (:mod:`experiments.studies`): ``trial`` and ``push``
run the pipeline (``push`` also stores the pushing figures), ``tracking`` a controller on a given plan.

Backends: ``local`` -- a process pool of ``workers`` processes (default: every core; 1 runs in this process)
that stop with the runner, on an interrupt and on a ``kill -9`` (:mod:`pushr.util.pool`);
``ray`` -- the same groups as Ray tasks (one CPU each) on the cluster at ``ray_address``, or on a local Ray
instance started for the run when no address is given.  The runner assumes nothing about where a task runs
beyond pushr being installed there.
"""

from __future__ import annotations

import os
import platform
import socket
import time
from collections.abc import Callable, Generator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from contextlib import closing
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np

from experiments.config import TRACKING, ExperimentConfig, TrialSpec
from experiments.store import KEY, ResultsStore
from experiments.studies import push_figures, tracking_trial
from pushr.util.errors import FieldError
from pushr.util.pool import worker_pool
from pushr.util.progress import Progress

BACKENDS = ("local", "ray")


@dataclass
class RunSummary:
    """What a run did: trials in the config (``total``), found in the store, run now, failed (of those run)."""

    config: str
    config_hash: str
    db: str
    backend: str
    workers: int
    total: int
    already_done: int
    ran: int
    failures: int
    wall_s: float

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@lru_cache(maxsize=64)
def _scenario(name: str) -> Any:
    from pushr.models.scenario_io import load_scenario

    return load_scenario(name)


def trial_config(spec: TrialSpec) -> Any:
    """The :class:`pushr.trial.run.TrialConfig` of a spec (its plant, seed and overrides)."""
    from pushr.planning.model import PlannerConfig
    from pushr.sim.blocks import BlockPhysics
    from pushr.sim.faults import parse_fault
    from pushr.sim.plant import PlantNoise
    from pushr.trial.run import TrialConfig

    o = spec.overrides
    planner = PlannerConfig()
    if o.planner_mu is not None:
        from pushr.models.push_steering import usable_push_steer

        planner = replace(planner, steer_push=usable_push_steer(o.planner_mu, planner.car))
    if o.plan_steer is not None:
        planner = replace(planner, steer_push=o.plan_steer)
    noise = None if o.noise_scale == 1.0 else PlantNoise.scaled(o.noise_scale)
    return TrialConfig(
        sim=spec.plant,
        seed=spec.seed,
        start_noise=o.start_noise,
        time_limit=o.time_limit,
        block_physics=BlockPhysics(mu=o.sim_mu) if o.sim_mu is not None else None,
        plant_noise=noise,
        delay_steps=o.delay_steps,
        planner=planner,
        planning_time_limit=o.planning_time_limit,
        weights=o.weights or None,
        controller_options=o.controller_options or None,
        faults=tuple(parse_fault(f, "overrides.faults") for f in o.faults),
        recovery=o.recovery,
    )


@lru_cache(maxsize=1)
def _versions() -> dict[str, str]:
    import pushr

    return {
        "pushr": pushr.__version__,
        "commit": _commit(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
    }


def versions() -> dict[str, str]:
    """What the results store records of the code that ran a trial (``versions``: pushr, commit, python,
    numpy, platform), for other writers of the store (the lab)."""
    return dict(_versions())


def _commit() -> str:
    """The git commit of the pushr source a worker runs (plus "+dirty" for local changes), or "unknown"."""
    import subprocess

    import pushr

    where = os.path.dirname(os.path.dirname(os.path.abspath(pushr.__file__)))
    try:
        head = subprocess.run(
            ["git", "-C", where, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", where, "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "") if head else "unknown"


def run_group(specs: Sequence[TrialSpec]) -> list[dict[str, Any]]:
    """Run the trials of one :func:`plan_group`, planning once per :func:`pushr.trial.run.plan_key`.

    Returns one store row per spec (:func:`pushr.metrics.row.trial_row`, as the lab's).  A top-level function:
    process pools and Ray pickle it by name."""
    return list(group_rows(specs))


def group_rows(specs: Sequence[TrialSpec]) -> Generator[dict[str, Any], None, None]:
    """:func:`run_group`'s rows, each as soon as its trial has run (in this process: stored one by one)."""
    from pushr.metrics.row import trial_row
    from pushr.trial.run import plan_key, prepare_trial, run_trial

    prepared: dict[Any, Any] = {}
    host = f"{socket.gethostname()}:{os.getpid()}"
    versions = _versions()
    for spec in specs:
        if spec.study == TRACKING:
            yield tracking_trial.run_spec(spec, versions, host)
            continue
        scenario = _scenario(spec.scenario)
        system = _system(spec)
        config = trial_config(spec)
        key = plan_key(system)
        if key not in prepared:
            prepared[key] = prepare_trial(scenario, system, config)
        result = run_trial(scenario, system, config, prepared=prepared[key])
        yield trial_row(
            config_hash=spec.config_hash,
            scenario=spec.scenario,
            system=spec.system,
            plant=spec.plant,
            seed=spec.seed,
            evaluation=result.evaluation,
            assignment=result.assignment,
            planning_s=result.planning_s,
            wall_s=result.wall_s,
            overrides=spec.overrides.as_dict(),
            versions=versions,
            host=host,
            controller_statuses=result.controller_statuses,
            warmup_ms=result.warmup_ms,
            study_metrics=push_figures.figures(result) if spec.study == "push" else {},
            repairs=[r.as_dict() for r in result.repairs],
        )


def _system(spec: TrialSpec) -> Any:
    """The spec's system, its controller swapped for ``overrides.controller`` if one is set."""
    from pushr.trial.systems import get_system

    return get_system(spec.system, spec.overrides.controller)


def plan_group(spec: TrialSpec) -> tuple[Any, ...]:
    """What a trial's plan depends on: trials that agree on it may share one plan exactly.  The scenario, the
    seed, the system's assignment and planning (:func:`pushr.trial.run.plan_key`) and the overrides the planner
    reads -- not the plant, the controller or the frictions in the simulator.  A tracking trial shares
    nothing (its plan is given)."""
    from pushr.trial.run import plan_key

    if spec.study == TRACKING:
        return (spec.config_hash, spec.scenario, spec.seed, spec.system)
    o = spec.overrides
    planner = (o.start_noise, o.planner_mu, o.plan_steer, o.planning_time_limit)
    return (spec.scenario, spec.seed, plan_key(_system(spec)), planner)


MAX_GROUP = 8  # trials: a larger group is sent out in chunks of this many, each planning once


def groups_of(specs: Sequence[TrialSpec]) -> list[list[TrialSpec]]:
    """Specs grouped by what can share a plan (:func:`plan_group`), in the order of their first member; a group
    of more than :data:`MAX_GROUP` trials (a study whose cases the planner does not see: the robustness grid's
    48 trials of pushr and pushr-nmpc per scenario and seed) split into chunks of at most that many, in order:
    each chunk replans (under a second for the paper's scenarios, against seconds to minutes per trial), and in
    return a pool or Ray has that many more tasks to spread, and an interrupt loses at most a chunk per worker."""
    out: dict[Any, list[TrialSpec]] = {}
    for spec in specs:
        out.setdefault(plan_group(spec), []).append(spec)
    return [g[i : i + MAX_GROUP] for g in out.values() for i in range(0, len(g), MAX_GROUP)]


def _local(groups: list[list[TrialSpec]], workers: int) -> Generator[list[dict[str, Any]], None, None]:
    if workers == 1:  # in this process: each trial stored as it finishes, even within a group
        for g in groups:
            for row in group_rows(g):
                yield [row]
        return
    # workers die with this process, and stop at once when it is interrupted (pushr.util.pool)
    with worker_pool(workers) as pool:
        pending: set[Future[list[dict[str, Any]]]] = set()
        queue = iter(groups)
        for g in queue:  # keep at most 2 groups per worker in flight: prompt stops, little lost on a kill
            pending.add(pool.submit(run_group, g))
            if len(pending) >= 2 * workers:
                break
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield future.result()
                nxt = next(queue, None)
                if nxt is not None:
                    pending.add(pool.submit(run_group, nxt))


def _import_ray() -> Any:
    """The ray module, or a one-line ``--backend`` error naming the extra that brings it."""
    try:
        import ray
    except ImportError:
        raise FieldError(
            "--backend", "ray is not installed: install the 'ray' extra, pip install '.[ray]' (in the pushr checkout)"
        ) from None
    return ray


def _ray(
    groups: list[list[TrialSpec]], workers: int, address: str | None
) -> Generator[list[dict[str, Any]], None, None]:
    ray = _import_ray()
    started_here = not ray.is_initialized()
    if started_here:
        options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "logging_level": "ERROR"}
        if address:
            ray.init(address=address, **options)
        else:
            ray.init(num_cpus=workers, **options)
    remote = ray.remote(num_cpus=1)(run_group)
    queue = iter(groups)
    window = 2 * max(1, int(ray.cluster_resources().get("CPU", workers)))
    pending = [remote.remote(g) for _, g in zip(range(window), queue, strict=False)]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)
                nxt = next(queue, None)
                if nxt is not None:
                    pending.append(remote.remote(nxt))
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started_here:
            ray.shutdown()


def run_experiment(config: ExperimentConfig, db: str, **options: Any) -> RunSummary:
    """Run every trial of ``config`` not yet in the store at ``db`` (``options``: :func:`run_experiments`'s);
    see the module docstring."""
    return run_experiments([config], db, **options)


def run_experiments(
    configs: Sequence[ExperimentConfig],
    db: str,
    trials: int | None = None,
    workers: int | None = None,
    backend: str = "local",
    ray_address: str | None = None,
    progress: bool = True,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    on_done: Callable[[dict[str, Any]], None] | None = None,
) -> RunSummary:
    """Run every trial of ``configs`` not yet in the store at ``db``, as one run: seed-major over all of them
    (then in the order of the configs; a trial two configs share runs once), plans shared where exact
    (:func:`groups_of`).  A config with cases runs as its cases (:meth:`ExperimentConfig.expand`).

    ``on_row(row)`` after each trial is stored; ``on_done(row)`` first, for each trial found in the store (in
    the order of the trials).  The summary's ``config``/``config_hash`` are the first config's (of a config
    with cases: its name and its first case's hash)."""
    if not configs:
        raise ValueError("run_experiments needs at least one config")
    if backend not in BACKENDS:
        raise FieldError("--backend", f"unknown backend {backend!r}; choose from {', '.join(BACKENDS)}")
    if trials is not None and trials < 1:
        raise FieldError("--trials", f"must be >= 1, got {trials}")
    n_workers = workers or os.cpu_count() or 1
    if n_workers < 1:
        raise FieldError("--workers", f"must be >= 1, got {workers}")
    if ray_address and backend != "ray":
        raise FieldError("--ray-address", "goes with --backend ray")
    if backend == "ray":
        _import_ray()  # before the store is created: bad input writes nothing
    started = time.perf_counter()
    name = configs[0].name
    configs = [e for c in configs for e in c.expand()]  # a config with cases runs as one config per case
    config = configs[0]
    unique: dict[tuple[Any, ...], TrialSpec] = {}
    for c in configs:
        for s in c.trial_specs(trials):
            unique.setdefault(s.key, s)  # a trial two configs share runs once
    specs = sorted(unique.values(), key=lambda s: s.seed)  # stable: seed-major, then the configs' order
    with ResultsStore(db) as store:
        done = set().union(*(store.done_keys(h) for h in dict.fromkeys(c.config_hash for c in configs)))
        todo = [s for s in specs if s.key not in done]
        if on_done is not None and len(todo) < len(specs):
            stored = {tuple(r[k] for k in KEY): r for h in {s.config_hash for s in specs} for r in store.rows(h)}
            for s in specs:
                if s.key in done:
                    on_done(stored[s.key])
        groups = groups_of(todo)
        failures = ran = 0
        stream = _local(groups, n_workers) if backend == "local" else _ray(groups, n_workers, ray_address)
        note = f"{len(specs) - len(todo)} already in {os.path.basename(str(db))}" if len(todo) < len(specs) else ""
        bar = Progress(len(todo), "trial", f"experiment {name}", progress, count_failures=True, note=note)
        with bar, closing(stream):  # closing: an interrupt here, not inside the stream, still stops its workers now
            for rows in stream:
                failed = 0
                for row in rows:
                    store.add(row)
                    ran += 1
                    failed += not row["success"]
                    if on_row is not None:
                        on_row(row)
                failures += failed
                bar.update(len(rows), failed)
    return RunSummary(
        name,
        config.config_hash,
        str(db),
        backend,
        n_workers,
        len(specs),
        len(specs) - len(todo),
        ran,
        failures,
        time.perf_counter() - started,
    )


__all__ = [
    "BACKENDS",
    "MAX_GROUP",
    "RunSummary",
    "groups_of",
    "plan_group",
    "run_experiment",
    "run_experiments",
    "run_group",
    "trial_config",
]
