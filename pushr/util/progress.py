"""Progress of a long command on stderr: a tqdm bar on a terminal, plain lines anywhere else.

Under ``nohup``, in CI or behind a pipe a bar is useless (tqdm then prints nothing, or a log of carriage
returns), so when the stream is not a terminal :class:`Progress` prints one line at the start and then at
most one line every :data:`INTERVAL_S` seconds, and a last one when it closes::

    experiment ablation-quick: 12/200 trials, 1 failed, 0:01:23 elapsed, ~0:21:40 left

(done/total, failures so far when the work can fail, elapsed time and the estimate from the rate so far; an
optional note in brackets).  The environment variable ``PUSHR_PROGRESS_SECONDS`` sets the interval (0: a line
on every update).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterable, Iterator
from typing import Any, TextIO, TypeVar

from pushr.util.errors import FieldError

T = TypeVar("T")
INTERVAL_S = 10.0
INTERVAL_ENV = "PUSHR_PROGRESS_SECONDS"


def interval_s() -> float:
    """Seconds between plain progress lines: ``PUSHR_PROGRESS_SECONDS`` if set, else :data:`INTERVAL_S`."""
    text = os.environ.get(INTERVAL_ENV)
    if text is None or not text.strip():
        return INTERVAL_S
    try:
        value = float(text)
    except ValueError:
        raise FieldError(INTERVAL_ENV, f"expected a number of seconds, got {text!r}") from None
    if not value >= 0.0:
        raise FieldError(INTERVAL_ENV, f"must be >= 0 s, got {text!r}")
    return value


def clock(seconds: float) -> str:
    """``H:MM:SS`` of a duration in seconds."""
    whole = int(max(seconds, 0.0) + 0.5)
    return f"{whole // 3600}:{whole // 60 % 60:02d}:{whole % 60:02d}"


class Progress:
    """Progress of ``total`` units of work named ``unit`` (``"trial"``...), described by ``desc``.

    ``count_failures``: the line reports failures so far (passed to :meth:`update`).  ``enabled=False``
    prints nothing; ``note`` is shown in brackets until :meth:`update` replaces it.  ``stream`` defaults to
    stderr; whether it is a terminal picks the bar or the lines.
    Use as a context manager or call :meth:`close`."""

    def __init__(
        self,
        total: int,
        unit: str,
        desc: str,
        enabled: bool = True,
        count_failures: bool = False,
        stream: TextIO | None = None,
        note: str = "",
    ) -> None:
        self.total, self.unit, self.desc = int(total), unit, desc
        self.done = self.failures = 0
        self.note = note
        self.count_failures = count_failures
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self._started = time.monotonic()
        self._last_line: float | None = None
        self._last_text = ""
        self._bar: Any = None
        self._closed = False
        if not enabled:
            return
        isatty = getattr(self.stream, "isatty", None)
        if callable(isatty) and isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, unit=unit, desc=desc, file=self.stream, dynamic_ncols=True)
        else:
            self._interval = interval_s()
            self._line()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def update(self, n: int = 1, failed: int = 0, note: str | None = None) -> None:
        """``n`` more units done, ``failed`` of them failures; ``note`` replaces the bracketed note."""
        self.done += n
        self.failures += failed
        if note is not None:
            self.note = note
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.set_postfix_str(self._postfix(), refresh=False)
            self._bar.update(n)
        elif self._last_line is None or time.monotonic() - self._last_line >= self._interval:
            self._line()

    def wrap(self, items: Iterable[T]) -> Iterator[T]:
        """``items``, one :meth:`update` per item the loop has finished with; closes the progress (and ``items``
        if it is a generator: a pool behind it stops) when the loop ends, however it ends."""
        try:
            for item in items:
                yield item
                self.update(1, note="")  # counted once the loop's body is done with it
        finally:
            close = getattr(items, "close", None)
            if callable(close):
                close()
            self.close()

    def set_note(self, note: str) -> None:
        """Replace the bracketed note without advancing or printing (the next line or bar refresh shows it)."""
        self.note = note
        if self._bar is not None:
            self._bar.set_postfix_str(self._postfix())

    def line(self) -> str:
        """The plain progress line of now."""
        elapsed = time.monotonic() - self._started
        parts = [f"{self.done}/{self.total} {self.unit}s"]
        if self.count_failures:
            parts.append(f"{self.failures} failed")
        parts.append(f"{clock(elapsed)} elapsed")
        if 0 < self.done < self.total:
            parts.append(f"~{clock(elapsed / self.done * (self.total - self.done))} left")
        note = f" ({self.note})" if self.note else ""
        return f"{self.desc}: {', '.join(parts)}{note}"

    def _postfix(self) -> str:
        parts = [f"failed={self.failures}"] if self.count_failures else []
        return ", ".join(parts + ([self.note] if self.note else []))

    def _line(self, repeat: bool = True) -> None:
        text = self.line()
        if not repeat and text == self._last_text:
            return
        self._last_line, self._last_text = time.monotonic(), text
        print(text, file=self.stream, flush=True)

    def close(self) -> None:
        """End the bar, or print the last line (once)."""
        if self._closed or not self.enabled:
            self._closed = True
            return
        self._closed = True
        if self._bar is not None:
            self._bar.close()
        else:
            self._line(repeat=False)


__all__ = ["INTERVAL_ENV", "INTERVAL_S", "Progress", "clock", "interval_s"]
