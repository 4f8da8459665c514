"""Experiment configs (``pushr-experiment/1`` YAML): which systems, scenarios, plant, trials, seeds and overrides.

.. code-block:: yaml

    format: pushr-experiment/1
    name: ablation
    description: the paper's ablation
    systems: [lc, ta-lc, gp, gp-ca, pushr, pushr-nmpc]
    scenarios: [S2.a, S2.b, S3.a, S3.b, S3.c, S4.a, S4.b, S4.c]
    plant: kinematic          # or pybullet
    trials: 100               # per (system, scenario): seeds first_seed .. first_seed + trials - 1
    first_seed: 0
    overrides:                # all optional; the defaults are the trial defaults (docs/simulation.md)
      sim_mu: 0.25            # the simulator's bumper-block friction (default: the plant's)
      planner_mu: 0.25        # derive the planner's pushing limit from this mu (default: the paper's 0.17 rad)
      start_noise: 0.05       # m
      noise_scale: 1.0        # x the plant's default noise (0: a perfect plant)
      delay_steps: 1
      time_limit: null        # s; default 2x the makespan + 20 s
      planning_time_limit: 60 # s
      weights: {a_cte: 200, a_time: 20, a_col: 15}   # the sampling MPC's cost weights
      controller: pushing-nmpc  # the systems' controller swapped for this one (default: each system's own)
      controller_options: {mu: 0.25, d_safe: 0.4}   # its options (its params dataclass, pushr.control.params)
      plan_steer: 0.17        # rad: the planner's pushing steering limit (default the paper's 0.17)
      settle_s: 3.0           # s run past the makespan (study: tracking)
      hold: {car2: 6.0}       # s each robot is held stopped at the start (study: tracking)
      faults: ["stop:duration=5"]  # faults injected into every trial (pushr.sim.faults: KIND[:KEY=VALUE,...])
      recovery: true          # the supervisor repairs the plan when pushing goes wrong (default true)
    cases:                    # optional: the config runs once per case, its overrides patched over overrides
      - {name: stop, overrides: {faults: ["stop"]}}
      - {name: stop-no-recovery, plant: pybullet, overrides: {faults: ["stop"], recovery: false}}
    grid:                     # optional: a case per combination of these values (times each of cases, if any)
      plant: [kinematic, pybullet]
      sim_mu: [0.15, 0.25, 0.6]

``study`` (optional): ``trial`` (default: whole trials of the pipeline), ``push`` (the same trials, storing the
pushing figures of ``pushr mpc compare-push`` as well) or ``tracking`` (``pushr mpc compare``: one controller
per robot on the scenario's nominal plan, no blocks; ``systems: [tracking]``, ``overrides.controller`` needed).
:mod:`experiments.studies` defines what each records.

A trial is identified by (config hash, scenario, system, plant, seed). The config hash covers what changes a
trial's outcome -- the plant, the overrides and the study -- and not the lists of systems and scenarios, the
number of trials or the name: the quick ablation's trials are the first five of the full one's, and extending a
run with more trials or systems resumes it.  Overrides at their defaults that were added after the first
release (``controller`` ... ``plan_sha``, ``faults``) and the ``trial`` study are left out of the hash, so the
hashes of the stores written before are unchanged.  ``recovery`` is left out when false: every trial stored
before it existed ran without recovery (the paper configs ``ablation`` and ``ablation-quick`` set it false, so
their hash is the first release's); at its default (true) it is in the hash.

``cases`` (optional): a list of ``{name, overrides}``; each case's overrides are its patch merged over the
config's ``overrides`` (key by key: a key the patch sets replaces the config's), and each case is a config of
its own (:meth:`ExperimentConfig.expand`): its own config hash, so its own trials in the store, and its name on
its trial specs (``TrialSpec.case``) and on the tables of ``pushr experiment tables --config`` (by config hash:
the store's rows are keyed by it).  Case names are unique; two cases of the same settings are an error.  A
case may set its own ``plant`` (the config's ``plant`` is then its default, and may be left out when every
case sets one).  A config without ``cases`` is one config, as before.

``grid`` (optional): a mapping of ``plant`` or override keys to lists of values, each value checked on its own
(``grid.sim_mu[2]: must be > 0``); its cases are every combination, the first key varying slowest, each named by
its values (``plant=kinematic,sim_mu=0.15``), its patch the combination.  With ``cases`` too, every case runs at
every combination (named ``CASE,plant=...``; a key both set is an error).  A grid is only a shorter way to write
cases: each is the config its settings patch to, with that config's hash.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from pushr.util.errors import FieldError
from pushr.util.strict_yaml import check_keys, integer, load_yaml, mapping, number, sequence, text

FORMAT = "pushr-experiment/1"
PLANTS = ("kinematic", "pybullet")
STUDIES = ("trial", "push", "tracking")  # experiments.studies: what a trial runs and records
TRACKING = "tracking"  # the one "system" of a tracking study: the plan tracked by overrides.controller
WEIGHT_KEYS = ("a_cte", "a_time", "a_col")  # the sampling MPC's cost weights an override may set
CONFIG_DIR = Path(__file__).parent / "configs"


class ConfigError(FieldError):
    """A bad experiment config (one line: field and problem; exit code 2)."""


@dataclass(frozen=True)
class Overrides:
    """Changes to the trial defaults (None: the default)."""

    sim_mu: float | None = None
    planner_mu: float | None = None
    start_noise: float = 0.05
    noise_scale: float = 1.0
    delay_steps: int = 1
    time_limit: float | None = None
    planning_time_limit: float = 60.0
    weights: dict[str, float] = field(default_factory=dict)
    # Added later: left out of as_dict (so of the hash and the stored row) while at their defaults.
    controller: str | None = None  # the systems' controller swapped for this one (pushr.control.factory name)
    controller_options: dict[str, Any] = field(default_factory=dict)  # its options (pushr.control.params)
    plan_steer: float | None = None  # rad: the planner's pushing steering limit (default PlannerConfig's)
    settle_s: float = 3.0  # s: a tracking trial runs this long past the plan's makespan
    hold: dict[str, float] = field(default_factory=dict)  # s: robots held stopped at the start (tracking)
    plan_sha: str | None = None  # a tracking trial's given plan (None: the scenario's nominal plan)
    faults: tuple[str, ...] = ()  # faults injected into every trial (pushr.sim.faults syntax, KIND[:KEY=VALUE,...])
    recovery: bool = True  # the supervisor repairs the plan (False: open loop, as every store before it recorded)

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        for name, default in LATER_DEFAULTS.items():
            if out[name] == default:
                del out[name]
        if not self.recovery:  # what every trial stored before the field existed ran with
            del out["recovery"]
        if "faults" in out:
            out["faults"] = list(out["faults"])  # as JSON has it: a stored row's overrides compare equal
        return out


LATER_DEFAULTS: dict[str, Any] = {
    "controller": None,
    "controller_options": {},
    "plan_steer": None,
    "settle_s": 3.0,
    "hold": {},
    "plan_sha": None,
    "faults": (),
}


@dataclass(frozen=True)
class TrialSpec:
    """One trial to run: where the results store keys it, and what it needs (``plan``: a tracking trial's
    plan document, ``pushr-plan/1``, when given rather than planned; not part of the key: ``plan_sha`` is)."""

    config_hash: str
    scenario: str
    system: str
    plant: str
    seed: int
    overrides: Overrides
    study: str = "trial"
    plan: Any = field(default=None, compare=False, repr=False)
    case: str = field(default="", compare=False)  # the config's case it belongs to ("": a config without cases)

    @property
    def key(self) -> tuple[str, str, str, str, int]:
        return (self.config_hash, self.scenario, self.system, self.plant, self.seed)


@dataclass(frozen=True)
class Case:
    """One case of a config (module docstring): its name, its overrides (the patch merged over the config's) and
    its plant (None: the config's)."""

    name: str
    overrides: Overrides
    plant: str | None = None


@dataclass(frozen=True)
class ExperimentConfig:
    name: str
    systems: tuple[str, ...]
    scenarios: tuple[str, ...]
    plant: str
    trials: int
    first_seed: int = 0
    overrides: Overrides = field(default_factory=Overrides)
    description: str = ""
    study: str = "trial"
    plan: Any = field(default=None, compare=False, repr=False)  # a tracking study's given plan (TrialSpec.plan)
    cases: tuple[Case, ...] = ()  # none: one config; else one config per case (expand)
    case: str = ""  # the case this config is (expand), "" for a config without cases
    grid: tuple[str, ...] = ()  # the keys of its grid, in order (none: no grid): the fields a study sweeps

    def expand(self) -> list[ExperimentConfig]:
        """The configs this one runs as: itself without cases, else one per case (its name ``NAME/CASE``, its
        overrides and plant the case's, ``case`` its name)."""
        if not self.cases:
            return [self]
        return [
            replace(
                self,
                name=f"{self.name}/{c.name}",
                overrides=c.overrides,
                plant=c.plant or self.plant,
                cases=(),
                grid=(),
                case=c.name,
            )
            for c in self.cases
        ]

    @property
    def config_hashes(self) -> tuple[str, ...]:
        """The config hash of each config it runs as (:meth:`expand`)."""
        return tuple(c.config_hash for c in self.expand())

    @property
    def config_hash(self) -> str:
        """sha256 (first 16 hex digits) of the canonical JSON of the plant, the overrides and the study (the
        ``trial`` study left out: the hashes of the first release).  A config with cases has one per case
        (:attr:`config_hashes`)."""
        if self.cases:
            raise ValueError(f"config {self.name!r} has cases: one config hash per case (config_hashes)")
        doc: dict[str, Any] = {"plant": self.plant, "overrides": self.overrides.as_dict()}
        if self.study != "trial":
            doc["study"] = self.study
        blob = json.dumps(doc, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def subset(self, systems: Sequence[str] | None = None, scenarios: Sequence[str] | None = None) -> ExperimentConfig:
        """The same config restricted to some of its systems and scenarios (``--systems``, ``--scenarios``).

        The config hash is unchanged (it covers the plant and the overrides only), so the trials of a subset are
        the whole config's: a later run of the whole config finds them done.
        """
        picked = {}
        for flag, wanted, have in (("--systems", systems, self.systems), ("--scenarios", scenarios, self.scenarios)):
            if wanted is None:
                picked[flag] = have
                continue
            unknown = [w for w in wanted if w not in have]
            if unknown or not wanted:
                raise ConfigError(
                    flag, f"{', '.join(unknown) or 'nothing'} not in config {self.name!r} (it has: {', '.join(have)})"
                )
            picked[flag] = tuple(w for w in have if w in wanted)  # the config's order
        return replace(self, systems=picked["--systems"], scenarios=picked["--scenarios"])

    def trial_specs(self, trials: int | None = None) -> list[TrialSpec]:
        """Every trial, seed-major (so an interrupted run has covered every cell a little), then case, scenario,
        system."""
        n = self.trials if trials is None else trials
        cases = [(c.config_hash, c) for c in self.expand()]
        return [
            TrialSpec(h, scenario, system, c.plant, seed, c.overrides, self.study, self.plan, c.case)
            for seed in range(self.first_seed, self.first_seed + n)
            for h, c in cases
            for scenario in self.scenarios
            for system in self.systems
        ]


OVERRIDE_KEYS = (  # the keys a config's overrides may set (plan_sha: set by the tracking study, not by a file)
    "sim_mu",
    "planner_mu",
    "start_noise",
    "noise_scale",
    "delay_steps",
    "time_limit",
    "planning_time_limit",
    "weights",
    "controller",
    "controller_options",
    "plan_steer",
    "settle_s",
    "hold",
    "faults",
    "recovery",
)


def _overrides(data: Any, where: str) -> Overrides:
    if data is None:
        return Overrides()
    m = mapping(data, where, ConfigError)
    check_keys(m, where, optional=OVERRIDE_KEYS, error=ConfigError)
    out: dict[str, Any] = {}
    for name in ("sim_mu", "planner_mu", "time_limit", "plan_steer"):
        if m.get(name) is not None:
            value = number(m[name], f"{where}.{name}", ConfigError)
            if value <= 0:
                raise ConfigError(f"{where}.{name}", f"must be > 0, got {value:g}")
            out[name] = value
    for name in ("start_noise", "noise_scale", "settle_s"):
        if name in m:
            value = number(m[name], f"{where}.{name}", ConfigError)
            if value < 0:
                raise ConfigError(f"{where}.{name}", f"must be >= 0, got {value:g}")
            out[name] = value
    if "planning_time_limit" in m:
        value = number(m["planning_time_limit"], f"{where}.planning_time_limit", ConfigError)
        if value <= 0:
            raise ConfigError(f"{where}.planning_time_limit", f"must be > 0, got {value:g}")
        out["planning_time_limit"] = value
    if "delay_steps" in m:
        out["delay_steps"] = integer(m["delay_steps"], f"{where}.delay_steps", ConfigError, minimum=0)
    if m.get("weights") is not None:
        w = mapping(m["weights"], f"{where}.weights", ConfigError)
        check_keys(w, f"{where}.weights", optional=WEIGHT_KEYS, error=ConfigError)
        weights = {}
        for k, v in w.items():
            value = number(v, f"{where}.weights.{k}", ConfigError)
            if value < 0 or not math.isfinite(value):
                raise ConfigError(f"{where}.weights.{k}", f"must be a finite number >= 0, got {value:g}")
            weights[str(k)] = value
        out["weights"] = weights
    if m.get("controller") is not None:
        from pushr.control.factory import CONTROLLERS

        name = text(m["controller"], f"{where}.controller", ConfigError)
        if name not in CONTROLLERS:
            raise ConfigError(
                f"{where}.controller", f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}"
            )
        out["controller"] = name
    if m.get("controller_options") is not None:
        # checked where the controller is built (make_controller: a one-line error naming options.KEY)
        options = mapping(m["controller_options"], f"{where}.controller_options", ConfigError)
        out["controller_options"] = {str(k): v for k, v in options.items()}
    if m.get("hold") is not None:
        hold = {}
        for robot, v in mapping(m["hold"], f"{where}.hold", ConfigError).items():
            value = number(v, f"{where}.hold.{robot}", ConfigError)
            if value < 0:
                raise ConfigError(f"{where}.hold.{robot}", f"must be >= 0 s, got {value:g}")
            hold[str(robot)] = value
        out["hold"] = hold
    if m.get("faults") is not None:
        from pushr.sim.faults import parse_fault

        faults = []
        for i, f in enumerate(sequence(m["faults"], f"{where}.faults", ConfigError)):
            try:  # checked now (ids: when the trial's scenario is known); kept in the canonical text the hash covers
                faults.append(str(parse_fault(text(f, f"{where}.faults[{i}]", ConfigError), f"{where}.faults[{i}]")))
            except ConfigError:
                raise
            except FieldError as exc:
                raise ConfigError(exc.field, exc.problem) from None
        out["faults"] = tuple(faults)
    if "recovery" in m:
        if not isinstance(m["recovery"], bool):
            raise ConfigError(f"{where}.recovery", f"expected true or false, got {m['recovery']!r}")
        out["recovery"] = m["recovery"]
    return Overrides(**out)


def _plant(value: Any, where: str) -> str:
    plant = text(value, where, ConfigError)
    if plant not in PLANTS:
        raise ConfigError(where, f"unknown plant {plant!r}; choose from {', '.join(PLANTS)}")
    return plant


def _grid(data: Any) -> list[tuple[str, dict[str, Any]]]:
    """The ``grid``'s points: (name, patch) for every combination of its values, the first key varying slowest;
    each value checked on its own (a one-line error naming ``grid.KEY[i]``)."""
    m = mapping(data, "grid", ConfigError)
    if not m:
        raise ConfigError("grid", "must not be empty (leave it out for no grid)")
    check_keys(m, "grid", optional=("plant", *OVERRIDE_KEYS), error=ConfigError)
    axes: list[list[tuple[str, Any]]] = []
    for key, values in m.items():
        items = sequence(values, f"grid.{key}", ConfigError)
        if not items:
            raise ConfigError(f"grid.{key}", "must list at least one value")
        labels: list[str] = []
        for i, value in enumerate(items):
            where = f"grid.{key}[{i}]"
            if key == "plant":
                _plant(value, where)
            else:
                try:
                    _overrides({key: value}, "grid")
                except ConfigError as exc:  # named at the value: grid.KEY[i], and below it (grid.weights[0].a_x)
                    raise ConfigError(where + exc.field.removeprefix(f"grid.{key}"), exc.problem) from None
            label = _label(value)
            if label in labels:
                raise ConfigError(where, f"{label} is listed twice")
            labels.append(label)
        axes.append([(f"{key}={label}", value) for label, value in zip(labels, items, strict=True)])
    keys = list(m)
    return [
        (",".join(name for name, _ in point), {k: v for k, (_, v) in zip(keys, point, strict=True)})
        for point in itertools.product(*axes)
    ]


def _label(value: Any) -> str:
    """A grid value as it appears in a case's name: a number as ``%g``, text as it is, else compact JSON."""
    if isinstance(value, float | int) and not isinstance(value, bool):
        return f"{value:g}"
    if isinstance(value, str):
        return value
    return json.dumps(value, separators=(",", ":"), sort_keys=True)


def _cases(data: Any, base: Any, grid: Any = None, plant: str | None = None) -> tuple[Case, ...]:
    """The ``cases`` list, times the ``grid``'s points: each case's overrides are its patch (and the grid point's)
    merged over the config's (``base``); its plant the grid point's, the case's, or the config's (``plant``)."""
    if data is None and grid is None:
        return ()
    listed: list[tuple[str, str | None, dict[str, Any], str]] = []  # (name, plant, patch, where)
    if data is None:
        listed.append(("", None, {}, "grid"))
    else:
        items = sequence(data, "cases", ConfigError)
        if not items:
            raise ConfigError("cases", "must not be empty (leave it out for one case)")
        for i, item in enumerate(items):
            where = f"cases[{i}]"
            m = mapping(item, where, ConfigError)
            check_keys(m, where, required=("name",), optional=("plant", "overrides"), error=ConfigError)
            name = text(m["name"], f"{where}.name", ConfigError)
            if not name or "/" in name or name != name.strip():
                raise ConfigError(f"{where}.name", f"expected a name without '/' or surrounding spaces, got {name!r}")
            if any(n == name for n, *_ in listed):
                raise ConfigError(f"{where}.name", f"{name!r} is the name of another case")
            own = None if m.get("plant") is None else _plant(m["plant"], f"{where}.plant")
            raw = m.get("overrides")
            patch = {} if raw is None else dict(mapping(raw, f"{where}.overrides", ConfigError))
            listed.append((name, own, patch, f"{where}.overrides"))
    points = [("", {})] if grid is None else _grid(grid)
    base_map = {} if base is None else dict(mapping(base, "overrides", ConfigError))
    cases: list[Case] = []
    seen: dict[str, str] = {}
    for case_name, case_plant, patch, where in listed:
        for point_name, point in points:
            for key in point:
                if key in patch or (key == "plant" and case_plant is not None):
                    raise ConfigError(f"grid.{key}", f"is set by case {case_name!r} too: set it in one place")
            name = ",".join(n for n in (case_name, point_name) if n)
            if "/" in name:
                raise ConfigError("grid", f"a case's name may not contain '/', got {name!r}")
            where_plant = point.get("plant", case_plant or plant)
            overrides = _overrides(base_map | patch | {k: v for k, v in point.items() if k != "plant"}, where)
            key = json.dumps({"plant": where_plant, "overrides": overrides.as_dict()}, sort_keys=True)  # hashed
            if key in seen:
                raise ConfigError(where, f"the same settings as case {seen[key]!r}")
            seen[key] = name
            cases.append(Case(name, overrides, where_plant))
    return tuple(cases)


def parse_config(data: Any, where: str = "") -> ExperimentConfig:
    """Validate a loaded config document."""
    from pushr.models.scenario_io import builtin_names
    from pushr.trial.systems import SYSTEMS

    m = mapping(data, where or "config", ConfigError)
    check_keys(
        m,
        where,
        required=("format", "name", "systems", "scenarios", "trials"),
        optional=("description", "first_seed", "plant", "overrides", "study", "cases", "grid"),
        error=ConfigError,
    )
    if m["format"] != FORMAT:
        raise ConfigError("format", f"expected {FORMAT!r}, got {m['format']!r}")
    name = text(m["name"], "name", ConfigError)
    study = text(m.get("study", "trial"), "study", ConfigError)
    if study not in STUDIES:
        raise ConfigError("study", f"unknown study {study!r}; choose from {', '.join(STUDIES)}")
    known_systems = (TRACKING,) if study == TRACKING else tuple(SYSTEMS)
    systems = tuple(text(s, f"systems[{i}]", ConfigError) for i, s in enumerate(sequence(m["systems"], "systems")))
    for i, s in enumerate(systems):
        if s not in known_systems:
            raise ConfigError(f"systems[{i}]", f"unknown system {s!r}; choose from {', '.join(known_systems)}")
    scenarios = tuple(
        text(s, f"scenarios[{i}]", ConfigError) for i, s in enumerate(sequence(m["scenarios"], "scenarios"))
    )
    known = builtin_names()
    for i, s in enumerate(scenarios):
        if s not in known and not Path(s).is_file():
            raise ConfigError(f"scenarios[{i}]", f"{s!r} is neither a built-in scenario nor a file")
    for label, items in (("systems", systems), ("scenarios", scenarios)):
        if not items:
            raise ConfigError(label, "must not be empty")
        if len(set(items)) != len(items):
            raise ConfigError(label, "has duplicates")
    given_plant = None if "plant" not in m else _plant(m["plant"], "plant")
    trials = integer(m["trials"], "trials", ConfigError, minimum=1)
    first_seed = integer(m.get("first_seed", 0), "first_seed", ConfigError, minimum=0)
    description = text(m.get("description", ""), "description", ConfigError, single_line=False)
    overrides = _overrides(m.get("overrides"), "overrides")
    cases = _cases(m.get("cases"), m.get("overrides"), m.get("grid"), given_plant)
    plant = given_plant or (cases[0].plant if cases else None)  # optional only where every case sets its own
    if plant is None or (given_plant is None and any(c.plant is None for c in cases)):
        raise ConfigError("plant", "missing required key (it may be left out only when every case sets its plant)")
    for label, o in [("overrides", overrides)] + [(f"cases[{i}].overrides", c.overrides) for i, c in enumerate(cases)]:
        if study == TRACKING and o.controller is None:
            raise ConfigError(f"{label}.controller", "a tracking study needs the controller that tracks the plan")
    grid = tuple(str(k) for k in m["grid"]) if m.get("grid") is not None else ()
    return ExperimentConfig(
        name, systems, scenarios, plant, trials, first_seed, overrides, description, study, cases=cases, grid=grid
    )


def load_config(path_or_name: str) -> ExperimentConfig:
    """A config file, or the name of one under ``experiments/configs`` (``ablation``, ``robustness``, ...)."""
    path = Path(path_or_name)
    if not path.is_file():
        candidate = CONFIG_DIR / f"{path_or_name}.yaml"
        if not candidate.is_file():
            names = ", ".join(sorted(p.stem for p in CONFIG_DIR.glob("*.yaml")))
            raise ConfigError("CONFIG", f"no such file or built-in config {path_or_name!r} (built-in: {names})")
        path = candidate
    try:
        raw = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError("CONFIG", f"cannot read {str(path)!r}: {exc}") from None
    return parse_config(load_yaml(raw, ConfigError, where=str(path)))


__all__ = [
    "CONFIG_DIR",
    "FORMAT",
    "Case",
    "LATER_DEFAULTS",
    "OVERRIDE_KEYS",
    "STUDIES",
    "TRACKING",
    "ConfigError",
    "ExperimentConfig",
    "Overrides",
    "TrialSpec",
    "WEIGHT_KEYS",
    "load_config",
    "parse_config",
]
