"""Build the paper's figures into a directory: each as PNG and PDF (the tables as Markdown and LaTeX).

:func:`build` is what ``pushr figures`` runs.  A figure that needs an input that was not given is skipped
with the reason (``tables``, ``ablation`` and ``robustness`` need ``db``; ``lab`` needs ``lab_db``;
``solvers`` a bench file, ``bench``); naming it in ``only`` makes the missing input an error instead.
``robustness`` draws the trials of a study config (``config``, default the built-in ``robustness``;
:mod:`paper_figures.robustness`): one figure per (plant, delay), and is skipped (an error when named) where
``db`` holds none of them.  Every file is written atomically (a temporary file, then a
rename), so an interrupted build leaves no half-written figure.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pushr.util.atomic import atomic_path
from pushr.util.errors import FieldError
from pushr.util.progress import Progress

if TYPE_CHECKING:
    from experiments.config import ExperimentConfig
    from experiments.settings import Selection

FIGURES = (
    "architecture",
    "scenarios",
    "pushing",
    "ta_quality",
    "ta_simplify",
    "tables",
    "lab",
    "ablation",
    "recovery",
    "robustness",
    "solvers",
)
NEEDS = {"tables": "db", "ablation": "db", "lab": "lab_db", "robustness": "db", "solvers": "bench"}
OPTION = {"db": "--db", "lab_db": "--lab-db", "bench": "--bench"}
SKIPPED = {  # why a figure is skipped without its input
    "db": "no --db given (a results store from pushr experiment run)",
    "lab_db": "no --lab-db given (the lab's results store, written by hardware_io)",
    "bench": "no --bench given (the rows of pushr mpc bench --json)",
}
ROBUSTNESS_CONFIG = "robustness"  # the study config the robustness figure draws by default
TA_SCENARIO = "S4.b"  # the paper's assignment-quality scenario (4! = 24 assignments)
# The recovery figure's trial: a block nudged off a bumper mid-push, recovered (docs/recovery.md).
RECOVERY_SCENARIO, RECOVERY_SEED, RECOVERY_FAULT = "S2.b", 0, "nudge:distance=0.15"


@dataclass
class FigureOutput:
    """What was written for one figure: its files, or why it was skipped; ``data`` the numbers behind it."""

    name: str
    files: list[str] = field(default_factory=list)
    skipped: str | None = None
    data: Any = None

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "files": self.files}
        if self.skipped is not None:
            out["skipped"] = self.skipped
        return out


def parse_only(text: str | None) -> list[str]:
    """The figure names of ``--only`` (comma-separated), in the canonical order; all when None."""
    if text is None:
        return list(FIGURES)
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in FIGURES]
    if unknown or not names:
        raise FieldError("--only", f"unknown figure {unknown[0]!r}" if unknown else "names no figure")
    return [n for n in FIGURES if n in names]


def _rows(path: str | os.PathLike[str], option: str) -> list[dict[str, Any]]:
    from experiments.store import ResultsStore

    if not Path(path).is_file():
        raise FieldError(option, f"no such database {os.fspath(path)!r}")
    with ResultsStore(Path(path), option) as store:
        rows = store.rows()
    if not rows:
        raise FieldError(option, f"database {os.fspath(path)!r} holds no trials")
    return rows


def _config_rows(rows: list[dict[str, Any]], config: ExperimentConfig) -> list[dict[str, Any]]:
    """The rows of ``config``'s trials (each case's: its config hashes, systems, scenarios and seeds)."""
    from experiments.store import KEY

    wanted = {spec.key for spec in config.trial_specs()}
    return [r for r in rows if tuple(r[k] for k in KEY) in wanted]


def _records(
    rows: list[dict[str, Any]], path: str | os.PathLike[str], option: str, selection: Selection | None = None
) -> list[dict[str, Any]]:
    """The table records of one setting's trials (``selection``: an ``experiments.settings.Selection``); a
    database of several settings is an error naming how they differ and how to choose one."""
    from experiments.settings import require_one_setting
    from experiments.tables import summarize

    if selection is not None:
        rows = selection.apply(rows, os.fspath(path))
    require_one_setting(rows, option, os.fspath(path))
    return summarize(rows)


def _study(rows: list[dict[str, Any]], config: ExperimentConfig, selection: Selection | None) -> list[dict[str, Any]]:
    """The sweep records (:func:`experiments.sweep.sweep`) of ``config``'s trials in ``rows`` that ``selection``
    keeps, swept over the config's grid keys; empty when there are none."""
    from experiments.sweep import sweep

    chosen = _config_rows(rows, config)
    if selection is not None:  # none kept: as if the database held none (skipped, or an error when named)
        chosen = [r for r in chosen if selection.keeps(r)]
    cases = {c.config_hash: c.case for c in config.expand() if c.case}
    return sweep(chosen, list(config.grid), cases) if chosen else []


