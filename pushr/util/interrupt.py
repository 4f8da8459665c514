"""Stopping a long command on Ctrl-C (SIGINT) or SIGTERM, promptly and with what it finished kept.

Inside :func:`stop_on_signals` both signals raise :class:`Interrupted` (a :class:`KeyboardInterrupt`, so every
``except KeyboardInterrupt`` and ``finally`` runs as on Ctrl-C; Python's default for SIGTERM is to die without
running any of them).  The signal is also remembered, because a library may swallow the exception: CasADi's
IPOPT interface catches it inside a solve, prints ``KeyboardInterruptException`` and returns a failed status,
on which a controller falls back and the run goes on.  Loops that call such libraries call :func:`check` once
per iteration (the executor does, every control period), which raises the remembered signal again.

The exit status of an interrupted command is :attr:`Interrupted.exit_code`: 128 + the signal's number, the
shell's convention (130 for SIGINT, 143 for SIGTERM).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import NoReturn

SIGNALS = (signal.SIGINT, signal.SIGTERM)

_received: int | None = None  # the first signal received inside stop_on_signals, until it is left


class Interrupted(KeyboardInterrupt):
    """A long command was asked to stop by signal ``signum``."""

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


def exit_code(exc: KeyboardInterrupt) -> int:
    """The exit status for an interrupt: 128 + its signal (a plain KeyboardInterrupt is a Ctrl-C: 130)."""
    return exc.exit_code if isinstance(exc, Interrupted) else 128 + signal.SIGINT


def _handle(signum: int, _frame: FrameType | None) -> None:
    global _received
    if _received is None:
        _received = signum
    raise Interrupted(signum)


def received() -> int | None:
    """The signal received inside :func:`stop_on_signals`, if one was."""
    return _received


def exit_now(code: int) -> NoReturn:
    """End the process with ``code`` at once, after flushing stdout and stderr: no interpreter teardown (with
    CasADi's solvers and numba's kernels loaded it alone can take seconds).  Only for the program's last act,
    once everything worth keeping is stored and closed."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):  # a closed or broken stream: nothing more can be said anyway
            stream.flush()
    os._exit(code)


def check() -> None:
    """Raise :class:`Interrupted` if a signal arrived (even one whose exception a library swallowed)."""
    if _received is not None:
        raise Interrupted(_received)


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """Within: SIGINT and SIGTERM raise :class:`Interrupted` and :func:`check` raises it again; the previous
    handlers are restored on leaving.  Only the main thread can install handlers: elsewhere this does nothing."""
    global _received
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _handle) for s in SIGNALS}
    _received = None
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _received = None


__all__ = ["Interrupted", "check", "exit_code", "exit_now", "received", "stop_on_signals"]
