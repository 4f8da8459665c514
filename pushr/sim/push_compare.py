"""``pushr mpc compare-push``: the paper's clipped sampling MPC against the pushing-aware NMPC, on whole trials.

Each trial is the PuSHR pipeline (ECBS-TA, CL-CBS, :func:`pushr.trial.run.run_trial`) with the system's controller
swapped, in the kinematic plant (quasistatic blocks) or pybullet, the blocks' friction set to the *simulator's*
``sim_mu`` while the pushing NMPC assumes ``assumed_mu``: ``sim_mu < assumed_mu`` is the model mismatch in which
the NMPC allows turns the real block does not follow.  The sampling MPC's model of the block is its steering clip
while pushing (the plan's push limit, the paper's 0.17 rad, unless ``clip`` sets one): a constant that stands for
a friction of ``D tan(clip) / L`` (0.243 for 0.17 rad and a centred block).

Per seed the plan is made once (perturbed starts, assignment and paths do not depend on the controller) and shared
by every controller and simulator friction.  Per (controller, sim_mu), over seeds: success rate, the blocks'
final errors to their goals (mean and max over blocks and seeds), the block slip along the bumper (the largest
change of a block's lateral offset within one contact, m; a block that slid off reaches ~0.19 m), lost blocks,
the makespan of the successful trials, and the controller's solve time per call (median and 95th percentile over
every call of every robot; and the median of the calls made while that robot pushed a block).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.models.scenario import Scenario
from pushr.planning.model import PlannerConfig
from pushr.sim.blocks import BlockPhysics, lateral_offsets
from pushr.sim.executor import TrialLog
from pushr.util.errors import FieldError

PUSH_CONTROLLERS = "sampling,pushing-nmpc"
AVOIDING = ("nmpc", "pushing-nmpc")  # controllers whose collision constraints --trust-plan switches off


@dataclass(frozen=True)
class PushRun:
    """One trial's figures (a ``--runs`` JSON line)."""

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

    def key(self) -> tuple[Any, ...]:
        return run_key(
            self.scenario,
            self.controller,
            self.sim,
            self.sim_mu,
            self.assumed_mu,
            self.clip,
            self.plan_steer,
            self.seed,
            self.avoidance,
            self.d_safe,
        )


def run_key(
    scenario: str,
    controller: str,
    sim: str,
    sim_mu: float,
    assumed_mu: float,
    clip: float | None,
    plan_steer: float,
    seed: int,
    avoidance: bool = True,
    d_safe: float | None = None,
) -> tuple[Any, ...]:
    """What identifies a trial of the comparison (floats rounded, so a reloaded record matches)."""
    r = lambda x: None if x is None else round(float(x), 9)  # noqa: E731
    # What a controller is not told does not tell its trials apart: the sampling MPC's trial at one assumed mu is
    # the trial at any other (and is reused), the NMPC's at one clip the same at any other.
    assumed = r(assumed_mu) if controller == "pushing-nmpc" else None
    clipped = r(clip) if controller in ("sampling", "gp") else None
    avoid = bool(avoidance) if controller in AVOIDING else True  # only the NMPCs have the switch
    safe = r(d_safe) if controller in AVOIDING and avoid else None
    return (scenario, controller, sim, r(sim_mu), assumed, clipped, r(plan_steer), int(seed), avoid, safe)


def bumper_slip(log: TrialLog) -> float:
    """The largest slip of a block along a bumper within one contact (m): ``max |e(t) - e(t0)|`` over every
    contact episode (consecutive periods with the same pushing robot), ``e`` the block's lateral offset in the
    pushing car's frame.  0 for a trial without contact."""
    contact = log.all_block_contact
    poses, blocks = log.all_poses, log.all_block_poses
    worst = 0.0
    for j in range(contact.shape[1] if contact.ndim == 2 else 0):
        who = contact[:, j]
        k = np.flatnonzero(who >= 0)
        if not len(k):
            continue
        e = lateral_offsets(poses[k, who[k]], blocks[k, j])
        # a new episode where the pusher changes or the previous period had no contact
        new = np.ones(len(k), dtype=bool)
        new[1:] = (np.diff(k) > 1) | (who[k[1:]] != who[k[:-1]])
        episode = np.cumsum(new) - 1
        worst = max(worst, float(np.abs(e - e[new][episode]).max()))
    return worst