def _save(fig: Any, out: Path, name: str, dpi: int) -> list[str]:
    files = []
    for fmt in ("png", "pdf"):
        path = out / f"{name}.{fmt}"
        with atomic_path(path, "--out") as tmp:
            fig.savefig(tmp, dpi=dpi, format=fmt)
        files.append(str(path))
    return files


def _write_text(path: Path, text: str) -> str:
    with atomic_path(path, "--out") as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return str(path)


def build(
    out_dir: str | os.PathLike[str],
    names: Sequence[str] = FIGURES,
    db: str | os.PathLike[str] | None = None,
    lab_db: str | os.PathLike[str] | None = None,
    mu: float = 0.25,
    dpi: int = 150,
    workers: int = 1,
    progress: bool = False,
    explicit: bool = False,
    on_figure: Callable[[FigureOutput], None] | None = None,
    selection: Selection | None = None,
    bench: str | os.PathLike[str] | None = None,
    config: ExperimentConfig | None = None,
) -> list[FigureOutput]:
    """Write the figures ``names`` into ``out_dir`` (created); see the module docstring.

    ``mu``: the friction of the ``pushing`` figure; ``dpi`` of the PNGs; ``workers``: processes planning the
    assignments of ``ta_quality`` / ``ta_simplify``; ``explicit``: the names were asked for (a missing
    database is then an error); ``on_figure`` is called as each figure is done; ``selection`` (an
    ``experiments.settings.Selection``) chooses the trials of ``db`` for ``tables`` and ``ablation``, which must
    be of one setting, and for ``robustness``; ``config`` (an ``experiments.config.ExperimentConfig``) keeps only
    its trials of ``db`` (and is the study ``robustness`` draws; default the built-in ``robustness``); ``bench``:
    the JSON rows of ``pushr mpc bench --json`` that ``solvers`` draws."""
    given = {"db": db, "lab_db": lab_db, "bench": bench}
    for name in names:
        need = NEEDS.get(name)
        if explicit and need is not None and given[need] is None:
            what = "a bench file" if need == "bench" else "a results database"
            raise FieldError(OPTION[need], f"figure {name!r} needs {what} ({OPTION[need]} FILE)")
    # every input read and checked before anything is written
    records: list[dict[str, Any]] | None = None
    study: list[dict[str, Any]] | None = None
    study_name = (config.name if config is not None else ROBUSTNESS_CONFIG) if "robustness" in names else ""
    if db is not None and {"tables", "ablation", "robustness"} & set(names):
        records, study = _db_inputs(db, names, selection, config, explicit)
    bench_rows = None
    if bench is not None and "solvers" in names:
        from paper_figures.solvers import load_bench

        bench_rows = load_bench(bench)
    lab_rows = _rows(lab_db, "--lab-db") if lab_db is not None and "lab" in names else None
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FieldError("--out", f"cannot create directory {os.fspath(out_dir)!r}: {exc.strerror}") from None
    assignments = None
    outputs = []
    bar = Progress(len(names), "figure", "figures", progress)
    for name in bar.wrap(names):
        bar.set_note(f"making {name}")
        result = FigureOutput(name)
        need = NEEDS.get(name)
        if need is not None and given[need] is None:
            result.skipped = SKIPPED[need]
        elif name == "architecture":
            from paper_figures.architecture import architecture_figure

            result.files = _save(architecture_figure(), out, name, dpi)
        elif name == "scenarios":
            from paper_figures.scenario_row import scenarios_figure

            result.files = _save(scenarios_figure(), out, name, dpi)
        elif name == "pushing":
            from pushing_mechanics.figures import pushing_figure

            result.files = _save(pushing_figure(mu), out, name, dpi)
            result.data = {"mu": mu}
        elif name in ("ta_quality", "ta_simplify"):
            from paper_figures.assignment_quality import assignment_study, ta_quality_figure, ta_simplify_figure
            from pushr.models.scenario_io import load_scenario

            if assignments is None:
                assignments = assignment_study(load_scenario(TA_SCENARIO), workers=workers, progress=progress)
            if name == "ta_quality":
                result.files = _save(ta_quality_figure(assignments), out, name, dpi)
                result.files.append(_write_text(out / "ta_quality.csv", _ta_csv(assignments.points)))
                result.data = [p.__dict__ for p in assignments.points]
            else:
                result.files = _save(ta_simplify_figure(assignments), out, name, dpi)
        elif name == "tables":
            from paper_figures.results import tables_latex, tables_markdown

            assert records is not None
            result.files = [
                _write_text(out / "tables.md", tables_markdown(records)),
                _write_text(out / "tables.tex", tables_latex(records)),
            ]
        elif name == "ablation":
            from paper_figures.results import ablation_figure

            assert records is not None
            result.files = _save(ablation_figure(records), out, name, dpi)
        elif name == "recovery":
            result.files, result.data = _recovery(out, dpi)
        elif name == "robustness":
            if not study:
                result.skipped = f"--db holds no trials of config {study_name!r}"
            else:
                result.files, result.data = _robustness(out, study, dpi)
        elif name == "solvers":
            from paper_figures.solvers import solvers_figure

            assert bench_rows is not None
            result.files = _save(solvers_figure(bench_rows), out, name, dpi)
            result.data = bench_rows
        elif name == "lab":
            from experiments.tables import summarize
            from paper_figures.results import lab_figure

            assert lab_rows is not None
            plants = sorted({str(r["plant"]) for r in lab_rows})
            result.files = _save(lab_figure(summarize(lab_rows), plants), out, name, dpi)
        outputs.append(result)
        if on_figure is not None:
            on_figure(result)
    return outputs


