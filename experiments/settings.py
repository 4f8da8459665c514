"""Which stored trials may be averaged together, and how a reader picks some (``--config-hash``, ``--where``).

A trial's *setting* is what its config hash covers (:mod:`experiments.config`): the plant and the overrides.
Trials of different settings never share a table cell or a figure: ``pushr experiment tables`` prints one block
of tables per setting, ``pushr figures`` needs the trials it draws to be of one setting.

Settings are described, compared and selected by *fields*: ``plant`` and the override names, the cost weights
flattened (``sim_mu``, ``planner_mu``, ``start_noise``, ``noise_scale``, ``delay_steps``, ``time_limit``,
``planning_time_limit``, the studies' ``controller``, ``plan_steer``, ``settle_s``, ``plan_sha``,
``recovery``, ``controller_options``, ``hold`` and ``faults`` (these three as canonical JSON), ``weights.a_cte``,
``weights.a_time``, ``weights.a_col``).  An override a trial did not record counts as its default, except
``recovery``: a trial that did not record it ran without (false).

The paper's settings are those of the built-in ``ablation`` config (and ``ablation-quick``, the same hash): the
kinematic plant with no overrides.  Only trials with that config hash are compared with the paper's numbers.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from functools import lru_cache
from typing import Any

from experiments.config import WEIGHT_KEYS, Overrides, load_config
from pushr.util.errors import FieldError

PAPER_CONFIG = "ablation"
# A trial that did not record an override ran with its default -- but recovery did not exist before it was
# recorded: a row without it ran without recovery (experiments.config: left out of the hash when false).
_DEFAULTS = asdict(Overrides()) | {"recovery": False}
_MAPPINGS = ("controller_options", "hold", "faults")  # mappings and lists: compared as canonical JSON (None: empty)
_SCALARS = tuple(f.name for f in fields(Overrides) if f.name not in ("weights", *_MAPPINGS))
FIELDS = ("plant", *_SCALARS, *_MAPPINGS, *(f"weights.{k}" for k in WEIGHT_KEYS))


@lru_cache(maxsize=1)
def paper_config_hash() -> str:
    """The config hash of the paper's settings: that of the built-in ``ablation`` config."""
    return load_config(PAPER_CONFIG).config_hash


def is_paper_setting(row: Mapping[str, Any]) -> bool:
    """True if a stored trial (or a table record) ran with the paper's settings."""
    return bool(row.get("config_hash") == paper_config_hash())