def _push_calls(log: TrialLog) -> NDArray[np.bool_]:
    """``(K, n)``: whether robot i was pushing a block during period k."""
    out = np.zeros(log.solve_ms.shape, dtype=bool)
    for j in range(log.block_contact.shape[1] if log.block_contact.ndim == 2 else 0):
        who = log.block_contact[:, j]
        k = np.flatnonzero(who >= 0)
        out[k, who[k]] = True
    return out


SOLVE_SAMPLE = 400  # calls per trial kept for the pooled solve-time percentiles


def run_record(
    result: Any,
    controller: str,
    sim_mu: float,
    assumed_mu: float,
    clip: float | None,
    plan_steer: float,
    avoidance: bool = True,
    d_safe: float | None = None,
) -> PushRun:
    """A :class:`PushRun` from a :class:`pushr.trial.run.TrialResult`."""
    log = result.log
    errors = [float(v) for v in result.block_errors_m.values()]
    if log is not None and log.solve_ms.size:
        ms = log.solve_ms.ravel()
        push = log.solve_ms[_push_calls(log)]
        slip = bumper_slip(log)
        sample = ms[np.linspace(0, ms.size - 1, min(SOLVE_SAMPLE, ms.size)).astype(int)]
        med, p95 = float(np.median(ms)), float(np.percentile(ms, 95))
        push_med = float(np.median(push)) if push.size else None
    else:  # the trial did not run (planning failed)
        sample, slip, med, p95, push_med = np.zeros(0), 0.0, math.nan, math.nan, None
    return PushRun(
        result.scenario,
        controller,
        result.sim,
        sim_mu,
        assumed_mu,
        clip,
        plan_steer,
        result.seed,
        bool(result.success),
        result.failure_reason,
        errors,
        float(slip),
        sum(1 for e in result.block_events if e.kind == "lost"),
        result.makespan_s,
        med,
        p95,
        push_med,
        [float(x) for x in sample],
        bool(avoidance) if controller in AVOIDING else True,
        d_safe if controller in AVOIDING and avoidance else None,
    )


def summarize(runs: Sequence[PushRun]) -> dict[str, Any]:
    """One row of the comparison: the runs of one (controller, sim_mu)."""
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
        "assumed_mu": first.assumed_mu if first.controller == "pushing-nmpc" else None,
        "clip_rad": first.clip if first.controller in ("sampling", "gp") else None,
        "plan_steer_rad": first.plan_steer,
        "avoidance": first.avoidance,
        "d_safe_m": first.d_safe,
        "seeds": len(runs),
        "successes": sum(r.success for r in runs),
        "success_rate": sum(r.success for r in runs) / len(runs),
        "block_error_mean_m": _finite(float(errors.mean())) if errors.size else None,
        "block_error_max_m": _finite(float(errors.max())) if errors.size else None,
        "slip_max_m": max(r.slip_max_m for r in runs),
        "blocks_lost": sum(r.blocks_lost for r in runs),
        "makespan_mean_s": float(np.mean(spans)) if spans else None,
        "solve_ms_median": _finite(float(np.median(ms))) if ms.size else None,
        "solve_ms_p95": _finite(float(np.percentile(ms, 95))) if ms.size else None,
        "solve_ms_push_median": float(np.median(push)) if push else None,
        "failures": failures,
    }


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def controller_options(
    controller: str, assumed_mu: float, clip: float | None, avoidance: bool = True, d_safe: float | None = None
) -> dict[str, Any]:
    """What each controller is told about the block (the NMPC its friction, the sampling MPC its clip) and
    whether the NMPCs keep their collision constraints."""
    out: dict[str, Any] = {}
    if controller == "pushing-nmpc":
        out["mu"] = assumed_mu
    if controller in ("sampling", "gp") and clip is not None:
        out["push_steer"] = clip
    if controller in AVOIDING and not avoidance:
        out["collision"] = False
    elif controller in AVOIDING and d_safe is not None:
        out["d_safe"] = d_safe
    return out


