"""benchmarks/clcbs_check.py, the independent checker of CL-CBS schedules, on hand-made plans whose verdicts are
known in closed form (CL-CBS's car: r = 3 m, one primitive r * deltat = 2.118 m, a 2 m x 3 m rectangle)."""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

SCRIPT = Path(__file__).parents[1] / "benchmarks" / "clcbs_check.py"
CONFIG = {"r": 3, "deltat": 0.706, "carWidth": 2.0, "LF": 2.0, "LB": 1.0, "obsRadius": 0.8, "mapResolution": 2.0}
STEP = 3 * 0.706  # m: one primitive


def _straight(x: float, y: float, n: int) -> list[dict[str, float]]:
    """n straight primitives along +x (yaw 0) from (x, y)."""
    return [{"x": x + k * STEP, "y": y, "yaw": 0.0, "t": k} for k in range(n + 1)]


def _instance(paths: list[list[dict[str, float]]], obstacles: list[list[float]] | None = None) -> dict[str, Any]:
    agents = [
        {
            "name": f"agent{i}",
            "start": [p[0]["x"], p[0]["y"], p[0]["yaw"]],
            "goal": [p[-1]["x"], p[-1]["y"], p[-1]["yaw"]],
        }
        for i, p in enumerate(paths)
    ]
    return {"map": {"dimensions": [50, 50], "obstacles": obstacles or []}, "agents": agents}


def _check(
    tmp_path: Path, instance: dict[str, Any], paths: list[list[dict[str, float]]]
) -> tuple[int, list[dict[str, Any]]]:
    files = {
        "instance.yaml": instance,
        "config.yaml": CONFIG,
        "output.yaml": {"schedule": {f"agent{i}": p for i, p in enumerate(paths)}},
    }
    for name, doc in files.items():
        (tmp_path / name).write_text(yaml.safe_dump(doc))
    done = subprocess.run(
        [sys.executable, str(SCRIPT), *(str(tmp_path / n) for n in files), "--json"], capture_output=True, text=True
    )
    assert done.returncode in (0, 1), done.stderr
    return done.returncode, json.loads(done.stdout)


def test_two_cars_driving_side_by_side_pass(tmp_path: Path) -> None:
    paths = [_straight(5.0, 10.0, 5), _straight(5.0, 12.5, 5)]  # 0.5 m between their sides
    assert _check(tmp_path, _instance(paths), paths) == (0, [])


def test_overlapping_cars_are_a_collision_at_the_first_time_they_overlap(tmp_path: Path) -> None:
    paths = [_straight(5.0, 10.0, 5), _straight(5.0, 11.5, 5)]  # 2 m wide, 1.5 m apart: 0.5 m x 3 m overlap
    code, found = _check(tmp_path, _instance(paths), paths)
    assert code == 1 and [v["kind"] for v in found] == ["collision"]
    assert found[0]["t"] == 0 and "1.500 m^2" in found[0]["message"]


def test_a_car_parked_at_its_goal_is_still_there_for_a_later_car(tmp_path: Path) -> None:
    # agent0 stands at its goal x = 5 + 4 STEP from the start; agent1 drives along the same line through it
    paths = [_straight(5.0 + 4 * STEP, 10.0, 0), _straight(5.0, 10.0, 6)]
    code, found = _check(tmp_path, _instance(paths), paths)
    assert code == 1 and {v["kind"] for v in found} == {"collision"}


def test_a_step_longer_than_a_primitive_and_a_right_turn_drawn_left_are_kinematics(tmp_path: Path) -> None:
    teleport = _straight(5.0, 10.0, 2)
    teleport[2]["x"] += 0.5
    # CL-CBS's yaw is clockwise: a primitive that turns by +deltat goes to -y (r sin d, -r (1 - cos d))
    d = 0.706
    right = [
        {"x": 5.0, "y": 30.0, "yaw": 0.0, "t": 0},
        {"x": 5.0 + 3 * math.sin(d), "y": 30.0 - 3 * (1 - math.cos(d)), "yaw": d, "t": 1},
    ]
    left = [
        {"x": 5.0, "y": 40.0, "yaw": 0.0, "t": 0},
        {"x": 5.0 + 3 * math.sin(d), "y": 40.0 + 3 * (1 - math.cos(d)), "yaw": d, "t": 1},
    ]
    paths = [teleport, right, left]
    code, found = _check(tmp_path, _instance(paths), paths)
    assert code == 1
    assert sorted((v["kind"], v["agents"][0], v["t"]) for v in found) == [
        ("kinematics", "agent0", 1),
        ("kinematics", "agent2", 0),
    ]


@pytest.mark.parametrize(("offset", "hit"), [(0.79, True), (0.81, False)])
def test_an_obstacle_disc_against_the_cars_side(tmp_path: Path, offset: float, hit: bool) -> None:
    """The car's left side is at y = 11; an obstacle point ``offset`` above it, under the 0.8 m radius or not. The
    car spans x - 1 .. x + 2 at x = 5, 7.12, 9.24, ...: beside the point (x = 7) at t = 0 and 1, past it after."""
    paths = [_straight(5.0, 10.0, 3)]
    code, found = _check(tmp_path, _instance(paths, [[7.0, 11.0 + offset]]), paths)
    if hit:
        # at its start the instance is at fault (no plan can help it), after that the plan
        assert code == 1 and [(v["kind"], v["t"]) for v in found] == [("start_not_free", 0), ("obstacle", 1)]
    else:
        assert (code, found) == (0, [])


def test_start_goal_and_map_bounds(tmp_path: Path) -> None:
    paths = [_straight(1.0, 10.0, 2), _straight(45.0, 20.0, 3)]  # agent1 leaves the 50 m map at x = 51.35
    instance = _instance(paths)
    instance["agents"][0]["goal"] = [20.0, 10.0, 0.0]
    code, found = _check(tmp_path, instance, paths)
    assert code == 1 and sorted({(v["kind"], v["agents"][0]) for v in found}) == [("goal", "agent0"), ("map", "agent1")]


def test_an_instance_whose_goal_is_not_free_is_found_without_a_plan() -> None:
    spec = importlib.util.spec_from_file_location("clcbs_check", SCRIPT)
    assert spec is not None and spec.loader is not None
    checker = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("clcbs_check", checker)  # its dataclass looks its module up there
    spec.loader.exec_module(checker)
    paths = [_straight(5.0, 10.0, 3)]
    instance = _instance(paths, [[5.0 + 3 * STEP + 2.5, 10.0]])  # 0.5 m ahead of the front of the car at its goal
    car = checker.Car(3.0, 0.706, 2.0, 2.0, 1.0, 0.8)
    assert [(v["kind"], v["agents"]) for v in checker.instance_faults(instance, car)] == [("goal_not_free", ["agent0"])]


def test_the_length_tolerance_follows_the_maps_print_precision(tmp_path: Path) -> None:
    """CL-CBS prints 6 significant digits: on a 300 m map a coordinate's last digit is a millimetre, so a step
    2 mm longer than a primitive is print rounding (passes) there, not on a 50 m map; 5 mm is too long on both."""
    for size, extra, passes in ((300, 0.002, True), (300, 0.005, False), (50, 0.002, False)):
        paths = [[{"x": 150.0 if size == 300 else 5.0, "y": 20.0, "yaw": 0.0, "t": 0}]]
        paths[0].append({**paths[0][0], "x": paths[0][0]["x"] + STEP + extra, "t": 1})
        instance = _instance(paths)
        instance["map"]["dimensions"] = [size, size]
        code, found = _check(tmp_path, instance, paths)
        assert (code == 0) == passes, (size, extra, found)
