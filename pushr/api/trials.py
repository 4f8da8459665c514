"""One simulated trial: perturb the starts, assign, plan, execute in a plant, measure (``pushr run``).

:func:`run_trial` is the call; :func:`trial_setup` checks every argument without running anything (what the
command line does before it checks its output paths), and :meth:`TrialSetup.run` runs it.  The result, a
:class:`TrialRun`, has the metrics ``pushr run --json`` prints (:attr:`TrialRun.metrics`), the log ``--log``
writes as a pandas DataFrame (:attr:`TrialRun.log`; columns in :mod:`pushr.metrics.trial_log`) and the pictures.
Units: m, s, rad; world frame (docs/conventions.md); what a trial is: docs/simulation.md.
"""

from __future__ import annotations

import json
import numbers
import os
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pushr.api.scenarios import load_scenario
from pushr.util.errors import FieldError

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from pushr.models.scenario import Scenario
    from pushr.sim.faults import Fault
    from pushr.trial.run import TrialConfig, TrialResult
    from pushr.trial.systems import System


def _with_assignment(system: System, assignment: str | None, scenario: Scenario) -> System:
    """``system`` with its task assignment replaced by ``assignment`` (None: its own); ``fixed`` needs the
    scenario's fixed assignment."""
    if assignment is None:
        return system
    if assignment not in ("ecbs-ta", "manual", "fixed"):
        raise FieldError("assignment", f"unknown assignment {assignment!r}; choose from ecbs-ta, manual, fixed")
    if assignment == "fixed" and scenario.assignment is None:
        raise FieldError("assignment", f"scenario '{scenario.name}' has no fixed assignment")
    return replace(system, name=f"{system.name}-{assignment}", assignment=assignment)


def _check_sim(sim: str, gui: bool, video: str | os.PathLike[str] | None) -> None:
    from pushr.trial.run import SIMS

    if sim not in SIMS:
        raise FieldError("sim", f"unknown simulator {sim!r}; choose from {', '.join(SIMS)}")
    if sim == "pybullet":
        try:
            import pushr.sim.pybullet_plant  # noqa: F401
        except ImportError as exc:
            raise FieldError("sim", f"the pybullet simulator is not available: {exc}") from None
        if video and shutil.which("ffmpeg") is None:
            raise FieldError("video", "ffmpeg is not installed (apt-get install ffmpeg), so no video can be made")
    else:
        for name, given in (("gui", gui), ("video", video)):
            if given:
                raise FieldError(name, "only with --sim pybullet")


@dataclass(frozen=True)
class TrialSetup:
    """A checked trial, not yet run: the scenario, the system (with any controller or assignment replaced) and
    the trial config.  :meth:`run` runs it."""

    scenario: Scenario
    system: System
    config: TrialConfig

    def run(self) -> TrialRun:
        """Run the trial; a failed trial (a collision, a lost block, no plan) is a result, not an error."""
        from pushr.trial.run import run_trial as _run

        return TrialRun(_run(self.scenario, self.system, self.config))


def trial_setup(
    scenario: str | os.PathLike[str] | Scenario,
    system: str = "pushr",
    *,
    sim: str = "kinematic",
    seed: int = 0,
    controller: str | None = None,
    options: Mapping[str, Any] | None = None,
    assignment: str | None = None,
    time_limit: float | None = None,
    mu: float | None = None,
    faults: str | Sequence[str | Fault] = (),
    recovery: bool = True,
    gui: bool = False,
    video: str | os.PathLike[str] | None = None,
) -> TrialSetup:
    """Check a trial's arguments (those of :func:`run_trial`) and build it, running nothing; a ``FieldError`` on
    the first argument at fault."""
    from pushr.control.factory import check_options
    from pushr.sim.blocks import BlockPhysics
    from pushr.sim.faults import Fault as _Fault
    from pushr.sim.faults import check_faults, parse_fault
    from pushr.trial.run import TrialConfig
    from pushr.trial.systems import get_system

    loaded = load_scenario(scenario)
    chosen = _with_assignment(get_system(system, controller), assignment, loaded)
    given = dict(options or {})
    check_options(chosen.controller, given, "options")  # before planning (bounds from the car: when built)
    _check_sim(sim, gui, video)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise FieldError("seed", f"expected an integer, got {seed!r}")
    if seed < 0:
        raise FieldError("seed", f"must be >= 0, got {seed}")
    if time_limit is not None and not time_limit > 0:
        raise FieldError("time_limit", f"must be > 0 s, got {time_limit:g}")
    if mu is not None and not mu > 0:
        raise FieldError("mu", f"must be > 0, got {mu:g}")
    given_faults = [faults] if isinstance(faults, str) else list(faults)  # one fault given alone
    parsed = tuple(f if isinstance(f, _Fault) else parse_fault(f, "faults") for f in given_faults)
    check_faults(parsed, loaded.robot_ids, loaded.block_ids, "faults")
    if video is not None:
        from pushr.util.atomic import check_writable

        if Path(video).suffix.lower() != ".mp4":
            raise FieldError("video", f"expected a .mp4 file, got '{Path(video).name}'")
        check_writable(video, "video")
    config = TrialConfig(
        sim=sim,
        seed=int(seed),
        time_limit=time_limit,
        block_physics=None if mu is None else BlockPhysics(mu=mu),  # None: the simulator's default
        controller_options=given or None,
        gui=gui,
        video=None if video is None else os.fspath(video),  # the pybullet plant writes it atomically
        recovery=recovery,
        faults=parsed,
    )
    return TrialSetup(loaded, chosen, config)


