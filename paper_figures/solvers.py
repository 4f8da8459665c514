"""The solvers figure: each (controller, solver)'s solve time against its accuracy, from ``pushr mpc bench --json``.

A bench file is a JSON list of rows, each with ``controller``, ``solver`` (e.g. ``ipopt``, ``sqp``,
``sqp-rti``), the solve time per call ``solve_ms_median`` and ``solve_ms_p95`` (ms), and its accuracy: the
command's speed and steering differences as the bench defines them (from a reference solve), ``dv_median``,
``dv_p95`` (m/s), ``dsteer_median``, ``dsteer_p95`` (rad); other keys are ignored.  A row without ``solver``
is a controller without an NLP solver (the sampling MPC, the OSQP LTV-MPC: ``benchmarks/bench_solvers.py``
measures them as references): it needs only the two times and is drawn as a dotted vertical line at its median
time.  Two panels share the time axis (log-scaled where the times span more than a decade): the speed error and
the steering error against the solve time (symmetric-log where the errors span more than two decades, so that
a reference solver's zero and a fast solver's 1e-5 both show).  Each row is a point at its medians with
whiskers out to its 95th percentiles (right: time; up: error); one colour per controller, one marker per solver.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import NullFormatter, ScalarFormatter

from pushr.util.errors import FieldError

NUMBERS = ("solve_ms_median", "solve_ms_p95", "dv_median", "dv_p95", "dsteer_median", "dsteer_p95")
KEYS = ("controller", "solver", *NUMBERS)
TIMES = ("solve_ms_median", "solve_ms_p95")  # all a reference row (no solver) needs besides its controller
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def load_bench(path: str | os.PathLike[str], option: str = "--bench") -> list[dict[str, Any]]:
    """The rows of a bench file, checked: a list of objects with :data:`KEYS` (names as text, figures finite
    numbers >= 0, each p95 at least its median); a one-line error on ``option`` naming the row and key."""
    where = os.fspath(path)
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FieldError(option, f"no such file {where!r} (pushr mpc bench --json writes one)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FieldError(option, f"cannot read {where!r}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise FieldError(option, f"{where!r} is not JSON: {exc.msg} at line {exc.lineno}") from None
    if not isinstance(data, list) or not data:
        raise FieldError(option, f"{where!r}: expected a non-empty list of bench rows (pushr mpc bench --json)")
    rows = []
    for i, row in enumerate(data):
        if not isinstance(row, dict):
            raise FieldError(option, f"{where!r}: row {i}: expected an object, got {type(row).__name__}")
        needed = KEYS if "solver" in row else ("controller", *TIMES)
        missing = [k for k in needed if k not in row]
        if missing:
            raise FieldError(option, f"{where!r}: row {i}: missing key {missing[0]!r} (a row has {', '.join(KEYS)})")
        for key in needed[:2] if "solver" in row else needed[:1]:
            if not isinstance(row[key], str) or not row[key]:
                raise FieldError(option, f"{where!r}: row {i}: {key}: expected a name, got {row[key]!r}")
        numbers = NUMBERS if "solver" in row else TIMES
        for key in numbers:
            value = row[key]
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
                raise FieldError(option, f"{where!r}: row {i}: {key}: expected a finite number >= 0, got {value!r}")
        for stem in ("solve_ms", "dv", "dsteer") if "solver" in row else ("solve_ms",):
            if row[f"{stem}_p95"] < row[f"{stem}_median"]:
                raise FieldError(option, f"{where!r}: row {i}: {stem}_p95 is below {stem}_median")
        rows.append({k: row.get(k) for k in KEYS})
    pairs = [(r["controller"], r["solver"]) for r in rows]
    for i, pair in enumerate(pairs):
        if pair in pairs[:i]:
            raise FieldError(option, f"{where!r}: row {i}: controller {pair[0]!r} with solver {pair[1]!r} twice")
    return rows


def solvers_figure(rows: Sequence[Mapping[str, Any]]) -> Figure:
    """The two panels (module docstring) of checked bench rows (:func:`load_bench`)."""
    references = [r for r in rows if r["solver"] is None]
    rows = [r for r in rows if r["solver"] is not None]
    controllers = list(dict.fromkeys(r["controller"] for r in [*rows, *references]))
    solvers = list(dict.fromkeys(r["solver"] for r in rows))
    colour = {c: f"C{i}" for i, c in enumerate(controllers)}
    marker = {s: MARKERS[i % len(MARKERS)] for i, s in enumerate(solvers)}
    fig = Figure(figsize=(9.0, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharex=True)
    panels = (("dv", "speed error (m/s)"), ("dsteer", "steering error (rad)"))
    for ax, (stem, label) in zip(axes, panels, strict=True):
        for r in rows:
            x, y = r["solve_ms_median"], r[f"{stem}_median"]
            ax.errorbar(
                [x],
                [y],
                xerr=[[0.0], [r["solve_ms_p95"] - x]],
                yerr=[[0.0], [r[f"{stem}_p95"] - y]],
                color=colour[r["controller"]],
                marker=marker[r["solver"]],
                ms=6,
                capsize=2,
                lw=1.0,
                ls="none",
            )
        for r in references:
            ax.axvline(r["solve_ms_median"], color=colour[r["controller"]], ls=":", lw=1.2)
        errors = [r[f"{stem}_{q}"] for r in rows for q in ("median", "p95") if r[f"{stem}_{q}"] > 0]
        if errors and max(errors) > 100.0 * min(errors):  # more than two decades: zero and 1e-5 both visible
            ax.set_yscale("symlog", linthresh=min(errors))
            ax.set_ylim(-0.5 * min(errors), 2.0 * max(errors))  # no negative errors: only zero below the range
        ax.set_ylabel(f"{label}, median (whisker: p95)")
        ax.set_xlabel("solve time per call (ms), median (whisker: p95)")
        if ax.get_yscale() == "linear":
            top = max(ax.get_ylim()[1], 1e-9)
            ax.set_ylim(-0.04 * top, top)  # a reference solver's zero error stays visible above the axis
        ax.grid(alpha=0.3, which="both")
    medians = [r["solve_ms_median"] for r in [*rows, *references]]
    lo, hi = 0.5 * min(medians), 2.0 * max(r["solve_ms_p95"] for r in [*rows, *references])
    if min(medians) > 0.0 and max(r["solve_ms_p95"] for r in rows) > 10.0 * min(medians):  # more than a decade
        axes[0].set_xscale("log")
        for ax in axes:  # plain numbers at the decades and at 2 and 5, no crowded minor labels
            ax.xaxis.set_major_formatter(ScalarFormatter())
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xticks([t for t in (0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50) if lo <= t <= hi])
    drawn = {r["controller"] for r in references}
    handles = [
        Line2D([], [], color=colour[c], ls=":" if c in drawn else "none", marker=None if c in drawn else "o", label=c)
        for c in controllers
    ]
    handles += [Line2D([], [], color="0.3", marker=marker[s], ls="none", label=s) for s in solvers]
    axes[1].legend(handles=handles, fontsize=7, frameon=False, loc="upper right")
    fig.suptitle("Solve time against accuracy per controller and solver (pushr mpc bench)", fontsize=9)
    return fig


__all__ = ["KEYS", "load_bench", "solvers_figure"]
