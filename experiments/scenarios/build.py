"""Regenerate the built-in scenario files from the upstream PuSHR benchmarks.

    python -m experiments.scenarios.build UPSTREAM_DIR [--out DIR] [--check]

UPSTREAM_DIR holds the raw upstream files (for example
``tests/data/upstream_pushr``).  The label-to-file mapping follows from the
robot/block counts (docs/scenarios.md; the letter order inside a
group is inferred, as upstream never states it).  ``--check`` compares instead
of writing and exits 1 when a committed file differs from a fresh conversion.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from pushr.models.scenario_io import import_upstream, scenario_to_yaml
from pushr.util.atomic import write_text
from pushr.util.errors import PushrError

UPSTREAM_REPOSITORY = "github.com/prl-mushr/mushr_pixelart_mpc"
UPSTREAM_COMMIT = "21598184ead10bc4ba84a285510d973cb0e83d10"  # branch devel, pinned by prl-mushr/pushr@858747b

# paper label -> (upstream file, note)
PAPER_SCENARIOS: dict[str, tuple[str, str]] = {
    "S2.a": ("ex1.yaml", ""),
    "S2.b": ("ex4.yaml", "written at scale 4: a 0.25 m task-assignment grid"),
    "S3.a": ("ex2.yaml", ""),
    "S3.b": ("ex5.yaml", ""),
    "S3.c": ("ex9.yaml", "the file lists a 4th car; num_agent is 3"),
    "S4.a": ("ex3.yaml", ""),
    "S4.b": ("ex6.yaml", ""),
    "S4.c": ("ex8.yaml", ""),
}

HEADER = (
    "# Built-in scenario {label} of the PuSHR paper, converted from the upstream benchmark {file}.\n"
    "# Regenerate with: python -m experiments.scenarios.build UPSTREAM_DIR\n"
)


def convert(label: str, upstream_dir: Path) -> str:
    """The YAML text of built-in scenario ``label`` converted from ``upstream_dir``."""
    file, note = PAPER_SCENARIOS[label]
    provenance = {
        "paper_label": label,
        "repository": UPSTREAM_REPOSITORY,
        "commit": UPSTREAM_COMMIT,
        "path": f"benchmarks/{file}",
    }
    if note:
        provenance["note"] = note
    scenario, _ = import_upstream(upstream_dir / file, name=label, provenance=provenance)
    counts = f"{len(scenario.robots)} robots, {len(scenario.blocks)} blocks"
    scenario = replace(
        scenario, description=f"PuSHR paper scenario {label}: {counts} (upstream {file.removesuffix('.yaml')})"
    )
    return HEADER.format(label=label, file=file) + scenario_to_yaml(scenario)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.scenarios.build", description=__doc__.split("\n")[1])
    parser.add_argument("upstream_dir", type=Path)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent)
    parser.add_argument("--check", action="store_true", help="compare with the files in --out instead of writing")
    args = parser.parse_args(argv)
    stale = []
    try:
        for label in PAPER_SCENARIOS:
            text = convert(label, args.upstream_dir)
            target = args.out / f"{label}.yaml"
            if args.check:
                if not target.exists() or target.read_text(encoding="utf-8") != text:
                    stale.append(label)
            else:
                write_text(target, text)
                print(f"wrote {target}")
    except PushrError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_code
    if stale:
        print(f"out of date: {', '.join(stale)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