def field_values(plant: str, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Every field of a setting (:data:`FIELDS`): what a trial did not record is the default (None for the
    optional overrides and for a weight left at the controller's default)."""
    weights = overrides.get("weights") or {}
    out: dict[str, Any] = {"plant": plant}
    out |= {name: overrides.get(name, _DEFAULTS[name]) for name in _SCALARS}
    out |= {name: json.dumps(overrides[name], sort_keys=True) if overrides.get(name) else None for name in _MAPPINGS}
    out |= {f"weights.{k}": weights.get(k) for k in WEIGHT_KEYS}
    return out


def _default(name: str) -> Any:
    return None if name.startswith("weights.") or name in ("plant", *_MAPPINGS) else _DEFAULTS[name]


def format_value(value: Any) -> str:
    if value is None:
        return "default"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


@dataclass(frozen=True, order=True)
class Setting:
    """The plant and the override fields (canonical JSON of :func:`field_values` without the plant) of stored
    trials: trials of one setting and one config hash may be pooled."""

    plant: str
    fields_json: str

    def fields(self) -> dict[str, Any]:
        """Every field, in the order of :data:`FIELDS`."""
        values = {"plant": self.plant} | dict(json.loads(self.fields_json))
        return {k: values[k] for k in FIELDS}

    def changes(self) -> dict[str, Any]:
        """The overrides that differ from the defaults (fields, without ``plant``)."""
        return {k: v for k, v in self.fields().items() if k != "plant" and v != _default(k)}

    def describe(self) -> str:
        """E.g. ``kinematic plant, no overrides`` or ``kinematic plant, overrides sim_mu=0.1, weights.a_col=0``."""
        changes = self.changes()
        if not changes:
            return f"{self.plant} plant, no overrides"
        return f"{self.plant} plant, overrides " + ", ".join(f"{k}={format_value(v)}" for k, v in changes.items())


def setting_of(row: Mapping[str, Any]) -> Setting:
    """The setting of a stored trial (or of a table record, which carries ``plant`` and ``overrides``)."""
    values = field_values(str(row["plant"]), row.get("overrides") or {})
    del values["plant"]
    return Setting(str(row["plant"]), json.dumps(values, sort_keys=True))


def differing_fields(settings: Iterable[Setting]) -> dict[str, list[Any]]:
    """The fields whose values differ between settings, each with its distinct values (sorted)."""
    values: dict[str, set[Any]] = {}
    for s in settings:
        for k, v in s.fields().items():
            values.setdefault(k, set()).add(v)
    return {k: sorted(vs, key=lambda v: (v is not None, format_value(v))) for k, vs in values.items() if len(vs) > 1}


def _parse_value(name: str, text: str) -> Any:
    """A ``--where`` value: the plant's name, the controller's or a plan's hash; a mapping's canonical JSON; for
    another override a number, or ``default``."""
    if text.lower() in ("default", "none", "null") and name != "plant":
        return _default(name)
    if name in ("plant", "controller", "plan_sha"):
        return text
    if name == "recovery":
        if text.lower() not in ("true", "false"):
            raise FieldError("--where", f"recovery: expected true or false, got {text!r}")
        return text.lower() == "true"
    if name in _MAPPINGS:
        try:
            return json.dumps(json.loads(text), sort_keys=True)
        except json.JSONDecodeError:
            raise FieldError("--where", f'{name}: expected JSON, e.g. {{"mu": 0.25}}, got {text!r}') from None
    try:
        value = float(text)
    except ValueError:
        raise FieldError("--where", f"{name}: expected a number or 'default', got {text!r}") from None
    if not math.isfinite(value):
        raise FieldError("--where", f"{name}: expected a finite number, got {text!r}")
    return value


def _matches(actual: Any, wanted: Any) -> bool:
    if isinstance(actual, int | float) and isinstance(wanted, int | float) and not isinstance(actual, bool):
        return float(actual) == float(wanted)
    return bool(actual == wanted)


@dataclass(frozen=True)
class Selection:
    """Which stored trials to use: those whose config hash starts with ``config_hash`` and whose fields have the
    ``where`` values (all of them); empty: every trial."""

    config_hash: str | None = None
    where: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def from_flags(cls, config_hash: str | None = None, where: Sequence[str] | None = None) -> Selection:
        """From ``--config-hash HASH`` (the hash or a prefix of it) and ``--where FIELD=VALUE`` (repeatable)."""
        if config_hash is not None:
            config_hash = config_hash.strip().lower()
            if not config_hash or any(c not in "0123456789abcdef" for c in config_hash):
                raise FieldError(
                    "--config-hash", f"expected hex digits (a config hash or its start), got {config_hash!r}"
                )
        pairs = []
        for item in where or ():
            name, sep, text = item.partition("=")
            name = name.strip()
            if not sep or not name:
                raise FieldError("--where", f"expected FIELD=VALUE, got {item!r}")
            if name not in FIELDS:
                raise FieldError("--where", f"unknown field {name!r}; choose from {', '.join(FIELDS)}")
            pairs.append((name, _parse_value(name, text.strip())))
        return cls(config_hash, tuple(pairs))

    def __bool__(self) -> bool:
        return self.config_hash is not None or bool(self.where)

    def describe(self) -> str:
        parts = [f"config hash {self.config_hash}*"] if self.config_hash else []
        return ", ".join(parts + [f"{k}={format_value(v)}" for k, v in self.where])

    def keeps(self, row: Mapping[str, Any]) -> bool:
        if self.config_hash is not None and not str(row["config_hash"]).startswith(self.config_hash):
            return False
        values = field_values(str(row["plant"]), row.get("overrides") or {})
        return all(_matches(values[k], v) for k, v in self.where)

    def apply(self, rows: Sequence[Mapping[str, Any]], db: str) -> list[Any]:
        """The rows this selection keeps; none kept (of some) is a one-line error naming what the database holds."""
        if not self:
            return list(rows)
        kept = [r for r in rows if self.keeps(r)]
        if rows and not kept:
            held = "; ".join(f"{h} ({s.describe()})" for h, s in sorted(settings_by_hash(rows).items()))
            flag = "--config-hash" if self.config_hash and not self.where else "--where"
            raise FieldError(flag, f"no trials in {db!r} match {self.describe()}; it holds {held}")
        return kept


def settings_by_hash(rows: Iterable[Mapping[str, Any]]) -> dict[str, Setting]:
    return {str(r["config_hash"]): setting_of(r) for r in rows}


def require_one_setting(rows: Sequence[Mapping[str, Any]], option: str, db: str) -> Setting:
    """The one setting of ``rows``; trials of several settings are a one-line error naming the fields that differ
    and the flags that choose one (``--where FIELD=VALUE``, ``--config-hash HASH``)."""
    by_hash = settings_by_hash(rows)
    settings = sorted(set(by_hash.values()))
    if not settings:
        raise FieldError(option, f"{db!r} holds no trials")
    if len(settings) == 1:
        return settings[0]
    differ = differing_fields(settings)
    what = "; ".join(f"{k}: {', '.join(format_value(v) for v in vs)}" for k, vs in differ.items())
    name = next(iter(differ))
    raise FieldError(
        option,
        f"{db!r} holds trials of {len(settings)} settings, which must not be averaged together (they differ in "
        f"{what}); choose one with --where {name}=VALUE or --config-hash HASH ({', '.join(sorted(by_hash))})",
    )


__all__ = [
    "FIELDS",
    "PAPER_CONFIG",
    "Selection",
    "Setting",
    "differing_fields",
    "field_values",
    "format_value",
    "is_paper_setting",
    "paper_config_hash",
    "require_one_setting",
    "setting_of",
    "settings_by_hash",
]
