"""Helpers shared by the command modules: JSON output, common arguments, the API's errors on the flags."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any


def print_json(data: Any) -> None:
    """Print machine-readable output: strict JSON (no NaN), two-space indent."""
    sys.stdout.write(json.dumps(data, indent=2, allow_nan=False) + "\n")


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print machine-readable JSON instead of text")


def add_selection_flags(parser: argparse.ArgumentParser) -> None:
    """``--config-hash`` and ``--where``: which stored trials to use (experiments.settings.Selection)."""
    parser.add_argument(
        "--config-hash",
        metavar="HASH",
        help="only trials of this config hash (or of the hashes starting with it)",
    )
    parser.add_argument(
        "--where",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="only trials with this plant or override value, e.g. --where sim_mu=0.1, --where plant=pybullet, "
        "--where sim_mu=default (repeatable: all must hold); fields: plant and the override names "
        "(weights.a_cte, ...)",
    )


def add_scenario_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "scenario",
        metavar="SCENARIO",
        help="a built-in scenario name (S2.a ... S4.c; see 'pushr scenario list') or a path to a scenario YAML "
        "(the project's format or an upstream PuSHR benchmark file)",
    )


def finite_float(text: str) -> float:
    """argparse type: a finite number (argparse reports a bad one as a one-line usage error)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def parse_options(items: list[str], field: str = "--option") -> dict[str, Any]:
    """``KEY=VALUE`` items (repeatable flag) as a dict: ``true`` / ``false`` become booleans, numbers floats,
    anything else stays a string; a malformed item is a one-line error on ``field``."""
    from pushr.util.errors import FieldError

    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise FieldError(field, f"expected KEY=VALUE, got {item!r}")
        value: Any
        if text.lower() in ("true", "false"):
            value = text.lower() == "true"
        else:
            try:
                value = float(text)
            except ValueError:
                value = text
        out[key] = value
    return out


@contextmanager
def flags_for(names: Mapping[str, str], skip: tuple[type[Exception], ...] = ()) -> Iterator[None]:
    """Errors the API (:mod:`pushr.api`) raises on its keyword arguments (``time_limit``) re-raised on the
    command's flags that set them (``names``: keyword -> flag, e.g. ``--time-limit``).  ``skip``: error classes
    left as they are (a config file's own fields, ``ConfigError``, may share a keyword's name)."""
    from pushr.util.errors import FieldError

    try:
        yield
    except FieldError as exc:
        flag = names.get(exc.field)
        if flag is None or isinstance(exc, skip):
            raise
        raise exc.with_field(flag) from None
