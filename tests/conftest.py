"""Shared fixtures: the upstream data files, a CLI runner, hypothesis profiles."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest
from hypothesis import HealthCheck, settings

import pushr.trial.run

if TYPE_CHECKING:
    from pushr.trial.run import TrialResult

settings.register_profile("default", deadline=None)
# CI: reproducible examples, so a red build can be re-run and debugged.
settings.register_profile("ci", deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else "default")

DATA = Path(__file__).parent / "data"
UPSTREAM = DATA / "upstream_pushr"


@pytest.fixture
def upstream_dir() -> Path:
    return UPSTREAM


@dataclass
class CliResult:
    code: int
    out: str
    err: str


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]):
    """Run ``pushr ARGS...`` in-process; returns exit code, stdout and stderr."""
    from pushr.cli.main import main

    def run(*args: str) -> CliResult:
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse usage errors and --help
            code = exc.code if isinstance(exc.code, int) else 1
        captured = capsys.readouterr()
        return CliResult(code, captured.out, captured.err)

    return run


@pytest.fixture
def trials(monkeypatch: pytest.MonkeyPatch) -> list[TrialResult]:
    """The results of the trials the CLI runs in this test (a spy on :func:`pushr.trial.run.run_trial`)."""
    seen: list[TrialResult] = []
    real = pushr.trial.run.run_trial

    def spy(*args: Any, **kwargs: Any) -> TrialResult:
        result = real(*args, **kwargs)
        seen.append(result)
        return result

    monkeypatch.setattr(pushr.trial.run, "run_trial", spy)
    return seen
