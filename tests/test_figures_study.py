"""``pushr figures``' robustness figures (a study's success rate and block error against the simulated friction) and
the solvers panel (``pushr mpc bench --json`` rows), from synthetic trials and rows; their errors."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from experiments.config import load_config
from experiments.store import ResultsStore
from experiments.sweep import Z95, sweep, wilson
from paper_figures.build import build
from paper_figures.robustness import groups, robustness_figure
from paper_figures.solvers import load_bench, solvers_figure
from pushr.cli.main import main
from pushr.util.errors import FieldError

from .store_helpers import BENCH, store_study

STUDY = {
    "format": "pushr-experiment/1", "name": "study", "systems": ["pushr", "gp"], "scenarios": ["S4.a", "S4.b"],
    "trials": 3, "overrides": {"planner_mu": 0.25, "recovery": False},
    "grid": {"plant": ["kinematic", "pybullet"], "delay_steps": [1], "sim_mu": [0.15, 0.25, 0.6]},
}  # fmt: skip


def outcome(system: str, scenario: str, plant: str, delay: int, mu: float, seed: int) -> tuple[bool, dict[str, float]]:
    """Every seed succeeds at the assumed mu; at 0.15 seeds 0-1 (pushr) or 0 (gp); at 0.6 none. Block error:
    |mu - 0.25| + 0.01 * seed (+ 0.05 in pybullet)."""
    wins = {0.25: 3, 0.15: 2 if system == "pushr" else 1, 0.6: 0}[mu]
    e = abs(mu - 0.25) + 0.01 * seed + (0.05 if plant == "pybullet" else 0.0)
    return seed < wins, {"b1": e}


def study(tmp_path: Path) -> tuple[Path, Path]:
    path, db = tmp_path / "study.yaml", tmp_path / "r.sqlite"
    path.write_text(json.dumps(STUDY))
    store_study(db, load_config(str(path)), outcome)
    return path, db


def _is_png(path: Path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_robustness_draws_one_figure_per_plant_and_delay_with_wilson_and_standard_error_bars(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, db = study(tmp_path)
    out = tmp_path / "figs"
    args = ["figures", "--db", str(db), "--config", str(path), "--only", "robustness", "--out", str(out)]
    assert main([*args, "--dpi", "40", "--json", "--no-progress"]) == 0
    (output,) = json.loads(capsys.readouterr().out)["figures"]
    names = sorted(Path(f).name for f in output["files"])
    assert names == [
        "robustness.csv",
        "robustness_kinematic_delay1.pdf",
        "robustness_kinematic_delay1.png",
        "robustness_pybullet_delay1.pdf",
        "robustness_pybullet_delay1.png",
    ]
    assert _is_png(out / "robustness_pybullet_delay1.png")
    lines = (out / "robustness.csv").read_text().splitlines()
    assert lines[0].startswith("plant,delay_steps,scenario,system,sim_mu,n,success_rate,success_low")
    assert len(lines) == 1 + 2 * 2 * 2 * 3 and "kinematic,1,S4.a,pushr,0.15,3,0.6666666666666666," in lines[4]
    with ResultsStore(db) as store:
        records = sweep(store.rows(), ["plant", "delay_steps", "sim_mu"])
    cells = groups(records)[("kinematic", 1)]
    fig = robustness_figure(cells, "kinematic", 1)
    rate_axes, error_axes = fig.axes[0], fig.axes[2]  # S4.a's panels (each top one has a mismatch axis too)
    assert rate_axes.get_title() == "S4.a" and "n = 3 trials per point" in fig.texts[0].get_text()
    assert (
        "assumed μ 0.25" in fig.texts[0].get_text()
        and "kinematic plant, actuation delay 1 period" in fig.texts[0].get_text()
    )
    gp, pushr = rate_axes.containers  # systems in the paper's order: gp, then pushr
    assert list(pushr.lines[0].get_ydata()) == pytest.approx([2 / 3, 1.0, 0.0])
    low, high = wilson(2, 3)
    span = pushr.lines[2][0].get_segments()[0][:, 1]
    assert span == pytest.approx([low, high])
    assert list(pushr.lines[0].get_xdata()) == pytest.approx([0.15, 0.25, 0.6], abs=0.01)  # set slightly apart
    pushr_error = error_axes.containers[1]
    assert list(pushr_error.lines[0].get_ydata()) == pytest.approx([0.11, 0.01, 0.36])  # |mu - 0.25| + mean 0.01
    half = (pushr_error.lines[2][0].get_segments()[0][1, 1] - pushr_error.lines[2][0].get_segments()[0][0, 1]) / 2
    assert half == pytest.approx(Z95 * 0.01 / 3**0.5)  # 1.96 standard errors of (0, 0.01, 0.02)


def test_robustness_is_skipped_or_refused_without_a_studys_trials(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from .store_helpers import store_cells

    db, out = tmp_path / "ablation.sqlite", tmp_path / "figs"
    store_cells(db, [("pushr", "S2.a", True, 20.0, 0.6)])
    (output,) = build(out, ["robustness"], db=db, dpi=40)  # not named: skipped, with the reason
    assert output.skipped == "--db holds no trials of config 'robustness'" and output.files == []
    assert main(["figures", "--db", str(db), "--only", "robustness", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--config:" in err and "no trials of config 'robustness'" in err
    # --config chooses the trials of every --db figure: the ablation's trial is one of its own, not the study's
    assert main(["figures", "--db", str(db), "--config", "ablation", "--only", "tables", "--out", str(out)]) == 0
    assert "| PuSHR | **1.00** n=1 |" in (out / "tables.md").read_text()
    capsys.readouterr()
    assert (
        main(["figures", "--db", str(db), "--config", "robustness-quick", "--only", "tables", "--out", str(out)]) == 2
    )
    assert "holds no trials of config 'robustness-quick'" in capsys.readouterr().err
    # trials that differ in more than plant, delay and mu cannot be drawn: an error naming the field, nothing written
    path, study_db = study(tmp_path)
    noisy = STUDY | {"name": "noisy", "plant": "kinematic", "grid": {"sim_mu": [0.15, 0.6], "noise_scale": [0.0, 1.0]}}
    (tmp_path / "noisy.yaml").write_text(json.dumps(noisy))
    store_study(study_db, load_config(str(tmp_path / "noisy.yaml")), outcome)
    args = ["figures", "--db", str(study_db), "--only", "robustness", "--out", str(tmp_path / "none")]
    assert main([*args, "--config", str(tmp_path / "noisy.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "differ in noise_scale too" in err and "--where noise_scale=VALUE" in err
    assert not (tmp_path / "none").exists()
    assert main([*args, "--config", str(path), "--where", "sim_mu=0.3"]) == 2  # --where keeps none of its trials
    assert "holds no trials of config 'study' that sim_mu=0.3 chooses" in capsys.readouterr().err
    everything = ["figures", "--db", str(study_db), "--config", str(path), "--out", str(tmp_path / "none")]
    assert main(everything) == 2  # tables and ablation refuse a study's settings, and say what to draw instead
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds trials of 6 settings" in err and err.endswith("--only robustness\n")
    with ResultsStore(study_db) as store:  # the study's own config: only its trials, drawable
        chosen = [r for r in store.rows() if r["config_hash"] in load_config(str(path)).config_hashes]
    assert sorted(groups(sweep(chosen))) == [("kinematic", 1), ("pybullet", 1)]


def test_solvers_draws_each_controller_and_solver_at_its_medians_with_whiskers_to_p95(tmp_path: Path) -> None:
    bench = tmp_path / "bench.json"
    bench.write_text(json.dumps(BENCH))
    rows = load_bench(bench)
    assert [(r["controller"], r["solver"]) for r in rows] == [
        ("nmpc", "ipopt"),
        ("nmpc", "sqp-rti"),
        ("pushing-nmpc", "sqp"),
    ]
    fig = solvers_figure(rows)
    speed, steer = fig.axes[:2]
    assert speed.get_xscale() == "log"  # 0.9 .. 15 ms: more than a decade
    points = [(c.lines[0].get_xdata()[0], c.lines[0].get_ydata()[0]) for c in steer.containers]
    assert points == [(9.5, 0.0), (0.9, 0.006), (3.0, 0.001)]
    whiskers = steer.containers[1].lines[2]  # x then y: out to the p95s
    assert whiskers[0].get_segments()[0][:, 0] == pytest.approx([0.9, 1.4])
    assert whiskers[1].get_segments()[0][:, 1] == pytest.approx([0.006, 0.02])
    (skipped,) = build(tmp_path / "figs", ["solvers"], dpi=40)  # written from a file: tests/test_figures.py
    assert skipped.skipped == "no --bench given (the rows of pushr mpc bench --json)"


def test_a_row_without_a_solver_is_a_reference_drawn_at_its_median_time(tmp_path: Path) -> None:
    """benchmarks/bench_solvers.py measures the sampling MPC and the LTV-MPC beside the NMPCs' solvers."""
    bench = tmp_path / "bench.json"
    reference = {"controller": "sampling", "solve_ms_median": 0.13, "solve_ms_p95": 0.15, "calls": 800}
    bench.write_text(json.dumps([*BENCH, reference]))
    rows = load_bench(bench)
    assert rows[-1]["controller"] == "sampling" and rows[-1]["solver"] is None
    fig = solvers_figure(rows)
    for ax in fig.axes[:2]:
        (line,) = [ln for ln in ax.lines if ln.get_linestyle() == ":"]
        assert list(line.get_xdata()) == [0.13, 0.13]  # a vertical line at its median
        assert ax.get_yscale() == "linear"  # errors 0.001 .. 0.04: within two decades
    close = [dict(BENCH[0]), dict(BENCH[1]) | {"dv_median": 1e-5, "dv_p95": 0.04}]  # a converged solver's 1e-5
    assert solvers_figure(close).axes[0].get_yscale() == "symlog"  # zero, 1e-5 and 0.04 all visible
    with pytest.raises(FieldError, match="row 3: missing key 'solve_ms_p95'"):
        bench.write_text(json.dumps([*BENCH, {"controller": "ltv", "solve_ms_median": 0.3}]))
        load_bench(bench)


