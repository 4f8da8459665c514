"""Every invalid input of issue 2 item 5: a one-line message naming the field, exit code 2."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from .scenario_docs import base, dump

Doc = dict[str, Any]


def _set(path: list[Any], value: Any) -> Callable[[Doc], None]:
    def mutate(doc: Doc) -> None:
        node: Any = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return mutate


def _delete(path: list[Any]) -> Callable[[Doc], None]:
    def mutate(doc: Doc) -> None:
        node: Any = doc
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]

    return mutate


def _update(path: list[Any], **fields: Any) -> Callable[[Doc], None]:
    def mutate(doc: Doc) -> None:
        node: Any = doc
        for key in path:
            node = node[key]
        node.update(fields)

    return mutate


def _all(*mutations: Callable[[Doc], None]) -> Callable[[Doc], None]:
    def mutate(doc: Doc) -> None:
        for m in mutations:
            m(doc)

    return mutate


CASES: list[tuple[str, Callable[[Doc], None], str]] = [
    ("unknown top-level key", _set(["colour"], "red"), "colour: unknown key"),
    ("unknown robot key", _set(["robots", 0, "speed"], 1), "robots[0].speed: unknown key"),
    ("missing robots", _delete(["robots"]), "robots: missing required key"),
    ("missing block goal", _delete(["blocks", 1, "goal"]), "blocks[1].goal: missing required key"),
    ("missing bounds", _delete(["workspace", "bounds"]), "workspace.bounds: missing required key"),
    ("start is a string", _set(["robots", 1, "start"], "0 0 0"), "robots[1].start: expected [x, y, yaw], got string"),
    (
        "start too short",
        _set(["robots", 1, "start"], [1, 2]),
        "robots[1].start: expected [x, y, yaw] (3 numbers), got 2",
    ),
    (
        "coordinate is a boolean",
        _set(["blocks", 0, "start"], [True, 3.0]),
        "blocks[0].start[0]: expected a number, got boolean true",
    ),
    ("id is a number", _set(["robots", 0, "id"], 7), "robots[0].id: expected an id string, got number 7"),
    ("robots is a mapping", _set(["robots"], {"car1": [0, 0, 0]}), "robots: expected a list, got a mapping"),
    ("NaN coordinate", _set(["blocks", 0, "goal"], [math.nan, 5.0]), "blocks[0].goal[0]: must be finite, got nan"),
    (
        "inf coordinate",
        _set(["robots", 0, "start"], [0.5, math.inf, 0.0]),
        "robots[0].start[1]: must be finite, got inf",
    ),
    ("NaN heading", _set(["blocks", 0, "push_heading"], math.nan), "blocks[0].push_heading: must be finite"),
    ("duplicate robot id", _set(["robots", 1, "id"], "car1"), "robots[1].id: duplicate id 'car1'"),
    ("duplicate block id", _set(["blocks", 1, "id"], "b1"), "blocks[1].id: duplicate id 'b1'"),
    (
        "block id equals robot id",
        _set(["blocks", 1, "id"], "car2"),
        "blocks[1].id: id 'car2' is already used in robots",
    ),
    ("zero robots", _set(["robots"], []), "robots: at least one robot is required"),
    ("zero blocks", _set(["blocks"], []), "blocks: at least one block is required"),
    (
        "block outside bounds",
        _set(["blocks", 0, "start"], [4.2, 3.0]),
        "blocks[b1].start: [4.2, 3] is outside workspace.bounds",
    ),
    (
        "goal outside bounds",
        _set(["blocks", 1, "goal"], [3.5, 6.01]),
        "blocks[b2].goal: [3.5, 6.01] is outside workspace.bounds",
    ),
    (
        "blocks overlapping",
        _set(["blocks", 1, "start"], [1.05, 3.05]),
        "blocks[b2].start: [1.05, 3.05] overlaps block 'b1'",
    ),
    (
        "two blocks share a goal",
        _set(["blocks", 1, "goal"], [0.5, 5.5]),
        "blocks[b2].goal: [0.5, 5.5] overlaps the goal of block 'b1'",
    ),
    (
        "goals overlapping",
        _set(["blocks", 1, "goal"], [0.55, 5.45]),
        "blocks[b2].goal: [0.55, 5.45] overlaps the goal of block 'b1'",
    ),
    (
        "robots overlapping",
        _set(["robots", 1, "start"], [0.6, 0.6, 0.0]),
        "robots[car2].start: car footprint overlaps robot 'car1'",
    ),
    (
        "robot on a block",
        _set(["robots", 1, "start"], [1.0, 2.8, 1.5708]),
        "robots[car2].start: car footprint overlaps block 'b1'",
    ),
    (
        "robot leaves the arena",
        _set(["robots", 0, "start"], [-0.45, 3.0, 0.0]),
        "robots[car1].start: car footprint leaves workspace.arena",
    ),
    (
        "goal equals start",
        _set(["blocks", 1, "goal"], [3.0, 3.0]),
        "blocks[b2].goal: [3, 3] coincides with the block's start",
    ),
    (
        "arena smaller than bounds",
        _set(["workspace", "arena"], [0, 0, 3, 6]),
        "workspace.arena: [0.0, 0.0, 3.0, 6.0] must contain workspace.bounds",
    ),
    (
        "empty bounds",
        _set(["workspace", "bounds"], [0, 0, 0, 6]),
        "workspace.bounds: needs xmax > xmin and ymax > ymin",
    ),
    ("wrong format", _set(["format"], "pushr-scenario/9"), "format: unsupported format string 'pushr-scenario/9'"),
    ("unknown robot in assignment", _set(["assignment"], {"car9": ["b1"]}), "assignment.car9: unknown robot id 'car9'"),
    (
        "block assigned twice",
        _set(["assignment"], {"car1": ["b1", "b2"], "car2": ["b1"]}),
        "assignment.car2: block 'b1' is already assigned to 'car1'",
    ),
    (
        "block not assigned",
        _set(["assignment"], {"car1": ["b1"]}),
        "assignment: block 'b2' is not assigned to any robot",
    ),
    ("negative block size", _set(["blocks", 0, "size"], -0.1), "blocks[0].size: must be > 0"),
    (
        "obstacle on a block",
        _set(["workspace", "obstacles"], [{"id": "o1", "center": [1.0, 3.0], "size": [0.5, 0.5]}]),
        "blocks[b1].start: overlaps obstacle 'o1'",
    ),
    ("huge integer", _set(["robots", 0, "start"], [10**400, 0, 0]), "robots[0].start[0]: number is too large"),
    # Issue 17 item 6: the poses the planner must reach to push a block (push heading: b1's 1.5708, b2's towards
    # its goal; delivery heading: towards the goal) must hold the car inside the arena and off obstacles.
    (
        "block too near the edge: pre-contact pose outside the arena",
        _set(["blocks", 1, "start"], [3.0, 0.2]),  # pushed towards [3.5, 5.5]: the car starts 0.91 m below it
        "blocks[b2].start: car footprint at the pre-contact pose [2.915, -0.706, 1.4767] (0.5 m run-in before "
        "contact, push heading 1.4767 rad) leaves workspace.arena [-0.5, -0.5, 4.5, 6.5]",
    ),
    (
        "contact pose outside a tight arena",
        _all(
            _update(["workspace"], arena=[-0.1, -0.1, 4.1, 6.1]),
            _update(["blocks", 0], start=[1.0, 0.3], goal=[1.0, 3.0]),
        ),
        "blocks[b1].start: car footprint at the contact pose [1.000, -0.110, 1.5708]",  # rear end at y = -0.19
    ),
    (
        "run-in crosses an obstacle between the pre-contact and contact poses",
        # b1's car spans y 2.01..2.45 at the pre-contact pose and 2.51..2.95 at contact: the wall lies between
        _set(["workspace", "obstacles"], [{"id": "sill", "center": [1.0, 2.48], "size": [0.5, 0.04]}]),
        "blocks[b1].start: car footprint on the 0.5 m run-in to contact (push heading 1.5708 rad) "
        "overlaps obstacle 'sill'",
    ),
    (
        "delivery pose on an obstacle",
        # b1 is delivered to [0.5, 5.5] heading 1.7682 rad: the car's rear axle is at [0.580, 5.098]
        _set(["workspace", "obstacles"], [{"id": "post", "center": [0.6, 5.0], "size": [0.1, 0.1]}]),
        "blocks[b1].goal: car footprint with the block at the delivery pose [0.580, 5.098, 1.7682] "
        "(delivery heading 1.7682 rad) overlaps obstacle 'post'",
    ),
    (
        "delivery pose outside the arena for the given goal heading",
        # delivered facing down onto the top edge: the car's rear axle 0.41 m above it, the arena 0.3 m
        _all(
            _update(["workspace"], arena=[-0.5, -0.5, 4.5, 6.3]),
            _update(["blocks", 1], goal=[3.5, 6.0], goal_heading=-1.5708),
        ),
        "blocks[b2].goal: car footprint with the block at the delivery pose [3.500, 6.410, -1.5708]",
    ),
]


@pytest.mark.parametrize(("mutate", "message"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_invalid_scenario_cli(cli, tmp_path: Path, mutate: Callable[[Doc], None], message: str) -> None:
    doc = base()
    mutate(doc)
    path = tmp_path / "bad.yaml"
    path.write_text(dump(doc))
    result = cli("scenario", "validate", str(path))
    assert result.code == 2, result
    assert result.out == ""
    lines = result.err.strip().splitlines()
    assert len(lines) == 1, result.err
    assert lines[0].startswith("pushr: error: "), lines[0]
    assert message in lines[0], lines[0]
    assert "Traceback" not in result.err


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "file: empty document"),
        ("[1, 2, 3]", "file: expected a mapping, got a list of 3"),
        ("robots: [\n", "file: invalid YAML at line 2"),
        (
            "workspace: {bounds: [0, 0, 4, 6]}\nworkspace: {bounds: [0, 0, 4, 6]}\nrobots: []\nblocks: []\n",
            "file: invalid YAML at line 2, column 1: duplicate key 'workspace'",
        ),
        ("just: text\n", "file: not a scenario"),
        ("car1: [0, 0, 0]\ncar1: [1, 1, 0]\n", "duplicate key 'car1'"),
        (
            "num_agent: 3\nminx: 0\nminy: 0\nmaxx: 4\nmaxy: 6\ncar1: [0, 0, 0]\ntask1: [[1, 1, 0], [2, 2, 0]]\n",
            "num_agent: says 3 agents but the file lists 1",
        ),
        (
            "minx: 0\nminy: 0\nmaxx: 4\nmaxy: 6\ncar1: {start: [0, 0, 0], waypoints: [[1, 1, 0]]}\n",
            "car1.waypoints: expected pairs",
        ),
        ("minx: 0\nminy: 0\nmaxx: 4\ncar1: [0, 0, 0]\ntask1: [[1, 1, 0], [2, 2, 0]]\n", "maxy: missing required key"),
        (
            "minx: 0\nminy: 0\nmaxx: 4\nmaxy: 6\ncar1: [0, 0, 0]\ntask1: [[1, 1, 0], [2, 2, 0]]\nobstacles: []\n",
            "obstacles: unknown key in an upstream benchmark",
        ),
        (
            "minx: 0\nminy: 0\nmaxx: 4\nmaxy: 6\ncar1: [0, 0, 0]\ntask1: [[1, 1, 0], [9, 2, 0]]\n",
            "blocks[block1].goal: [9, 2] is outside workspace.bounds",
        ),
        ("!!python/object:os.system {}\n", "file: invalid YAML"),
    ],
)
def test_invalid_text_cli(cli, tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    result = cli("scenario", "validate", str(path))
    assert result.code == 2
    assert len(result.err.strip().splitlines()) == 1, result.err
    assert message in result.err, result.err


def test_missing_file_and_directory(cli, tmp_path: Path) -> None:
    result = cli("scenario", "validate", str(tmp_path / "nope.yaml"))
    assert result.code == 2 and "SCENARIO: no built-in scenario or file named" in result.err
    result = cli("scenario", "validate", str(tmp_path))
    assert result.code == 2 and "is not a file" in result.err


def test_binary_file(cli, tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_bytes(b"\xff\xfe\x00garbage")
    result = cli("scenario", "validate", str(path))
    assert result.code == 2 and "file: not UTF-8 text" in result.err


def test_the_push_pose_check_uses_the_planners_headings() -> None:
    """The planner pushes a block on one heading and delivers it on one (pushr.planning.model.build_legs):
    validation checks exactly those poses, so a block by the edge is fine when pushed along the edge and refused
    when pushed away from it."""
    from pushr.models.scenario_io import parse_scenario
    from pushr.planning.model import PlannerConfig, build_legs
    from pushr.util.errors import ScenarioError

    along = base()
    along["blocks"][1].update(start=[3.0, 0.2], goal=[3.8, 0.2])  # heading 0: the car waits at x = 2.09, y = 0.2
    scenario = parse_scenario(dump(along))
    away = base()
    away["blocks"][1].update(start=[3.0, 0.2], goal=[3.8, 0.2], push_heading=math.pi / 2)
    with pytest.raises(ScenarioError, match=r"^blocks\[b2\]\.start: car footprint at the pre-contact pose"):
        parse_scenario(dump(away))
    # The poses validation checks are the planner's leg goals and run-in end, to the micrometre.
    config = PlannerConfig()
    b2 = scenario.block("b2")
    offset = config.car.axle_to_block(b2.size)
    approach, push = build_legs(scenario, ["b2"], config)
    assert approach.goal == pytest.approx(b2.task.pre_contact_pose(offset).as_tuple(), abs=1e-6)
    assert approach.connector[-1] == pytest.approx(b2.task.contact_pose(offset).as_tuple(), abs=1e-6)
    assert push.goal == pytest.approx(b2.task.delivery_pose(offset).as_tuple(), abs=1e-6)
    assert approach.goal == pytest.approx((3.0 - 0.91, 0.2, 0.0), abs=1e-9)  # 0.41 m contact + 0.5 m run-in
    assert config.run_in == 0.5
