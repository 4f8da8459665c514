"""``pushr figures`` (paper_figures): every figure written as a real PNG and PDF, the data behind ta_quality, the
bold-best tables, and the command's errors."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from experiments.store import ResultsStore
from paper_figures.build import FIGURES, build
from paper_figures.results import best_cells, tables_latex, tables_markdown
from pushr.cli.main import main

from .store_helpers import BENCH, Cell, store_cells


def _store(db: Path, plant: str, cells: list[Cell]) -> None:
    store_cells(db, cells, plant)


ABLATION = [
    ("pushr", "S2.a", True, 20.0, 0.60),
    ("pushr", "S2.a", True, 22.0, 0.70),
    ("gp", "S2.a", True, 25.0, 0.55),
    ("gp", "S2.a", False, None, 0.20),
    ("lc", "S2.a", False, None, 0.40),
    ("pushr", "S4.b", True, 19.5, 0.33),
    ("gp", "S4.b", True, 25.3, 0.42),
]
LAB = [("pushr", "S2.b", True, 14.0, 0.9), ("pushr", "S2.b", True, 15.0, 0.8), ("pushr", "S4.a", True, 25.0, 0.7)]


def _is_png(path: Path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _is_pdf(path: Path) -> bool:
    return path.read_bytes()[:5] == b"%PDF-"


@pytest.mark.slow
def test_every_figure_is_written_and_ta_quality_has_all_24_assignments(tmp_path: Path) -> None:
    db, lab, bench = tmp_path / "results.sqlite", tmp_path / "lab.sqlite", tmp_path / "bench.json"
    _store(db, "kinematic", ABLATION)
    _store(lab, "lab", LAB)
    bench.write_text(json.dumps(BENCH))
    out = tmp_path / "figs"
    outputs = {o.name: o for o in build(out, FIGURES, db=db, lab_db=lab, dpi=60, workers=2, bench=bench)}
    assert list(outputs) == list(FIGURES)
    # the ablation's trials are not the robustness study's: that one is skipped (tests/test_figures_study.py)
    assert outputs.pop("robustness").skipped == "--db holds no trials of config 'robustness'"
    for name, output in outputs.items():
        assert output.skipped is None, name
        files = [Path(f) for f in output.files]
        assert all(f.is_file() and f.stat().st_size > 0 for f in files), name
        if name == "tables":
            assert {f.suffix for f in files} == {".md", ".tex"}
            continue
        assert _is_png(out / f"{name}.png") and _is_pdf(out / f"{name}.pdf"), name
    # The data behind ta_quality: all 4! assignments of S4.b, each planned; ECBS-TA's pick has the lowest cost.
    with open(out / "ta_quality.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 24
    assert len({r["assignment"] for r in rows}) == 24
    costs = [float(r["ta_cost"]) for r in rows]
    assert all(r["makespan_s"] != "" for r in rows)
    chosen = [r for r in rows if r["ecbs_ta"] == "1"]
    assert len(chosen) == 1 and float(chosen[0]["ta_cost"]) == min(costs) and chosen[0]["optimal"] == "1"
    assert all((r["optimal"] == "1") == (float(r["ta_cost"]) == min(costs)) for r in rows)
    median = [r for r in rows if r["median"] == "1"]
    assert len(median) == 1 and float(median[0]["ta_cost"]) == sorted(costs)[12]  # the upper median of 24
    # The optimal assignment also plans the shortest makespan of S4.b here (the paper's finding).
    assert float(chosen[0]["makespan_s"]) == min(float(r["makespan_s"]) for r in rows)
    assert outputs["ta_quality"].data is not None and len(outputs["ta_quality"].data) == 24


def test_tables_bold_the_best_value_per_scenario() -> None:
    def record(system: str, scenario: str, success: float, makespan: float | None, distance: float | None) -> dict:
        return {
            "system": system,
            "scenario": scenario,
            "trials": 10,
            "success_rate": success,
            "makespan_mean_s": makespan,
            "makespan_std_s": None if makespan is None else 0.5,
            "min_distance_mean_m": distance,
            "min_distance_std_m": None if distance is None else 0.01,
        }

    records = [
        record("lc", "S2.a", 0.0, None, None),
        record("gp", "S2.a", 1.0, 25.0, 0.70),
        record("pushr", "S2.a", 1.0, 20.0, 0.60),
        record("gp", "S3.a", 0.5, 30.0, 0.40),
        record("pushr", "S3.a", 0.9, 31.0, 0.45),
    ]
    assert best_cells(records, "success") == {("gp", "S2.a"), ("pushr", "S2.a"), ("pushr", "S3.a")}
    assert best_cells(records, "makespan") == {("pushr", "S2.a"), ("gp", "S3.a")}  # the shortest
    assert best_cells(records, "min_distance") == {("gp", "S2.a"), ("pushr", "S3.a")}  # the largest
    md = tables_markdown(records)
    assert "| LC | 0.00 | – |" in md
    assert "| PuSHR | **1.00** | **0.90** |" in md and "| PuSHR | **20.00 ± 0.50** | 31.00 ± 0.50 |" in md
    tex = tables_latex(records)
    assert r"\textbf{20.00 $\pm$ 0.50}" in tex and r"\toprule" in tex and "LC & 0.00 & -- \\\\" in tex


def test_cli_json_skips_what_it_cannot_make_and_rejects_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "figs"
    assert main(["figures", "--only", "architecture,lab,tables", "--out", str(out), "--json"]) == 2  # no --db
    err = capsys.readouterr().err
    assert err.startswith("pushr: error: --lab-db:") or err.startswith("pushr: error: --db:")
    db = tmp_path / "r.sqlite"
    _store(db, "kinematic", ABLATION)
    assert main(["figures", "--db", str(db), "--only", "tables,scenarios", "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [f["name"] for f in report["figures"]] == ["scenarios", "tables"]
    assert all(Path(p).is_file() for f in report["figures"] for p in f["files"])
    # Not asked for by name: lab (no --lab-db) is skipped with its reason, not an error.
    assert main(["figures", "--db", str(db), "--only", "architecture", "--out", str(out)]) == 0
    assert "architecture: " in capsys.readouterr().out
    for bad in (
        ["--only", "nope"],
        ["--db", str(tmp_path / "missing.sqlite"), "--only", "tables"],
        ["--lab-db", str(tmp_path / "missing.sqlite"), "--only", "lab"],
        ["--mu", "-1"],
        ["--dpi", "5"],
    ):
        assert main(["figures", "--out", str(out), *bad]) == 2, bad
        assert capsys.readouterr().err.count("\n") == 1


def test_lab_figure_is_skipped_without_a_lab_database(tmp_path: Path) -> None:
    db = tmp_path / "r.sqlite"
    _store(db, "kinematic", ABLATION)
    outputs = build(tmp_path / "figs", ["lab", "ablation"], db=db, dpi=40)
    assert outputs[0].skipped is not None and "--lab-db" in outputs[0].skipped and outputs[0].files == []
    assert outputs[1].skipped is None and _is_png(tmp_path / "figs" / "ablation.png")


def test_ablation_error_bars_sit_on_their_own_bars(tmp_path: Path) -> None:
    import matplotlib.container as mc

    from experiments.tables import summarize
    from paper_figures.results import ablation_figure

    db = tmp_path / "r.sqlite"
    # lc has a makespan only in S4.b: its bar container holds one bar, which must get lc's S4.b deviation.
    _store(db, "kinematic", [*ABLATION, ("lc", "S4.b", True, 30.0, 0.4), ("lc", "S4.b", True, 34.0, 0.4)])
    with ResultsStore(db) as store:
        records = summarize(store.rows())
    fig = ablation_figure(records)
    bars = fig.axes[1]
    errors = [c for c in bars.containers if isinstance(c, mc.ErrorbarContainer)]
    spans = sorted(round(float(seg[1, 1] - seg[0, 1]) / 2, 6) for c in errors for seg in c.lines[2][0].get_segments())
    expected = sorted(round(r["makespan_std_s"], 6) for r in records if r["makespan_mean_s"] is not None)
    assert spans == expected and len(spans) == 5
    lc_error = next(c for c in errors if abs(c.lines[0].get_ydata()[0] - 32.0) < 1e-9)
    assert lc_error.lines[2][0].get_segments()[0][1, 1] == pytest.approx(32.0 + 2.0**1.5, abs=1e-9)


def test_figures_refuse_a_database_of_several_settings_until_one_is_chosen(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from experiments.config import Overrides

    from .store_helpers import config_hash

    db, out = tmp_path / "mixed.sqlite", tmp_path / "figs"
    _store(db, "kinematic", ABLATION)
    slippery: list[Cell] = [("pushr", "S2.a", False, None, 0.3), ("pushr", "S2.a", True, 30.0, 0.5)]
    store_cells(db, slippery, overrides=Overrides(sim_mu=0.1, recovery=False))
    for only in ("tables", "ablation"):
        assert main(["figures", "--db", str(db), "--only", only, "--out", str(out)]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line.startswith("pushr: error: --db: ") and "2 settings" in line
        assert "sim_mu: default, 0.1" in line and "--where sim_mu=VALUE" in line and "--config-hash" in line
    assert not out.exists() or not any(out.iterdir())  # nothing written
    assert main(["figures", "--only", "architecture", "--out", str(out), "--where", "sim_mu=0.1"]) == 2  # no --db
    assert capsys.readouterr().err.startswith("pushr: error: --where: ")
    args = ["figures", "--db", str(db), "--only", "tables,ablation", "--out", str(out), "--json"]
    assert main([*args, "--where", "sim_mu=0.1"]) == 0
    capsys.readouterr()
    md = (out / "tables.md").read_text()
    assert "overrides sim_mu=0.1" in md and "| PuSHR | **0.50** n=2 |" in md and "**30.00 ± 0.00** n=1" in md
    assert "GP" not in md and "S4.b" not in md  # only the chosen setting's trials
    assert r"\footnotesize kinematic plant, overrides sim\_mu=0.1" in (out / "tables.tex").read_text()
    assert _is_png(out / "ablation.png")
    assert main([*args, "--config-hash", config_hash("kinematic", Overrides(recovery=False))]) == 0
    capsys.readouterr()
    md = (out / "tables.md").read_text()
    assert "no overrides (the paper's settings)" in md and "| PuSHR | **1.00** n=2 | **1.00** n=1 |" in md


def test_lab_figure_draws_each_plant_as_its_own_series(tmp_path: Path) -> None:
    from experiments.tables import summarize
    from paper_figures.results import lab_figure

    lab = tmp_path / "lab.sqlite"
    _store(lab, "lab", LAB)
    fake: list[Cell] = [("pushr", "S2.b", True, 30.0, 0.5)]
    _store(lab, "fake-lab", fake)
    with ResultsStore(lab) as store:
        fig = lab_figure(summarize(store.rows()))
    makespan = fig.axes[0]
    box = makespan.get_legend()
    assert box is not None
    legend = [t.get_text() for t in box.get_texts()]
    assert sorted(legend) == ["PuSHR (fake-lab)", "PuSHR (lab)"]  # not one pooled PuSHR
    import matplotlib.container as mc

    bars = [bar for c in makespan.containers if isinstance(c, mc.BarContainer) for bar in c]
    heights = sorted(round(float(bar.get_height()), 6) for bar in bars)
    assert heights == [14.5, 25.0, 30.0]  # lab S2.b 14.5 (of 14, 15), lab S4.a 25, fake-lab S2.b 30
    labels = sorted(t.get_text() for t in makespan.texts)
    assert labels == ["n=1", "n=1", "n=2"]


def test_the_recovery_figure_draws_a_trial_with_its_repairs(tmp_path: Path) -> None:
    (output,) = build(tmp_path, ["recovery"], dpi=60)
    assert [Path(f).name for f in output.files] == ["recovery.png", "recovery.pdf"]
    assert _is_png(tmp_path / "recovery.png") and _is_pdf(tmp_path / "recovery.pdf")
    data = output.data
    assert data["success"] and max(data["block_errors_m"].values()) <= 0.05
    nudged = data["faults"][0]["block"]
    assert any(r["ok"] and r["blocks"] == [nudged] for r in data["repairs"])  # the nudged block, recovered
    assert [f["kind"] for f in data["faults"]] == ["nudge"]


def test_a_legend_of_sixteen_robots_leaves_the_axes_their_room() -> None:
    """The robot legend wraps into rows of at most LEGEND_COLUMNS: sixteen entries in one row were wider than the
    figure, and the layout engine shrank the axes to nothing (a 16-robot warehouse plan drew as a stamp)."""
    import matplotlib.pyplot as plt

    from pushr.viz.scene import LEGEND_COLUMNS, robot_legend

    fig, ax = plt.subplots(figsize=(6.0, 6.0), layout="constrained")
    names = [f"car{i + 1}" for i in range(16)]
    for k, name in enumerate(names):
        ax.plot([0, 1], [k, k], label=name)
    robot_legend(ax, names)
    fig.canvas.draw()
    legend = ax.get_legend()
    assert legend is not None and legend._ncols == LEGEND_COLUMNS  # two rows
    assert ax.get_position().width > 0.5  # the axes keep most of the figure's width
    plt.close(fig)
