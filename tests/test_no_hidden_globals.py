"""No hidden process state: files written with the umask the kernel applies (never flipped), flushed before
the rename; OMPL scratch states of their own per thread; cached arrays read-only; no matplotlib backend
chosen at import."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from pushr.control.sampling_mpc import dispersion_library
from pushr.models.curves import curve_length, curve_poses
from pushr.util.atomic import atomic_path, write_text

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o077])
def test_an_atomic_file_gets_the_mode_the_umask_gives(tmp_path: Path, mask: int) -> None:
    old = os.umask(mask)
    try:
        path = write_text(tmp_path / "out.txt", "hello")
    finally:
        os.umask(old)
    assert path.read_text() == "hello"
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]  # no temporary left beside it


def test_a_failed_write_leaves_neither_the_file_nor_a_temporary(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="half-way"), atomic_path(tmp_path / "out.csv") as tmp:
        tmp.write_text("partial")
        raise RuntimeError("half-way")
    assert list(tmp_path.iterdir()) == []


def test_atomic_writes_never_change_the_umask_other_threads_see(tmp_path: Path) -> None:
    """While threads write atomically, the process umask stays what it was at every read (the old code set it to
    0 for a moment on every file: a file another thread created then was world-writable)."""
    old = os.umask(0o022)
    seen: set[int] = set()
    stop = threading.Event()

    def watch() -> None:
        while not stop.is_set():
            probe = tmp_path / f"probe-{threading.get_ident()}"
            fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
            os.close(fd)
            seen.add(probe.stat().st_mode & 0o777)
            probe.unlink()

    def write(k: int) -> None:
        for j in range(200):
            write_text(tmp_path / f"w{k}-{j}.txt", "x")

    watcher = threading.Thread(target=watch)
    writers = [threading.Thread(target=write, args=(k,)) for k in range(3)]
    try:
        watcher.start()
        for t in writers:
            t.start()
        for t in writers:
            t.join()
    finally:
        stop.set()
        watcher.join()
        os.umask(old)
    assert seen == {0o644}


def test_curves_are_the_same_computed_from_many_threads_at_once() -> None:
    """Each thread has its own OMPL states: lengths and poses computed concurrently equal the serial ones."""
    rng = np.random.default_rng(3)
    pairs = [(rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)) for _ in range(60)]
    serial = [(curve_length(a, b, 1.6, True), curve_poses(a, b, 1.6, False, [0.3, 0.7])) for a, b in pairs]
    results: dict[int, list[tuple[float, np.ndarray]]] = {}

    def work(k: int) -> None:
        results[k] = [
            (curve_length(a, b, 1.6, True), curve_poses(a, b, 1.6, False, [0.3, 0.7]))
            for _ in range(20)
            for a, b in pairs
        ][-len(pairs) :]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(4):
        for (length, poses), (length0, poses0) in zip(results[k], serial, strict=True):
            assert length == length0
            np.testing.assert_array_equal(poses, poses0)


def test_the_cached_dispersion_library_cannot_be_changed_by_a_caller() -> None:
    library = dispersion_library(8, 10, 5, 0.3, 2, 0.29, 0.4, 0.1)
    with pytest.raises(ValueError, match="read-only"):
        library[0, 0] = 1.0
    assert dispersion_library(8, 10, 5, 0.3, 2, 0.29, 0.4, 0.1) is library


def test_importing_the_picture_modules_chooses_no_matplotlib_backend() -> None:
    """The picture modules draw on their own Figure objects (never through pyplot's global figure manager):
    importing them leaves matplotlib's backend unchosen, as the user had it (seaborn imports pyplot, which
    chooses nothing until a figure is made through it)."""
    code = (
        "import matplotlib\n"
        "import pushr.viz.scene, pushr.viz.trial, paper_figures.build, paper_figures.results,"
        " paper_figures.architecture, paper_figures.assignment_quality, paper_figures.scenario_row,"
        " pushing_mechanics.figures\n"
        "print(matplotlib.rcParams._get_backend_or_none())\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    env["PYTHONPATH"] = str(REPO)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.split() == ["None"]