def _broken(change: dict[str, Any] | None = None, drop: str | None = None) -> list[dict[str, Any]]:
    row = dict(BENCH[1]) | (change or {})
    if drop:
        del row[drop]
    return [BENCH[0], row]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{", "is not JSON"),
        ("[]", "expected a non-empty list of bench rows"),
        (json.dumps([1]), "row 0: expected an object"),
        (json.dumps(_broken(drop="dsteer_p95")), "row 1: missing key 'dsteer_p95'"),
        (json.dumps(_broken({"dv_median": -0.1})), "row 1: dv_median: expected a finite number >= 0"),
        (json.dumps(_broken({"solve_ms_p95": 0.5})), "row 1: solve_ms_p95 is below solve_ms_median"),
        (json.dumps(_broken({"solver": ""})), "row 1: solver: expected a name"),
        (json.dumps(_broken({"solver": "ipopt"})), "row 1: controller 'nmpc' with solver 'ipopt' twice"),
    ],
)
def test_a_bad_bench_file_is_a_one_line_error_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, message: str
) -> None:
    bench, out = tmp_path / "bench.json", tmp_path / "figs"
    bench.write_text(content)
    assert main(["figures", "--only", "solvers,architecture", "--bench", str(bench), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pushr: error: --bench: ") and message in err
    assert not out.exists()


def test_figures_flags_need_their_inputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "figs"
    for args, message in [
        (["--only", "solvers"], "--bench: figure 'solvers' needs a bench file"),
        (["--bench", str(tmp_path / "none.json"), "--only", "solvers"], "--bench: no such file"),
        (["--config", "robustness", "--only", "architecture"], "--config: chooses trials of --db"),
    ]:
        assert main(["figures", "--out", str(out), *args]) == 2, args
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
