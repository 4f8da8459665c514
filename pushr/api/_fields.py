"""How the API's errors name what was wrong: the keyword argument, never a command-line flag.

The layers below were written for the command line first, and some of them raise :class:`FieldError` on the flag
that sets a value (``--db``, ``--time-limit``).  In the API the same value is a keyword argument named after the
flag (``db``, ``time_limit``), so :func:`keyword_fields` renames a flag to its keyword on the way out; the command
line, built on the API, renames it back (``pushr.cli.main``: each command's ``flags``).  Positional inputs keep
their names (``SCENARIO``, ``PLAN``, ``CONFIG``), as do the fields inside a file (``robots[1].start``).

:mod:`pushing_mechanics` imports nothing of pushr and raises its own
:class:`~pushing_mechanics.errors.MechanicsInputError`; :func:`mechanics_fields` turns it into a
:class:`FieldError` on the same field, so that every bad argument of the API is one kind of error.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from pushr.util.errors import FieldError


def keyword(flag: str) -> str:
    """The API keyword of a command-line flag: ``--time-limit`` -> ``time_limit`` (anything else unchanged)."""
    return flag[2:].replace("-", "_") if flag.startswith("--") else flag


@contextmanager
def keyword_fields() -> Iterator[None]:
    """Re-raise a :class:`FieldError` on a flag (``--db``) as the same error on its keyword (``db``)."""
    try:
        yield
    except FieldError as exc:
        if exc.field.startswith("--"):
            raise exc.with_field(keyword(exc.field)) from None
        raise


@contextmanager
def mechanics_fields() -> Iterator[None]:
    """Re-raise :mod:`pushing_mechanics`'s bad-input error as a :class:`FieldError` on the same field."""
    from pushing_mechanics.errors import MechanicsInputError

    try:
        yield
    except MechanicsInputError as exc:
        raise FieldError(exc.field, exc.problem) from None


def positive(value: float | None, field: str, unit: str = "") -> None:
    """A :class:`FieldError` on ``field`` unless ``value`` is None or a number > 0 (``unit``: for the message)."""
    if value is not None and not value > 0:
        raise FieldError(field, f"must be > 0{unit}, got {value:g}")
