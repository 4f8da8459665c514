"""Pictures from a results store: the paper's ablation figure and tables, and a plot of your own.

    python examples/figure_from_store.py [OUT_DIR]

Reads ``OUT_DIR/results.sqlite`` (the store ``custom_experiment.py`` writes; run here first when it is not there
yet), draws the paper's ablation figure and tables from the trials with recovery (those figures draw one
setting) with ``pushr.figures`` into ``OUT_DIR/figures/``, and a plot of its own from the store read as a
DataFrame: each block's final distance to its goal, open loop against recovery (``OUT_DIR/block_errors.png``).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from custom_experiment import run  # the experiment of examples/custom_experiment.py
from matplotlib.figure import Figure

import pushr

out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="pushr-figures-"))
out.mkdir(parents=True, exist_ok=True)
db = out / "results.sqlite"
if not db.is_file():
    run(out)

# The paper's figures that draw a store, of one setting's trials: PNG and PDF, the tables as Markdown and LaTeX.
for made in pushr.figures(out / "figures", ["tables", "ablation"], db=db, where={"recovery": True}):
    print(f"{made.name}: {', '.join(made.files)}")

# A figure of your own: the store as a DataFrame, one row per trial (block_errors_m: block id -> m).
fig = Figure(figsize=(6, 3.5), layout="constrained")
ax = fig.subplots()
for i, recovery in enumerate((False, True)):
    trials = pushr.read_results(db, where={"recovery": recovery})
    errors = [e for per_block in trials["block_errors_m"] for e in per_block.values()]
    ax.scatter([i] * len(errors), errors, label=f"{len(trials)} trials, {trials['success'].sum()} successful")
ax.axhline(0.1, color="k", ls="--", lw=0.8, label="goal tolerance 0.1 m")
ax.set_xticks([0, 1], ["open loop", "recovery"])
ax.set_ylabel("final distance of a block to its goal (m)")
ax.legend(fontsize=7)
fig.savefig(out / "block_errors.png", dpi=100)
print(f"wrote {out}")
