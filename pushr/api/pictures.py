"""The paper's figures and tables from results stores (``pushr figures``), each as PNG and PDF.

Single pictures come with their objects: :func:`pushr.api.draw_scenario`, :meth:`pushr.api.TrialRun.figure`,
:meth:`pushr.api.ScenarioPlan.figure`, :meth:`pushr.api.LimitSweep.figure` (each a matplotlib ``Figure`` of its
own: no global backend is chosen).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from paper_figures.build import FIGURES
from pushr.api._fields import keyword_fields
from pushr.api.results import load_config, selection
from pushr.util.errors import FieldError

if TYPE_CHECKING:
    from experiments.config import ExperimentConfig
    from paper_figures.build import FigureOutput

FIGURE_NAMES: tuple[str, ...] = FIGURES  # the figures, in the order they are made


def figures(
    out: str | os.PathLike[str] = "figures",
    only: Sequence[str] | None = None,
    *,
    db: str | os.PathLike[str] | None = None,
    lab_db: str | os.PathLike[str] | None = None,
    bench: str | os.PathLike[str] | None = None,
    config: str | os.PathLike[str] | Mapping[str, Any] | ExperimentConfig | None = None,
    config_hash: str | None = None,
    where: Mapping[str, Any] | Sequence[str] | None = None,
    mu: float = 0.25,
    dpi: int = 150,
    workers: int | None = None,
    progress: bool = False,
    on_figure: Callable[[FigureOutput], None] | None = None,
) -> list[FigureOutput]:
    """Write the paper's figures into the folder ``out`` (created), each as PNG and PDF, the tables as Markdown
    and LaTeX (``pushr figures``); every file is written atomically.

    ``only``: these of :data:`FIGURE_NAMES` (default all; then a figure whose input is missing is an error, not
    skipped); ``db``: a results store (``tables``, ``ablation``, ``robustness`` need it; ``tables`` and
    ``ablation`` draw trials of one setting); ``lab_db``: the lab's store (``lab``); ``bench``: the rows of
    ``pushr mpc bench --json`` (``solvers``); ``config``: only its trials of ``db`` (and the study
    ``robustness`` draws, default the built-in ``robustness``); ``config_hash``, ``where``: choose trials of
    ``db`` (as :func:`pushr.api.read_results`); ``mu``: the friction of ``pushing``; ``dpi`` of the PNGs (10 ..
    1200); ``workers``: processes planning S4.b's 24 assignments (``ta_quality``, ``ta_simplify``; default all);
    ``on_figure``: called as each figure is done.  Each output names its ``files``, or why it was ``skipped``."""
    from paper_figures.build import build

    if only is not None and (isinstance(only, str) or not list(only)):
        raise FieldError("only", "expected a list of figure names" if isinstance(only, str) else "names no figure")
    if only is not None:
        unknown = [n for n in only if n not in FIGURE_NAMES]
        if unknown:
            raise FieldError("only", f"unknown figure {unknown[0]!r}")
    names = list(FIGURE_NAMES) if only is None else [n for n in FIGURE_NAMES if n in only]
    chosen = selection(config_hash, where)
    if chosen and db is None:
        raise FieldError("where" if where else "config_hash", "chooses trials of --db: give --db FILE")
    loaded = None
    if config is not None:
        if db is None:
            raise FieldError("config", "chooses trials of --db: give --db FILE")
        loaded = load_config(config)
    if not (math.isfinite(mu) and mu > 0.0):
        raise FieldError("mu", f"must be a number > 0, got {mu}")
    if not 10 <= dpi <= 1200:
        raise FieldError("dpi", f"must be within 10..1200, got {dpi}")
    if workers is not None and workers < 1:
        raise FieldError("workers", f"must be >= 1, got {workers}")
    with keyword_fields():
        return build(
            out,
            names,
            db=db,
            lab_db=lab_db,
            mu=mu,
            dpi=dpi,
            workers=workers or os.cpu_count() or 1,
            progress=progress,
            explicit=only is not None,
            on_figure=on_figure,
            selection=chosen,
            bench=bench,
            config=loaded,
        )
