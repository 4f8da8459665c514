"""Strict YAML input: safe parsing, duplicate keys rejected, typed field accessors.

Every input file of the project (scenarios, later configs and calibrations) is
read through here, so every mistake surfaces as one :class:`FieldError`
subclass naming the field (``robots[1].start``) and the problem, never as a
traceback from deep inside a consumer.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from pushr.util.errors import FieldError

ErrorType = type[FieldError]


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate mapping keys (PyYAML silently keeps the last)."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    loader.flatten_mapping(node)
    result: dict[Any, Any] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, "found an unhashable key", key_node.start_mark
            ) from None
        if key in result:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        result[key] = loader.construct_object(value_node, deep=deep)
    return result


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def load_yaml(text: str, error: ErrorType = FieldError, where: str = "file") -> Any:
    """Parse one YAML document; any problem becomes ``error(where, ...)``."""
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 -- a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise error(where, f"invalid YAML{at}: {exc.problem or exc.context}") from None
    except yaml.YAMLError as exc:
        raise error(where, f"invalid YAML: {exc}") from None
    except RecursionError:
        raise error(where, "invalid YAML: nesting too deep") from None


def load_yaml_mapping_file(
    path: str | os.PathLike[str], field: str, error: ErrorType = FieldError
) -> Mapping[Any, Any]:
    """Read and parse a YAML file whose document is a mapping; an unreadable file is ``error(field, ...)``, any
    problem inside it ``error(<path>, ...)``."""
    where = os.fspath(path)
    try:
        content = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise error(field, f"cannot read {where!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise error(field, f"{where!r} is not UTF-8 text") from None
    return mapping(load_yaml(content, error, where), where, error)


def describe(value: Any) -> str:
    """A short, one-line description of a value for error messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"number {value!r}"
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return f"string {text!r}"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    return f"a {type(value).__name__}"


def mapping(value: Any, where: str, error: ErrorType = FieldError) -> Mapping[Any, Any]:
    if not isinstance(value, Mapping):
        raise error(where, f"expected a mapping, got {describe(value)}")
    return value


def sequence(value: Any, where: str, error: ErrorType = FieldError) -> Sequence[Any]:
    if not isinstance(value, (list, tuple)):
        raise error(where, f"expected a list, got {describe(value)}")
    return value


def check_keys(
    data: Mapping[Any, Any],
    where: str,
    required: Iterable[str] = (),
    optional: Iterable[str] = (),
    error: ErrorType = FieldError,
) -> None:
    """Reject unknown keys and report the first missing required key."""
    required = list(required)
    allowed = set(required) | set(optional)
    for key in data:
        if key not in allowed:
            expected = ", ".join(sorted(allowed))
            raise error(_join(where, key), f"unknown key (expected one of: {expected})")
    for key in required:
        if key not in data:
            raise error(_join(where, key), "missing required key")


def number(value: Any, where: str, error: ErrorType = FieldError) -> float:
    """A finite real number (int or float, not a boolean)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise error(where, f"expected a number, got {describe(value)}")
    try:
        result = float(value)
    except OverflowError:
        raise error(where, "number is too large") from None
    if not math.isfinite(result):
        raise error(where, f"must be finite, got {value!r}")
    return result


def optional_number(value: Any, where: str, error: ErrorType = FieldError) -> float | None:
    return None if value is None else number(value, where, error)


def positive(value: Any, where: str, error: ErrorType = FieldError) -> float:
    result = number(value, where, error)
    if result <= 0.0:
        raise error(where, f"must be > 0, got {result:g}")
    return result


def integer(value: Any, where: str, error: ErrorType = FieldError, minimum: int | None = None) -> int:
    """An integer (a float with an integral value is accepted, e.g. 2.0)."""
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise error(where, f"expected an integer, got {describe(value)}")
    if minimum is not None and value < minimum:
        raise error(where, f"must be >= {minimum}, got {value}")
    return value


def vector(value: Any, where: str, length: int, shape: str, error: ErrorType = FieldError) -> tuple[float, ...]:
    """A list of exactly ``length`` finite numbers; ``shape`` names them for messages, e.g. ``[x, y]``."""
    if not isinstance(value, (list, tuple)):
        raise error(where, f"expected {shape}, got {describe(value)}")
    if len(value) != length:
        raise error(where, f"expected {shape} ({length} numbers), got {len(value)}")
    return tuple(number(v, f"{where}[{i}]", error) for i, v in enumerate(value))


_ID = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]*$")


def identifier(value: Any, where: str, error: ErrorType = FieldError) -> str:
    """An id: letters, digits, ``_``, ``.``, ``-``; not starting with ``.`` or ``-``."""
    if not isinstance(value, str):
        raise error(where, f"expected an id string, got {describe(value)}")
    if not _ID.match(value) or len(value) > 64:
        raise error(where, f"invalid id {value!r} (use up to 64 letters, digits, '_', '.', '-')")
    return value


def text(value: Any, where: str, error: ErrorType = FieldError, single_line: bool = True) -> str:
    if not isinstance(value, str):
        raise error(where, f"expected a string, got {describe(value)}")
    if single_line and ("\n" in value or "\r" in value):
        raise error(where, "must be a single line")
    return value


def plain_data(value: Any, where: str, error: ErrorType = FieldError, depth: int = 0) -> Any:
    """JSON-compatible data (string keys; str, finite numbers, booleans, null, lists, mappings)."""
    if depth > 20:
        raise error(where, "nested too deeply")
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return number(value, where, error)
    if isinstance(value, (list, tuple)):
        return [plain_data(v, f"{where}[{i}]", error, depth + 1) for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise error(where, f"keys must be strings, got {describe(k)}")
            out[k] = plain_data(v, _join(where, k), error, depth + 1)
        return out
    raise error(where, f"unsupported value {describe(value)}")


def _join(where: str, key: Any) -> str:
    text = str(key)
    if not text.isprintable() or not text:  # a key with a newline (or nothing) would break the one-line error
        text = repr(text)
    return f"{where}.{text}" if where else text


class _FlowListDumper(yaml.SafeDumper):
    """Writes lists of scalars in flow style (``[1.0, 2.0, 0.5]``), everything else in block style."""


def _represent_list(dumper: yaml.SafeDumper, data: Sequence[Any]) -> yaml.Node:
    flow = all(not isinstance(v, (list, tuple, dict)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_FlowListDumper.add_representer(list, _represent_list)
_FlowListDumper.add_representer(tuple, _represent_list)


def dump_yaml(data: Any) -> str:
    """YAML text for plain data: key order kept, scalar lists on one line."""
    return yaml.dump(data, Dumper=_FlowListDumper, sort_keys=False, allow_unicode=True, width=100)
