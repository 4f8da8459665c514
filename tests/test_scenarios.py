"""Scenario loading: built-ins, every upstream layout, the own format, round trips."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from experiments.scenarios import build
from pushr.models.scenario import validate
from pushr.models.scenario_io import builtin_names, import_upstream, load_scenario, parse_scenario, scenario_to_yaml
from pushr.util.errors import ScenarioError

from .scenario_docs import base, dump

# The paper's labels, upstream files and team sizes (docs/scenarios.md, "The built-in scenarios")
PAPER = {
    "S2.a": ("ex1", 2, 2),
    "S2.b": ("ex4", 2, 2),
    "S3.a": ("ex2", 3, 3),
    "S3.b": ("ex5", 3, 3),
    "S3.c": ("ex9", 3, 4),
    "S4.a": ("ex3", 4, 4),
    "S4.b": ("ex6", 4, 4),
    "S4.c": ("ex8", 4, 3),
}


def test_builtin_names_and_counts() -> None:
    assert builtin_names() == list(PAPER)
    for name, (upstream, robots, blocks) in PAPER.items():
        s = load_scenario(name)
        assert s.name == name
        assert (len(s.robots), len(s.blocks)) == (robots, blocks)
        assert s.provenance["source"] == f"{upstream}.yaml"
        assert s.workspace.bounds.as_list() == [0.0, 0.0, 4.0, 6.0]
        assert s.workspace.arena.as_list() == [-0.5, -0.5, 4.5, 6.5]
    assert load_scenario("s4.A").name == "S4.a"  # names are case-insensitive


def test_builtins_are_a_fresh_conversion_of_the_upstream_files(upstream_dir: Path, tmp_path: Path) -> None:
    assert build.main([str(upstream_dir), "--check"]) == 0
    for label in PAPER:
        assert build.convert(label, upstream_dir) == (Path(build.__file__).parent / f"{label}.yaml").read_text()


@pytest.mark.parametrize("number", range(1, 10))
def test_every_upstream_ex_file_validates(upstream_dir: Path, number: int) -> None:
    s = load_scenario(upstream_dir / f"ex{number}.yaml")
    assert s.robots and s.blocks


@pytest.mark.parametrize(
    "name",
    [
        "EX2",
        "clcbs_ros_benchmark_4cars_4x6_2wp_ex1",
        "clcbs_ros_benchmark_4cars_4x6_2wp_ex2",
        "mushr_coordination_benchmark_2cars_3x5_ex1",
        "mushr_coordination_benchmark_ex1",
        "mushr_coordination_benchmark_ex2",
        "mushr_coordination_benchmark_ex8",
        "mushr_coordination_benchmark_ex9",
    ],
)
def test_other_upstream_files_validate(upstream_dir: Path, name: str) -> None:
    assert load_scenario(upstream_dir / f"{name}.yaml").blocks


def test_waypoint_layout_gives_the_fixed_assignment(upstream_dir: Path) -> None:
    s = load_scenario(upstream_dir / "ex3.yaml")
    assert s.provenance["format"] == "upstream-waypoints"
    assert s.assignment == {"car1": ("block1",), "car2": ("block2",), "car3": ("block3",), "car4": ("block4",)}
    b = s.block("block1")
    assert (b.start, b.goal, b.push_heading, b.goal_heading) == ((1.5, 3.0), (4.0, 6.0), 1.5708, 0.0)
    assert s.robot("car2").start.as_tuple() == (2.0, 6.0, -1.5708)
    assert s.cell_size == 0.5


def test_num_agent_is_honoured(upstream_dir: Path) -> None:
    s = load_scenario(upstream_dir / "ex9.yaml")
    assert s.robot_ids == ["car1", "car2", "car3"]
    assert s.block_ids == ["block1", "block2", "block3", "block4"]
    assert s.provenance["ignored"] == ["car4"]
    assert s.assignment is None


def test_scale_becomes_the_grid_cell(upstream_dir: Path) -> None:
    assert load_scenario("S2.b").cell_size == 0.25
    assert load_scenario(upstream_dir / "ex4.yaml").cell_size == 0.25


def test_coordination_layout_matches_the_waypoint_layout(upstream_dir: Path) -> None:
    old = load_scenario(upstream_dir / "ex1.yaml")
    new = load_scenario(upstream_dir / "mushr_coordination_benchmark_ex1.yaml")
    assert new.provenance["format"] == "upstream-coordination"
    assert [r.start for r in old.robots] == [r.start for r in new.robots]
    assert [(b.start, b.goal, b.push_heading) for b in old.blocks] == [
        (b.start, b.goal, b.push_heading) for b in new.blocks
    ]


@pytest.mark.parametrize("name", list(PAPER))
def test_export_round_trip(name: str) -> None:
    s = load_scenario(name)
    again = parse_scenario(scenario_to_yaml(s), default_name="x")
    assert again == s
    assert again.provenance == s.provenance
    json.dumps(s.to_dict(), allow_nan=False)


def test_import_matches_the_builtin(upstream_dir: Path) -> None:
    scenario, text = import_upstream(upstream_dir / "ex3.yaml", name="S4.a")
    builtin = load_scenario("S4.a")
    assert scenario.robots == builtin.robots and scenario.blocks == builtin.blocks
    assert scenario.assignment == builtin.assignment
    assert parse_scenario(text) == scenario


def test_import_refuses_native_files(tmp_path: Path) -> None:
    path = tmp_path / "own.yaml"
    path.write_text(dump(base()))
    with pytest.raises(ScenarioError, match="already in the project's format"):
        import_upstream(path)


def test_native_defaults() -> None:
    s = parse_scenario(dump(base()))
    assert s.workspace.arena.as_list() == [-0.5, -0.5, 4.5, 6.5]
    assert s.block("b2").size == 0.1
    # without a push heading the task pushes from the block towards its goal
    task = s.block("b2").task
    assert task.push_heading == pytest.approx(math.atan2(2.5, 0.5))
    assert task.distance == pytest.approx(math.hypot(0.5, 2.5))
    contact = s.block("b1").task.contact_pose(0.41)
    assert contact.as_tuple() == pytest.approx((1.0, 3.0 - 0.41, 1.5708), abs=1e-4)
    assert s.block("b1").task.pre_contact_pose(0.41).y == pytest.approx(3.0 - 0.91, abs=1e-4)


def test_obstacles_and_assignment_load() -> None:
    doc = base()
    doc["workspace"]["obstacles"] = [{"id": "pillar", "center": [2.0, 2.0], "size": [0.3, 0.3], "yaw": 0.5}]
    doc["assignment"] = {"car1": ["b1", "b2"], "car2": []}
    s = parse_scenario(dump(doc))
    assert s.workspace.obstacles[0].placed().shape == (1, 6)
    assert s.assignment == {"car1": ("b1", "b2"), "car2": ()}
    assert parse_scenario(scenario_to_yaml(s)) == s


def test_perturbed_starts_copy() -> None:
    s = load_scenario("S2.a")
    moved = s.with_robot_starts(s.robot_starts() + [0.01, 0.02, 0.0])
    assert moved.robot("car1").start.as_tuple() == pytest.approx((0.01, 0.02, 1.5708))
    assert s.robot("car1").start.x == 0.0
    validate(moved)