def _db_inputs(
    db: str | os.PathLike[str],
    names: Sequence[str],
    selection: Selection | None,
    config: ExperimentConfig | None,
    explicit: bool,
) -> tuple[list[dict[str, Any]] | None, list[dict[str, Any]] | None]:
    """What the figures of ``db`` draw: the table records (``tables``, ``ablation``: one setting) and the
    robustness study's sweep records, each None where not wanted; bad input is an error before anything is
    written (trials the robustness figure cannot draw too)."""
    path = os.fspath(db)
    rows = _rows(db, "--db")
    if config is not None:
        rows = _config_rows(rows, config)
        if not rows:
            raise FieldError("--config", f"{path!r} holds no trials of config {config.name!r}")
    study = None
    if "robustness" in names:
        from experiments.config import load_config
        from paper_figures.robustness import groups

        study_config = config or load_config(ROBUSTNESS_CONFIG)
        study = _study(rows, study_config, selection)
        if study:
            groups(study, "--config")
        elif explicit:
            chosen = f" that {selection.describe()} chooses" if selection else ""
            raise FieldError("--config", f"{path!r} holds no trials of config {study_config.name!r}{chosen}")
    records = None
    if {"tables", "ablation"} & set(names):
        try:
            records = _records(rows, db, "--db", selection)
        except FieldError as exc:
            if not study:
                raise
            # a study's store holds one setting per case: say how to draw what it is for
            hint = "for the robustness study's figures: --only robustness"
            raise FieldError(exc.field, f"{exc.problem}; {hint}") from None
    return records, study


def _robustness(out: Path, records: list[dict[str, Any]], dpi: int) -> tuple[list[str], list[dict[str, Any]]]:
    """One figure per (plant, delay) of the study's records, and their numbers as ``robustness.csv``."""
    from paper_figures.robustness import file_stem, groups, robustness_csv, robustness_figure

    files: list[str] = []
    for (plant, delay), cells in groups(records).items():
        files += _save(robustness_figure(cells, plant, delay), out, file_stem(plant, delay), dpi)
    files.append(_write_text(out / "robustness.csv", robustness_csv(records)))
    return files, records


def _recovery(out: Path, dpi: int) -> tuple[list[str], dict[str, Any]]:
    """The trial of :data:`RECOVERY_SCENARIO` (seed, fault) with recovery on, drawn with its repairs; its summary
    as the data."""
    from pushr.models.scenario_io import load_scenario
    from pushr.sim.faults import parse_fault
    from pushr.trial.run import TrialConfig, run_trial
    from pushr.trial.systems import get_system
    from pushr.viz.trial import trial_figure

    config = TrialConfig(seed=RECOVERY_SEED, faults=(parse_fault(RECOVERY_FAULT),))
    result = run_trial(load_scenario(RECOVERY_SCENARIO), get_system("pushr"), config)
    summary = result.summary()
    data = {k: summary[k] for k in ("scenario", "seed", "success", "block_errors_m", "repairs", "faults")}
    return _save(trial_figure(result), out, "recovery", dpi), data


def _ta_csv(points: Sequence[Any]) -> str:
    """The data behind ``ta_quality``: one row per assignment."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["assignment", "ta_cost", "makespan_s", "optimal", "ecbs_ta", "median"])
    for p in points:
        writer.writerow(
            [
                json.dumps(p.assignment, separators=(",", ":")),
                p.ta_cost,
                "" if p.makespan_s is None else p.makespan_s,
                int(p.optimal),
                int(p.ecbs_ta),
                int(p.median),
            ]
        )
    return buffer.getvalue()
