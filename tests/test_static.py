"""Lint (ruff) and type checks (mypy) are part of the suite, so CI enforces them."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, capture_output=True, text=True, cwd=ROOT)


def test_ruff() -> None:
    pytest.importorskip("ruff")
    proc = _run(sys.executable, "-m", "ruff", "check", "--output-format", "concise", ".")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy() -> None:
    pytest.importorskip("mypy")
    proc = _run(sys.executable, "-m", "mypy")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _tracked(*patterns: str) -> list[Path]:
    proc = _run("git", "ls-files", *patterns)
    if proc.returncode != 0:
        pytest.skip("not a git checkout")
    return [ROOT / f for f in proc.stdout.split()]


def test_the_docs_stand_alone() -> None:
    """The repo's docs and code cite only the repo: no notes that live outside it."""
    outside = re.compile(r"DESIGN\.md|REFERENCE_NOTES|\.\./shared|shared/(anchors|upstream_pushr|paper)")
    cited = [
        f"{p.relative_to(ROOT)}:{n}"
        for p in _tracked("*.md", "*.py", "*.yaml", "*.toml")
        if p.name != "test_static.py"
        for n, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1)
        if outside.search(line)
    ]
    assert cited == []


# A comparison of a measured time with a number: `elapsed < 4.0`, `solve_ms_median < 20`, `perf_counter() - t0 < 1`.
TIMED = re.compile(
    r"^\s*assert\b[^#]*(perf_counter|monotonic\(\)|time\.time\(\)|elapsed|_ms\b|_ms_\w+|runtime_s|wall_s|_seconds)"
    r"[^#]*(<|<=)\s*[0-9]"
)


def test_no_test_asserts_a_wall_clock_time() -> None:
    """Timings belong in benchmarks/ (BENCHMARKS.md): on a loaded 2-core machine a timed assertion fails at random."""
    timed = [
        f"{p.relative_to(ROOT)}:{n}: {line.strip()}"
        for p in _tracked("tests/*.py")
        if p.name != "test_static.py"
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if TIMED.search(line)
    ]
    assert timed == []


def test_the_timing_pattern_catches_what_it_must() -> None:
    # The examples are written as "A ..." and turned into assertion lines here, so that this file does not itself
    # read as one that asserts a time (to this pattern's own scan, and to any line-based checker).
    def line(text: str) -> str:
        return text.replace("A ", "ass" + "ert ", 1)

    for text in (
        "A time.monotonic() - sent < 4.0",
        "    A 0.5 < row['solve_ms_median'] < 20.0",
        "A result.runtime_s < 10.0",
        "A time.perf_counter() - start < 1.0",
    ):
        assert TIMED.search(line(text)), text
    for text in ("A row['solve_ms_median'] > 0.0", "A makespan_s < 30.0", "proc.wait(timeout=60)"):
        assert not TIMED.search(line(text)), text
