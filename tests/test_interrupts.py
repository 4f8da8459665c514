"""Long commands off a terminal: plain progress lines, and Ctrl-C / SIGTERM stop them keeping what finished.

Each command runs in a subprocess with pipes for stdout and stderr (what nohup, CI and ``| tee`` give it) and gets
a real signal after its first progress line that shows finished work; it must exit (130 for SIGINT, 143 for
SIGTERM), say how to resume, keep what finished, and the resume it names must finish the rest.  ``experiment
run`` has its own tests in test_experiments.py.  No wall-clock assertions: only liveness bounds.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import re
import signal
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pushr.util import interrupt
from pushr.util.progress import Progress, clock, interval_s

from .signal_helpers import SIGNALS, PushrProcess, wait_until_gone

needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_plain_lines_off_a_terminal_at_most_every_interval(monkeypatch: pytest.MonkeyPatch) -> None:
    clock_ = FakeClock()
    monkeypatch.setattr("pushr.util.progress.time.monotonic", clock_)
    monkeypatch.delenv("PUSHR_PROGRESS_SECONDS", raising=False)
    out = io.StringIO()  # not a terminal
    bar = Progress(10, "trial", "experiment x", count_failures=True, stream=out)
    for k in range(1, 11):
        clock_.now += 3.0  # one unit every 3 s: a line at 12 s (4 done), 24 s (8 done), and the last one
        bar.update(1, failed=int(k == 2))
    bar.close()
    lines = out.getvalue().splitlines()
    assert lines == [
        "experiment x: 0/10 trials, 0 failed, 0:00:00 elapsed",
        "experiment x: 4/10 trials, 1 failed, 0:00:12 elapsed, ~0:00:18 left",  # 3 s per trial, 6 to go
        "experiment x: 8/10 trials, 1 failed, 0:00:24 elapsed, ~0:00:06 left",
        "experiment x: 10/10 trials, 1 failed, 0:00:30 elapsed",
    ]


def test_progress_interval_from_the_environment_and_its_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PUSHR_PROGRESS_SECONDS", "0")
    out = io.StringIO()
    with Progress(2, "plan", "planning", stream=out, note="S4.b") as bar:
        bar.update(1)
        bar.update(1)
    assert out.getvalue().splitlines()[1].startswith("planning: 1/2 plans, 0:00:00 elapsed, ~0:00:00 left (S4.b)")
    assert len(out.getvalue().splitlines()) == 3  # start, two updates (the last line would repeat the second)
    for bad in ("soon", "-1"):
        monkeypatch.setenv("PUSHR_PROGRESS_SECONDS", bad)
        with pytest.raises(Exception, match="PUSHR_PROGRESS_SECONDS: ") as info:
            interval_s()
        assert getattr(info.value, "exit_code", None) == 2
    assert clock(3725.4) == "1:02:05"
    silent = io.StringIO()
    with Progress(3, "trial", "x", enabled=False, stream=silent) as bar:
        bar.update(3)
    assert silent.getvalue() == ""


def test_a_swallowed_interrupt_is_raised_again_at_the_next_check() -> None:
    """What CasADi does to a Ctrl-C inside a solve (catch it, return a failed status) cannot hide it."""
    before = signal.getsignal(signal.SIGTERM)  # not necessarily SIG_DFL: e.g. ray.init installs its own
    with interrupt.stop_on_signals():
        with contextlib.suppress(interrupt.Interrupted):  # swallowed, as a solver would
            signal.raise_signal(signal.SIGTERM)
        with pytest.raises(interrupt.Interrupted) as info:
            interrupt.check()
        assert info.value.exit_code == 143 and interrupt.received() == signal.SIGTERM
    interrupt.check()  # left: forgotten
    assert signal.getsignal(signal.SIGTERM) == before  # restored
    assert interrupt.exit_code(KeyboardInterrupt()) == 130


class SwallowsInterrupts:
    """A controller that, on call ``at_call``, gets a Ctrl-C in the middle of its work and swallows it, returning
    a command as if nothing happened: what CasADi's IPOPT interface does (it prints KeyboardInterruptException
    and returns a failed status, on which the NMPC falls back)."""

    name = "swallows"

    def __init__(self, inner: Any, at_call: int) -> None:
        self.inner, self.at_call, self.calls = inner, at_call, 0
        self.diagnostics = inner.diagnostics

    def __call__(self, obs: Any) -> Any:
        self.calls += 1
        if self.calls == self.at_call:
            with contextlib.suppress(KeyboardInterrupt):
                signal.raise_signal(signal.SIGINT)
        command = self.inner(obs)
        self.diagnostics = self.inner.diagnostics
        return command


def test_the_executor_stops_on_an_interrupt_its_controller_swallowed() -> None:
    from experiments.studies.synthetic import plan_from_arcs
    from pushr.control.factory import make_controller
    from pushr.models.car import CarParams
    from pushr.sim.executor import execute
    from pushr.sim.plant import KinematicPlant

    car = CarParams()
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(2.0, 0.0, "approach")], car=car)
    controller = SwallowsInterrupts(make_controller("sampling", plan), at_call=10)
    plant = KinematicPlant(np.zeros((1, 3)), car=car)
    with interrupt.stop_on_signals(), pytest.raises(interrupt.Interrupted) as info:
        execute(["car1"], [controller], plant, plan.duration + 3.0)  # 250+ periods without the stop
    assert info.value.exit_code == 130
    assert controller.calls == 10  # it stopped right after the call that swallowed the Ctrl-C


def _csv_controllers(path: Path) -> list[str]:
    return [row["controller"] for row in csv.DictReader(path.open())]


@needs_proc
@pytest.mark.parametrize(("signum", "code"), SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_mpc_compare_stops_keeps_the_finished_controllers_and_names_the_rest(
    tmp_path: Path, signum: int, code: int
) -> None:
    args = ["mpc", "compare", "S2.a", "--controllers", "gp,sampling", "--seeds", "1"]
    run = PushrProcess([*args, "--csv", "first.csv"], tmp_path)
    try:
        assert "0/2 runs done" in run.wait_for("mpc compare: 0/")
        run.wait_for("1/2 runs done")  # gp finished; sampling is running
        run.send(signum)
        assert run.finish() == code
    finally:
        run.kill_session()
    hint = run.stderr.strip().splitlines()[-1]
    assert hint.startswith("pushr: interrupted; 1/2 runs finished") and "--controllers sampling" in hint, hint
    assert _csv_controllers(tmp_path / "first.csv") == ["gp"]  # the finished run is kept
    assert re.search(r"^gp\s", run.stdout, re.M) and not re.search(r"^sampling\s", run.stdout, re.M)
    rest = PushrProcess([*args[:4], "sampling", *args[5:], "--csv", "rest.csv", "--no-progress"], tmp_path)
    assert rest.finish() == 0, rest.stderr
    assert _csv_controllers(tmp_path / "rest.csv") == ["sampling"]


@needs_proc
@pytest.mark.parametrize(("signum", "code"), SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_mpc_compare_push_stops_inside_casadi_and_resumes(tmp_path: Path, signum: int, code: int) -> None:
    """The signal lands while the pushing NMPC's IPOPT solves (CasADi used to swallow a Ctrl-C there and the
    run went on storing trials): the run stops, keeps the finished trials (in the store, the default
    results.sqlite here, and their records in --runs), and the same command resumes from them."""
    runs = tmp_path / "runs.jsonl"
    args = ["mpc", "compare-push", "S2.a", "--seeds", "1", "--runs", str(runs)]
    run = PushrProcess(args, tmp_path)
    try:
        run.wait_for("1/2 trials")  # sampling seed 0 done: pushing-nmpc seed 0 is solving
        run.send(signum)
        assert run.finish() == code
    finally:
        run.kill_session()
    assert "run the same command to resume" in run.stderr.strip().splitlines()[-1], run.stderr
    kept = [json.loads(line) for line in runs.read_text().splitlines()]
    assert len(kept) == 1 and kept[0]["controller"] == "sampling"
    again = PushrProcess([*args, "--json"], tmp_path)
    assert again.finish() == 0, again.stderr
    assert again.stderr.count("(reused)") == len(kept)  # the kept trials were not run again
    rows = json.loads(again.stdout)
    assert sum(r["seeds"] for r in rows) == 2 and len(runs.read_text().splitlines()) == 2


def _stored(db: Path) -> list[dict[str, Any]]:
    from experiments.store import ResultsStore

    if not db.exists():
        return []
    with ResultsStore(db) as store:
        return store.rows()


def _outcome(row: dict[str, Any]) -> dict[str, Any]:
    """A stored trial without what the clock or the host decide (wall, planning and solve times, versions)."""
    volatile = ("wall_s", "planning_s", "host", "finished_at", "versions", "study_metrics")
    study = {k: v for k, v in row["study_metrics"].items() if not k.startswith(("solve_ms", "warmup_ms"))}
    repairs = [{k: v for k, v in rep.items() if k != "planning_s"} for rep in row["repairs"]]  # a wall time too
    return {k: v for k, v in row.items() if k not in volatile} | {"study_metrics": study, "repairs": repairs}


@needs_proc
@pytest.mark.slow
@pytest.mark.parametrize(
    ("args", "total", "stored_line"),
    [
        (["mpc", "compare", "S2.a", "--controllers", "gp,sampling", "--seeds", "2"], 4, "1/4 runs done"),
        (["mpc", "compare-push", "S2.a", "--controllers", "sampling", "--sim-mu", "0.25,0.15", "--seeds", "1"], 2, "1/2 trials"),
    ],
    ids=["compare", "compare-push"],
)  # fmt: skip
def test_mpc_compare_resumes_after_kill_9_with_every_trial_once(
    tmp_path: Path, args: list[str], total: int, stored_line: str
) -> None:
    """SIGKILL after the first trial is stored (no handler runs): the same command runs only the rest, every
    trial is stored once, and the rows are those of a run never interrupted."""
    db = tmp_path / "r.sqlite"
    run = PushrProcess([*args, "--db", str(db)], tmp_path)
    try:
        run.wait_for(stored_line)
        os.killpg(run.sid, signal.SIGKILL)
        run.proc.wait()
    finally:
        run.kill_session()
    kept = _stored(db)
    assert 1 <= len(kept) < total  # killed mid-run: some trials stored, some not
    again = PushrProcess([*args, "--db", str(db), "--json"], tmp_path)
    assert again.finish() == 0, again.stderr
    assert again.stderr.count("(reused)") == len(kept)  # the stored trials were not run again
    rows = _stored(db)
    assert len(rows) == total and len({(r["config_hash"], r["system"], r["seed"]) for r in rows}) == total
    assert [_outcome(r) for r in rows if r in kept] == [_outcome(r) for r in kept]  # the kept ones untouched
    fresh = PushrProcess([*args, "--db", str(tmp_path / "fresh.sqlite"), "--json", "--no-progress"], tmp_path)
    assert fresh.finish() == 0, fresh.stderr
    assert [_outcome(r) for r in rows] == [_outcome(r) for r in _stored(tmp_path / "fresh.sqlite")]


@needs_proc
def test_figures_stop_keep_the_written_ones_and_name_the_rest(tmp_path: Path) -> None:
    """SIGINT while drawing the second figure: the first is kept whole, and the --only it names finishes."""
    out = tmp_path / "figs"
    run = PushrProcess(["figures", "--out", str(out), "--only", "architecture,scenarios"], tmp_path)
    try:
        run.wait_for("figures: 1/2 figures")  # architecture written; scenarios begun
        run.send(signal.SIGINT)
        assert run.finish() == 130
    finally:
        run.kill_session()
    hint = run.stderr.strip().splitlines()[-1]
    assert "to finish, run the same command with --only scenarios" in hint, run.stderr
    assert sorted(p.name for p in out.iterdir()) == ["architecture.pdf", "architecture.png"]  # nothing half-written
    kept = (out / "architecture.png").stat().st_mtime_ns
    rest = PushrProcess(["figures", "--out", str(out), "--only", "scenarios", "--no-progress"], tmp_path)
    assert rest.finish() == 0, rest.stderr
    assert {p.name for p in out.iterdir()} == {
        f"{n}.{e}" for n in ("architecture", "scenarios") for e in ("png", "pdf")
    }
    assert (out / "architecture.png").stat().st_mtime_ns == kept


@needs_proc
def test_figures_sigterm_while_planning_on_a_pool_stops_its_workers(tmp_path: Path) -> None:
    """SIGTERM while ta_quality plans S4.b's assignments on 2 processes: the run and its workers stop (they used
    to finish every plan first), the figures before it are kept, and the hint names what is left."""
    out = tmp_path / "figs"
    run = PushrProcess(["figures", "--out", str(out), "--only", "architecture,ta_quality", "--workers", "2"], tmp_path)
    try:
        run.wait_for("planning S4.b's assignments: 0/24 plans")
        run.send(signal.SIGTERM)
        assert run.finish() == 143
        assert wait_until_gone(run.sid) == []
    finally:
        run.kill_session()
    assert "--only ta_quality" in run.stderr.strip().splitlines()[-1], run.stderr
    assert sorted(p.name for p in out.iterdir()) == ["architecture.pdf", "architecture.png"]
