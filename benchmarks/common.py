"""What every benchmark script shares: its command line (``--repeat``, ``--json``) and its report (the rows as
JSON, or as a text table for BENCHMARKS.md)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Iterable, Sequence
from typing import Any


def arguments(doc: str | None, repeat: int) -> argparse.ArgumentParser:
    """A parser described by the script's docstring's first line, with ``--repeat`` (default ``repeat``) and
    ``--json``; the script adds its own flags."""
    parser = argparse.ArgumentParser(description=(doc or "").split("\n")[0])
    parser.add_argument("--repeat", type=int, default=repeat, help=f"repeats per case (default {repeat})")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON instead of a table")
    return parser


def report(as_json: bool, data: Any, header: Sequence[str], rows: Iterable[Any], line: Callable[[Any], str]) -> None:
    """Print ``data`` as JSON, or the ``header`` lines and one ``line(row)`` per row."""
    if as_json:
        print(json.dumps(data, indent=2))
        return
    for text in header:
        print(text)
    for row in rows:
        print(line(row))
