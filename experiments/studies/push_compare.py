"""``pushr mpc compare-push``: the paper's clipped sampling MPC against the pushing-aware NMPC, on whole trials.

Each trial is the PuSHR pipeline (ECBS-TA, CL-CBS, :func:`pushr.trial.run.run_trial`) with the system's controller
swapped, in the kinematic plant (quasistatic blocks) or pybullet, the blocks' friction set to the *simulator's*
``sim_mu`` while the pushing NMPC assumes ``assumed_mu``: ``sim_mu < assumed_mu`` is the model mismatch in which
the NMPC allows turns the real block does not follow.  The sampling MPC's model of the block is its steering clip
while pushing (the plan's push limit, the paper's 0.17 rad, unless ``clip`` sets one): a constant that stands for
a friction of ``D tan(clip) / L`` (0.243 for 0.17 rad and a centred block).

The comparison is an experiment: one config per (simulator friction, controller) -- a *cell* -- of system
``pushr`` and study ``push``, with the controller, its options (what it is told: the NMPC its friction, the
sampling MPC its clip, the NMPCs their collision distance) and the simulator's friction in the overrides, run by
:func:`experiments.runner.run_experiments` into the results store.  So a comparison resumes (the trials already
stored are reused: a cell's config hash covers only what its controller is told, so the sampling MPC's trials
at one assumed friction serve any other), runs on a process pool or Ray, and its trials are read by ``pushr
experiment tables`` like any other.  Per seed the plan is made once (perturbed starts, assignment and paths do
not depend on the controller or the simulator's friction) and shared by every cell.

Per cell, over seeds (:func:`summarize`): success rate, the blocks' final errors to their goals (mean and max
over blocks and seeds), the block slip along the bumper, lost blocks, the makespan of the successful trials, and
the controller's solve time per call (:mod:`experiments.studies.push_figures`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from experiments.config import ExperimentConfig, Overrides
from experiments.runner import run_experiments
from experiments.store import ResultsStore
from pushr.control.factory import controller_spec
from pushr.metrics.trial import finite_or_none
from pushr.planning.model import PlannerConfig
from pushr.util.errors import FieldError

PUSH_CONTROLLERS = "sampling,pushing-nmpc"
SYSTEM = "pushr"


def _options_of(controller: str) -> set[str]:
    """The option names a controller takes (its params dataclass's fields): what it can be told."""
    return {f.name for f in dataclasses.fields(controller_spec(controller, "controllers").params)}


def check_controllers(names: Sequence[str]) -> None:
    """Only plan trackers can be compared (a one-line ``controllers`` error otherwise)."""
    for name in names:
        if controller_spec(name, "controllers").needs != "plan":
            raise FieldError("controllers", f"{name} tracks no plan; compare-push compares plan trackers")


def controller_options(
    controller: str,
    assumed_mu: float,
    clip: float | None,
    avoidance: bool = True,
    d_safe: float | None = None,
    solver: str | None = None,
) -> dict[str, Any]:
    """What each controller is told, as far as its options go: the block's friction (``mu``: the pushing NMPC),
    the pushing clip (``push_steer``: the sampling MPCs), whether it keeps its collision constraints and at
    what distance (``collision``, ``d_safe``: the formal MPCs), and its NLP ``solver`` (the NMPCs; None: their
    default)."""
    takes = _options_of(controller)
    out: dict[str, Any] = {}
    if "solver" in takes and solver is not None:
        out["solver"] = solver
    if "mu" in takes:
        out["mu"] = assumed_mu
    if "push_steer" in takes and clip is not None:
        out["push_steer"] = clip
    if "collision" in takes and not avoidance:
        out["collision"] = False
    elif "d_safe" in takes and d_safe is not None:
        out["d_safe"] = d_safe
    return out


@dataclass(frozen=True)
class Cell:
    """One (controller, simulator friction) of a comparison and what its controller is told."""

    controller: str
    sim_mu: float
    options: Mapping[str, Any]
    plan_steer: float | None  # rad: the planner's push limit (None: the default)

    def config(self, scenario: str, sim: str, seeds: int) -> ExperimentConfig:
        overrides = Overrides(
            sim_mu=self.sim_mu,
            controller=self.controller,
            controller_options=dict(self.options),
            plan_steer=self.plan_steer,
            recovery=False,  # the controllers compared as the paper ran them (and the hashes of the stores before)
        )
        name = f"compare-push {self.controller} sim_mu {self.sim_mu:g}"
        return ExperimentConfig(name, (SYSTEM,), (scenario,), sim, seeds, 0, overrides, study="push")


def cells(
    controllers: Sequence[str],
    sim_mus: Sequence[float],
    assumed_mu: float,
    clip: float | None = None,
    plan_steer: float | None = None,
    avoidance: bool = True,
    d_safe: float | None = None,
    solver: str | None = None,
) -> list[Cell]:
    """The comparison's cells, friction-major (the order of its summary rows)."""
    return [
        Cell(name, mu, controller_options(name, assumed_mu, clip, avoidance, d_safe, solver), plan_steer)
        for mu in sim_mus
        for name in controllers
    ]


@dataclass(frozen=True, kw_only=True)
class PushTrialRecord:
    """One compare-push trial's figures (a ``--runs`` JSON line)."""

    scenario: str
    controller: str
    sim: str
    sim_mu: float
    assumed_mu: float
    clip: float | None  # rad: the sampling MPC's clip (None: the plan's push limit)
    plan_steer: float  # rad: the planner's push steering limit
    seed: int
    success: bool
    failure_reason: str | None
    block_errors_m: list[float]
    slip_max_m: float
    blocks_lost: int
    makespan_s: float | None
    solve_ms_median: float
    solve_ms_p95: float
    solve_ms_push_median: float | None
    solve_ms: list[float] = field(default_factory=list, repr=False)  # a sample of calls (for pooled percentiles)
    avoidance: bool = True  # the NMPCs' collision constraints on (False: --trust-plan)
    d_safe: float | None = None  # m: the NMPCs' distance between body centres (None: their default, 0.6)


def run_record(
    row: Mapping[str, Any], scenario_name: str, block_ids: Sequence[str], assumed_mu: float, clip: float | None
) -> PushTrialRecord:
    """The :class:`PushTrialRecord` of a stored trial of a cell (``block_ids``: the scenario's, in its order) in a
    comparison with ``assumed_mu`` and ``clip`` (recorded whether or not its controller was told them)."""
    o = row["overrides"]
    options = o.get("controller_options", {})
    m = row["study_metrics"]
    nan = lambda x: math.nan if x is None else float(x)  # noqa: E731
    steer = o.get("plan_steer")
    return PushTrialRecord(
        scenario=scenario_name,
        controller=o["controller"],
        sim=row["plant"],
        sim_mu=float(o["sim_mu"]),
        assumed_mu=assumed_mu,
        clip=clip,
        plan_steer=(PlannerConfig() if steer is None else PlannerConfig(steer_push=steer)).push_steer,
        seed=int(row["seed"]),
        success=bool(row["success"]),
        failure_reason=row["failure_reason"],
        block_errors_m=[float(row["block_errors_m"][b]) for b in block_ids if b in row["block_errors_m"]],
        slip_max_m=float(m["slip_max_m"]),
        blocks_lost=int(m["blocks_lost"]),
        makespan_s=row["makespan_s"],
        solve_ms_median=nan(m["solve_ms_median"]),
        solve_ms_p95=nan(m["solve_ms_p95"]),
        solve_ms_push_median=m["solve_ms_push_median"],
        solve_ms=[float(x) for x in m["solve_ms"]],
        avoidance=options.get("collision", True) is not False,
        d_safe=options.get("d_safe"),
    )


def summarize(runs: Sequence[PushTrialRecord]) -> dict[str, Any]:
    """One row of the comparison: the runs of one cell (controller, sim_mu)."""
    first = runs[0]
    errors = np.array([e for r in runs for e in r.block_errors_m])
    spans = [r.makespan_s for r in runs if r.success and r.makespan_s is not None]
    ms = np.array([x for r in runs for x in r.solve_ms])
    push = [r.solve_ms_push_median for r in runs if r.solve_ms_push_median is not None]
    failures: dict[str, int] = {}
    for r in runs:
        if not r.success:
            failures[r.failure_reason or "unknown"] = failures.get(r.failure_reason or "unknown", 0) + 1
    return {
        "scenario": first.scenario,
        "controller": first.controller,
        "sim": first.sim,
        "sim_mu": first.sim_mu,
        "assumed_mu": first.assumed_mu if "mu" in _options_of(first.controller) else None,
        "clip_rad": first.clip if "push_steer" in _options_of(first.controller) else None,
        "plan_steer_rad": first.plan_steer,
        "avoidance": first.avoidance,
        "d_safe_m": first.d_safe,
        "seeds": len(runs),
        "successes": sum(r.success for r in runs),
        "success_rate": sum(r.success for r in runs) / len(runs),
        "block_error_mean_m": finite_or_none(float(errors.mean())) if errors.size else None,
        "block_error_max_m": finite_or_none(float(errors.max())) if errors.size else None,
        "slip_max_m": max(r.slip_max_m for r in runs),
        "blocks_lost": sum(r.blocks_lost for r in runs),
        "makespan_mean_s": float(np.mean(spans)) if spans else None,
        "solve_ms_median": finite_or_none(float(np.median(ms))) if ms.size else None,
        "solve_ms_p95": finite_or_none(float(np.percentile(ms, 95))) if ms.size else None,
        "solve_ms_push_median": float(np.median(push)) if push else None,
        "failures": failures,
    }


def load_runs(path: Path) -> list[PushTrialRecord]:
    """The records of a ``--runs`` file; a torn last line (killed while writing) is ignored."""
    out: list[PushTrialRecord] = []
    if not path.exists():
        return out
    lines = path.read_text().splitlines()
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            out.append(PushTrialRecord(**json.loads(line)))
        except (json.JSONDecodeError, TypeError) as exc:
            if n == len(lines):
                break
            raise FieldError("--runs", f"{path} line {n} is not a compare-push record ({exc})") from None
    return out


def _open_runs(path: Path) -> IO[str]:
    """``path`` opened for appending records, a torn last line (killed while writing) cut off first."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.exists():
        data = path.read_bytes()
        if data and not data.endswith(b"\n"):
            with path.open("r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)
    return path.open("a")


def compare_push(
    scenario: str,
    controllers: Sequence[str],
    sim_mus: Sequence[float],
    assumed_mu: float,
    seeds: int,
    db: str,
    sim: str = "kinematic",
    clip: float | None = None,
    plan_steer: float | None = None,
    runs_path: Path | None = None,
    on_trial: Callable[[PushTrialRecord, bool], None] | None = None,
    avoidance: bool = True,
    d_safe: float | None = None,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    solver: str | None = None,
) -> tuple[list[dict[str, Any]], list[PushTrialRecord]]:
    """Run every (seed, sim_mu, controller) trial of ``scenario`` (a built-in name or a scenario file) not yet in
    the store at ``db``; returns (one summary row per cell, friction-major; every run, seed-major).

    ``on_trial(run, reused)`` for each trial: first for those found in the store, then as trials finish.
    ``runs_path``: also append each trial run now to this JSON-lines file (:class:`PushTrialRecord` records).
    ``avoidance=False``: the NMPCs without their collision constraints (they trust the plan's separation, as the
    sampling MPC with the paper's weights in effect does); ``d_safe``: their distance between body centres
    instead of 0.6 m; ``solver``: the NMPCs' NLP solver (None: their default)."""
    from pushr.models.scenario_io import load_scenario

    loaded = load_scenario(scenario)
    block_ids = [b.id for b in loaded.blocks]
    todo = cells(controllers, sim_mus, assumed_mu, clip, plan_steer, avoidance, d_safe, solver)
    configs = [c.config(scenario, sim, seeds) for c in todo]
    record = lambda row: run_record(row, loaded.name, block_ids, assumed_mu, clip)  # noqa: E731
    out = _open_runs(runs_path) if runs_path is not None else None

    def stored(row: dict[str, Any]) -> None:
        run = record(row)
        if out is not None:
            out.write(json.dumps(asdict(run), allow_nan=True) + "\n")
            out.flush()
            os.fsync(out.fileno())
        if on_trial is not None:
            on_trial(run, False)

    def found(row: dict[str, Any]) -> None:
        if on_trial is not None:
            on_trial(record(row), True)

    try:
        run_experiments(configs, db, None, workers, backend, ray_address, False, on_row=stored, on_done=found)
    finally:
        if out is not None:
            out.close()
    rows, runs = [], []
    with ResultsStore(db) as store:
        for cfg in configs:
            mine = [
                record(r)
                for r in store.rows(cfg.config_hash)
                if r["scenario"] == scenario and r["system"] == SYSTEM and r["plant"] == sim and r["seed"] < seeds
            ]
            runs += mine
            rows.append(summarize(mine))
    runs.sort(key=lambda r: r.seed)
    return rows, runs


__all__ = [
    "PUSH_CONTROLLERS",
    "Cell",
    "PushTrialRecord",
    "cells",
    "check_controllers",
    "compare_push",
    "controller_options",
    "load_runs",
    "run_record",
    "summarize",
]