def run_trial(
    scenario: str | os.PathLike[str] | Scenario,
    system: str = "pushr",
    *,
    sim: str = "kinematic",
    seed: int = 0,
    controller: str | None = None,
    options: Mapping[str, Any] | None = None,
    assignment: str | None = None,
    time_limit: float | None = None,
    mu: float | None = None,
    faults: str | Sequence[str | Fault] = (),
    recovery: bool = True,
    gui: bool = False,
    video: str | os.PathLike[str] | None = None,
) -> TrialRun:
    """Run one trial (``pushr run``) and measure it.

    ``system``: ``pushr`` (default), ``lc``, ``ta-lc``, ``gp``, ``gp-ca`` or ``pushr-nmpc``
    (:mod:`pushr.trial.systems`); ``sim``: the plant, ``kinematic`` (exact cars, quasistatic blocks) or
    ``pybullet`` (physical cubes); ``seed`` (>= 0): the start perturbation and the plant's noise;
    ``controller``: replaces the system's (``sampling``, ``gp``, ``nmpc``, ``pushing-nmpc``, ``ltv``,
    ``ltv-cvxpy``, ``nhttc``), ``options`` its options (the fields of its params dataclass in
    :mod:`pushr.control.params`, e.g. ``{"d_safe": 0.4}``); ``assignment``: replaces the system's task assignment
    (``ecbs-ta``, ``manual`` or ``fixed``, the scenario's own); ``time_limit``: s of execution (default 2x the
    makespan + 20 s); ``mu``: the simulator's bumper-block friction (default 0.25 kinematic, 0.3 pybullet; the
    planner keeps its own limit); ``faults``: injected faults, ``"KIND[:KEY=VALUE,...]"`` strings (``friction``,
    ``nudge``, ``stop``, ``dropout``, ``delay``; docs/simulation.md) or :class:`~pushr.sim.faults.Fault`\\ s;
    ``recovery``: the supervisor repairs the plan when pushing goes wrong (docs/recovery.md); ``gui`` and
    ``video`` (an ``.mp4`` to record): with ``sim="pybullet"`` only.

    A failed trial is a result (``metrics["success"]`` False, ``metrics["failure_reason"]``); bad arguments
    raise ``FieldError`` before anything runs."""
    return trial_setup(
        scenario,
        system,
        sim=sim,
        seed=seed,
        controller=controller,
        options=options,
        assignment=assignment,
        time_limit=time_limit,
        mu=mu,
        faults=faults,
        recovery=recovery,
        gui=gui,
        video=video,
    ).run()


@dataclass(frozen=True)
class TrialRun:
    """What one trial gave: :attr:`metrics` (the ``pushr run --json`` record), :attr:`log` (the ``--log`` table),
    the pictures, and ``result``, the full :class:`~pushr.trial.run.TrialResult` (plans, repairs, the raw
    :class:`~pushr.sim.executor.TrialLog`)."""

    result: TrialResult = field(repr=False)

    @property
    def success(self) -> bool:
        """Every block delivered within the goal tolerance, nothing collided, within the time limit."""
        return bool(self.result.success)

    @property
    def metrics(self) -> dict[str, Any]:
        """The trial's outcome and measurements, keyed as ``pushr run --json`` prints them (without
        ``outputs``): ``success``, ``failure_reason``, ``makespan_s``, ``min_distance_m``, ``block_errors_m``
        (block id -> m), ``tracking_error_m`` (robot id -> m), ``planning_s``, ``wall_s``, the repairs, the
        faults and more (docs/simulation.md)."""
        return self.result.summary()

    @cached_property
    def log(self) -> pd.DataFrame:
        """The trial's log, one row per control period and robot or block (and one per repair): columns ``t`` (s),
        ``entity``, ``id``, ``x``, ``y`` (m), ``yaw`` (rad), ``v_cmd`` (m/s), ``steer_cmd`` (rad), ``solve_ms``,
        ``contact`` (:mod:`pushr.metrics.trial_log`); no rows for a trial that never ran."""
        from pushr.metrics.trial_log import empty_trial_log_frame, trial_log_frame

        if self.result.log is None:
            return empty_trial_log_frame()
        return trial_log_frame(self.result.log, self.result.perturbed.block_ids)

    def to_json(self) -> str:
        """:attr:`metrics` as strict JSON (no NaN), two-space indent."""
        return json.dumps(self.metrics, indent=2, allow_nan=False)

    def write_log(self, path: str | os.PathLike[str]) -> Path:
        """Write :attr:`log` to ``path`` (``.parquet`` or ``.csv``) atomically; returns the path."""
        from pushr.metrics.trial_log import write_trial_log

        return write_trial_log(self.result.log, self.result.perturbed.block_ids, path, field="path")

    def write_mcap(self, path: str | os.PathLike[str]) -> Path:
        """Write the trial as an MCAP file with Foxglove's schemas (``.mcap``; docs/foxglove.md) atomically;
        returns the path."""
        from pushr.metrics.mcap_log import write_trial_mcap
        from pushr.trial.recording import trial_recording

        return write_trial_mcap(trial_recording(self.result), path, field="path")

    def figure(self) -> Figure:
        """The trial's picture: planned and executed paths, block traces and final positions, repairs."""
        from pushr.viz.trial import trial_figure

        return trial_figure(self.result)

    def write_picture(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`figure` to ``path`` (``.png``, ``.pdf`` or ``.svg``) atomically; returns the path."""
        from pushr.viz.scene import save_figure

        save_figure(self.figure(), path, field="path")
        return Path(path)

    def write_animation(self, path: str | os.PathLike[str], size: tuple[int, int] | None = None) -> Path:
        """Write the trial replayed in real time as a GIF (``.gif``, 10 frames/s) atomically; ``size``: (width,
        height) in pixels (default 640 px tall, as wide as the arena needs); returns the path."""
        from pushr.viz.trial import trial_animation

        return trial_animation(self.result, path, size=size, field="path")