def load_runs(path: Path) -> dict[tuple[Any, ...], PushRun]:
    """The records of an earlier (maybe interrupted) run file, by key; a torn last line is ignored."""
    out: dict[tuple[Any, ...], PushRun] = {}
    if not path.exists():
        return out
    lines = path.read_text().splitlines()
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            run = PushRun(**json.loads(line))
        except (json.JSONDecodeError, TypeError) as exc:
            if n == len(lines):
                break  # interrupted while writing: that trial runs again
            raise FieldError("--runs", f"{path} line {n} is not a compare-push record ({exc})") from None
        out[run.key()] = run
    return out


def compare_push(
    scenario: Scenario,
    controllers: Sequence[str],
    sim_mus: Sequence[float],
    assumed_mu: float,
    seeds: Iterable[int],
    sim: str = "kinematic",
    clip: float | None = None,
    plan_steer: float | None = None,
    runs_path: Path | None = None,
    on_trial: Callable[[PushRun, bool], None] | None = None,
    avoidance: bool = True,
    d_safe: float | None = None,
) -> tuple[list[dict[str, Any]], list[PushRun]]:
    """Run every (seed, controller, sim_mu) trial; returns (one summary row per controller and sim_mu, the runs).

    ``runs_path``: a JSON-lines file of per-trial records, appended as trials finish; trials already in it (same
    scenario, controller, simulator, frictions, clip, plan steering and seed) are taken from it instead of run,
    so an interrupted comparison resumes.  ``on_trial(run, reused)`` after each trial.  ``avoidance=False``: the
    NMPCs without their collision constraints (they trust the plan's separation, as the sampling MPC with the
    paper's weights in effect does); ``d_safe``: their distance between body centres instead of 0.6 m."""
    from pushr.trial.run import TrialConfig, prepare_trial, run_trial
    from pushr.trial.systems import get_system

    car_planner = PlannerConfig() if plan_steer is None else PlannerConfig(steer_push=plan_steer)
    steer = car_planner.push_steer
    done = load_runs(runs_path) if runs_path is not None else {}
    runs: list[PushRun] = []
    out = None
    if runs_path is not None:
        runs_path.parent.mkdir(parents=True, exist_ok=True)
        out = runs_path.open("a")
    try:
        for seed in seeds:
            prepared = None
            for mu in sim_mus:
                for name in controllers:
                    key = run_key(scenario.name, name, sim, mu, assumed_mu, clip, steer, seed, avoidance, d_safe)
                    if key in done:
                        run = done[key]
                        runs.append(run)
                        if on_trial is not None:
                            on_trial(run, True)
                        continue
                    system = get_system("pushr", name)
                    config = TrialConfig(
                        sim=sim,
                        seed=seed,
                        block_physics=BlockPhysics(mu=mu),
                        planner=car_planner,
                        controller_options=controller_options(name, assumed_mu, clip, avoidance, d_safe),
                    )
                    if prepared is None:
                        prepared = prepare_trial(scenario, system, config)
                    result = run_trial(scenario, system, config, prepared)
                    run = run_record(result, name, mu, assumed_mu, clip, steer, avoidance, d_safe)
                    runs.append(run)
                    if out is not None:
                        out.write(json.dumps(asdict(run), allow_nan=True) + "\n")
                        out.flush()
                        os.fsync(out.fileno())
                    if on_trial is not None:
                        on_trial(run, False)
    finally:
        if out is not None:
            out.close()
    groups: dict[tuple[str, float], list[PushRun]] = {}
    for run in runs:
        groups.setdefault((run.controller, run.sim_mu), []).append(run)
    rows = [summarize(groups[(name, mu)]) for mu in sim_mus for name in controllers if (name, mu) in groups]
    return rows, runs


__all__ = [
    "PUSH_CONTROLLERS",
    "PushRun",
    "bumper_slip",
    "compare_push",
    "load_runs",
    "run_key",
    "run_record",
    "summarize",
]
