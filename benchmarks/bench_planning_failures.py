"""How fast impossible pushes are refused (issue 17 item 6).

    python benchmarks/bench_planning_failures.py [--repeat 5] [--json]

1. ``load_scenario`` (the validator) refusing a block 0.2 m from the arena's edge whose pre-contact pose puts the
   car outside the arena, and accepting S4.a (the cost of the push-pose checks on a valid scenario).
2. The planner (``plan_with_clearance``, default settings: the attempt with clearance, then the fallback) given
   scenarios it cannot push: the same edge block built without validation; a valid scenario where another robot's
   block rests on the run-in; a robot whose second block's pre-contact pose is where it delivers its first.
   Each fails before searching; the time is to the ``PlanningFailed``.
3. A leg the search must give up on (a delivery facing out of a tight arena, every pose free):
   ``max_expansions`` 2,000, for comparison with the checks above.

Median wall time of ``--repeat`` runs (after one warm-up), milliseconds.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import yaml

from pushr.models.pose import Pose
from pushr.models.scenario import Block, Robot, Scenario
from pushr.models.scenario_io import load_scenario, parse_scenario
from pushr.models.workspace import Rect, Workspace
from pushr.planning.clcbs import PlanningFailed, plan_scenario
from pushr.planning.model import PlannerConfig
from pushr.planning.pipeline import plan_with_clearance
from pushr.util.errors import PushrError, ScenarioError

EDGE_DOC = {
    "workspace": {"bounds": [0, 0, 4, 6]},
    "robots": [{"id": "car1", "start": [1.0, 1.0, math.pi / 2]}],
    "blocks": [{"id": "block1", "start": [3.0, 0.2], "goal": [3.0, 3.0]}],
}
BLOCKED_RUN_IN = Path(__file__).resolve().parents[1] / "tests" / "data" / "planning_failures" / "blocked_run_in.yaml"
BACKOFF_ONTO_DELIVERED = BLOCKED_RUN_IN.with_name("backoff_onto_delivered.yaml")
OUTWARD_DELIVERY = {
    "workspace": {"bounds": [0, 0, 4, 6], "arena": [-0.1, -0.1, 4.1, 6.1]},
    "robots": [{"id": "car1", "start": [2.0, 1.0, math.pi / 2]}],
    "blocks": [
        {"id": "b1", "start": [2.0, 3.0], "goal": [0.0, 3.0], "push_heading": math.pi / 2, "goal_heading": math.pi}
    ],
}


def edge_unvalidated() -> Scenario:
    return Scenario(
        "edge",
        Workspace.from_bounds(Rect(0.0, 0.0, 4.0, 6.0)),
        (Robot("car1", Pose(1.0, 1.0, math.pi / 2)),),
        (Block("block1", (3.0, 0.2), (3.0, 3.0)),),
    )


def median_ms(action: Callable[[], object], expect: type[BaseException] | None, repeat: int) -> tuple[float, str]:
    """(median ms, the message of the expected exception or 'ok') of ``action`` over ``repeat`` runs."""
    outcome = "ok"
    times = []
    for i in range(repeat + 1):
        t0 = time.perf_counter()
        try:
            action()
        except PushrError as exc:
            if expect is None or not isinstance(exc, expect):
                raise
            outcome = str(exc)
        else:
            if expect is not None:
                raise AssertionError(f"expected {expect.__name__}")
        if i:  # the first run warms up imports and numba kernels
            times.append(1e3 * (time.perf_counter() - t0))
    return statistics.median(times), outcome


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        edge_file = Path(tmp) / "edge.yaml"
        edge_file.write_text(yaml.safe_dump(EDGE_DOC))
        config = PlannerConfig()
        blocked = load_scenario(BLOCKED_RUN_IN)
        backoff = load_scenario(BACKOFF_ONTO_DELIVERED)
        outward = parse_scenario(yaml.safe_dump(OUTWARD_DELIVERY))
        cases: list[tuple[str, Callable[[], object], type[BaseException] | None]] = [
            ("validate: block by the edge (refused)", lambda: load_scenario(edge_file), ScenarioError),
            ("validate: S4.a (accepted)", lambda: load_scenario("S4.a"), None),
            (
                "plan: edge block, unvalidated",
                lambda: plan_with_clearance(edge_unvalidated(), {"car1": ["block1"]}, config),
                PlanningFailed,
            ),
            (
                "plan: another robot's block on the run-in",
                lambda: plan_with_clearance(blocked, {"car1": ["b1"], "car2": ["b2"]}, config),
                PlanningFailed,
            ),
            (
                "plan: backoff onto a delivered block",
                lambda: plan_with_clearance(backoff, {"car1": ["b1", "b2"]}, config),
                PlanningFailed,
            ),
            (
                "plan: search gives up (2,000 expansions)",
                lambda: plan_scenario(outward, {"car1": ["b1"]}, PlannerConfig(max_expansions=2000), time_limit=60),
                PlanningFailed,
            ),
        ]
        for name, action, expect in cases:
            ms, outcome = median_ms(action, expect, args.repeat)
            rows.append({"case": name, "median_ms": round(ms, 2), "outcome": outcome})
    if args.json:
        json.dump(rows, sys.stdout, indent=1)
        print()
        return 0
    print(f"{'case':<44} {'median ms':>10}  outcome")
    for r in rows:
        print(f"{r['case']:<44} {r['median_ms']:>10.2f}  {r['outcome']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
