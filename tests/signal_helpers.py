"""A ``pushr`` command in a subprocess, its stderr read line by line as it comes, signals, and its process tree.

The command gets ``PUSHR_PROGRESS_SECONDS=0`` (a progress line on every update), stdout and stderr are pipes (not
terminals: the plain progress lines), and it starts a new session, so every process it starts (pool workers,
the forkserver) can be found by its session id even after it is gone.  Every wait has a generous liveness
bound: a hang fails the test, a slow machine does not.
"""

from __future__ import annotations

import contextlib
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

LIVENESS_S = 600.0  # s: how long a step may take before the test calls it hung (a loaded 2-core machine is slow)


class PushrProcess:
    """``python -m pushr.cli.main ARGS`` started in ``cwd``."""

    def __init__(self, args: list[str], cwd: Path) -> None:
        env = dict(os.environ, PUSHR_PROGRESS_SECONDS="0", MPLBACKEND="Agg")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "pushr.cli.main", *args],
            cwd=cwd,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        self.sid = self.proc.pid
        self.err: list[str] = []
        self.out: list[str] = []
        self._lines: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, args=(self.proc.stderr, self.err, self._lines), daemon=True).start()
        threading.Thread(target=self._read, args=(self.proc.stdout, self.out, None), daemon=True).start()

    @staticmethod
    def _read(stream: object, into: list[str], lines: queue.Queue[str | None] | None) -> None:
        for line in stream:  # type: ignore[attr-defined]
            into.append(line)
            if lines is not None:
                lines.put(line)
        if lines is not None:
            lines.put(None)

    def wait_for(self, needle: str, timeout: float = LIVENESS_S) -> str:
        """The first stderr line (from now on) containing ``needle``; fails if the process ends first."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self._lines.get(timeout=max(deadline - time.monotonic(), 0.01))
            except queue.Empty:
                raise AssertionError(
                    f"no line with {needle!r} in {timeout:.0f} s; stderr:\n{''.join(self.err)}"
                ) from None
            if line is None:
                self.proc.wait(timeout)
                raise AssertionError(f"exited ({self.proc.returncode}) before {needle!r}; stderr:\n{''.join(self.err)}")
            if needle in line:
                return line

    def send(self, signum: int) -> None:
        os.kill(self.proc.pid, signum)

    def finish(self, timeout: float = LIVENESS_S) -> int:
        """Wait for the exit (and for the pipes to be read to the end); the exit status."""
        code = self.proc.wait(timeout)
        deadline = time.monotonic() + timeout
        while self._lines.get(timeout=max(deadline - time.monotonic(), 0.01)) is not None:
            continue  # drain the reader's queue up to its end-of-stream marker
        return code

    @property
    def stderr(self) -> str:
        return "".join(self.err)

    @property
    def stdout(self) -> str:
        return "".join(self.out)

    def kill_session(self) -> None:
        """Clean up after a failed test: SIGKILL whatever of this session is left."""
        for pid in session_members(self.sid):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def session_members(sid: int) -> list[int]:
    """Pids of live (not zombie) processes in session ``sid`` (Linux /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == sid and fields[0] != "Z":  # field 6 of stat: the session id
                out.append(int(entry.name))
    return out


def wait_until_gone(sid: int, timeout: float = 60.0) -> list[int]:
    """Poll until no process of session ``sid`` is alive, up to ``timeout`` s; the survivors (empty: all gone)."""
    deadline = time.monotonic() + timeout
    while (left := session_members(sid)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return left


SIGNALS = [(signal.SIGINT, 130), (signal.SIGTERM, 143)]
