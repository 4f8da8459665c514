"""The one plan type and its one loader (pushr.planning.plan): the planner's plan in process is the file's plan,
the file keeps its keys, and every bad field is refused with a one-line error naming it."""

from __future__ import annotations

import copy
import json
import math
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pushr.models.car import CarParams
from pushr.models.scenario_io import load_scenario
from pushr.planning.model import PlannerConfig
from pushr.planning.pipeline import assignment_for, plan_with_clearance
from pushr.planning.plan import Plan, PlanFormatError, load_plan
from pushr.planning.plan_file import plan_from_result
from pushr.util.errors import FieldError

FRONT = CarParams().front  # 0.36 m


@cache
def _s2a() -> Plan:
    scenario = load_scenario("S2.a")
    assignment, _ = assignment_for(scenario, "ecbs-ta")
    return plan_from_result(plan_with_clearance(scenario, assignment, PlannerConfig()))


def document() -> dict[str, Any]:
    """S2.a's plan as its file holds it (a fresh copy)."""
    return json.loads(json.dumps(_s2a().to_dict()))


def test_the_plan_in_process_is_the_plan_its_file_gives() -> None:
    """The trial builds its plan from the planner's result without JSON; a reader of the file gets the same
    document and the same robot plans, bit for bit."""
    plan = _s2a()
    doc = plan.to_dict()
    assert json.loads(json.dumps(doc)) == doc
    loaded = Plan.from_dict(json.loads(json.dumps(doc)))
    assert loaded.to_dict() == doc
    for direct, read in zip(plan.robot_plans(), loaded.robot_plans(), strict=True):
        assert direct.robot == read.robot and direct.phases == read.phases and direct.blocks == read.blocks
        assert np.array_equal(direct.times, read.times) and np.array_equal(direct.poses, read.poses)
        assert direct.car == read.car and dict(direct.limits) == dict(read.limits)
        assert dict(direct.axle_to_block) == dict(read.axle_to_block)
        assert direct.default_axle_to_block == read.default_axle_to_block


def test_the_file_keeps_its_keys_and_adds_axle_to_block() -> None:
    doc = document()
    keys = ["format", "scenario", "dt", "assignment", "car", "axle_to_block", "block_offsets", "phases", "robots"]
    assert list(doc) == [*keys, "statistics"]
    assert list(doc["car"]) == ["wheelbase", "width", "front", "rear", "block_offset", "v_max"]
    assert doc["axle_to_block"] == doc["block_offsets"] == {b["id"]: FRONT + 0.05 for b in doc["scenario"]["blocks"]}
    assert doc["car"]["block_offset"] == doc["axle_to_block"][doc["scenario"]["blocks"][0]["id"]]
    assert list(doc["phases"]) == ["approach", "push", "backoff", "wait"]
    assert list(doc["robots"]["car1"]["states"][0]) == ["t", "x", "y", "yaw", "phase", "block"]


def test_a_robots_plan_has_the_plans_car_limits_and_distances() -> None:
    plan = Plan.from_dict(document())
    car1 = plan.robot_plan("car1")
    assert car1.car.steer_max == 0.314 and car1.car.steer_push == 0.17 and car1.car.v_max == 0.4
    assert car1.limits["backoff"].reverse and not car1.limits["push"].reverse
    assert car1.axle_to_block_for("block1") == pytest.approx(0.41) and car1.size_for("block1") == pytest.approx(0.1)
    assert car1.times[1] == 0.5 and car1.poses.shape == (len(car1.times), 3)
    with pytest.raises(FieldError, match="^robot: the plan has no robot 'car9'"):
        plan.robot_plan("car9")


def _set(doc: dict[str, Any], path: tuple[Any, ...], value: Any) -> None:
    node = doc
    for key in path[:-1]:
        node = node[key]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value


_DELETE = object()
STATE = ("robots", "car1", "states", 3)
BAD = {
    "NaN x": ((*STATE, "x"), math.nan, "robots.car1.states[3].x: must be finite, got nan"),
    "string yaw": ((*STATE, "yaw"), "1.0", "robots.car1.states[3].yaw: expected a number, got '1.0'"),
    "no v_max": (("car", "v_max"), _DELETE, "car: missing key 'v_max'"),
    "bumper behind the axle": (("car", "front"), 0.2, "car.front: must be >= car.wheelbase 0.29"),
    "no push phase": (("phases", "push"), _DELETE, "phases: missing phase push"),
    "steering too far": (("phases", "wait", "steer_limit"), 1.6, "phases.wait.steer_limit: must be < pi/2 rad"),
    "unknown block": ((*STATE, "block"), "block9", "robots.car1.states[3].block: unknown block 'block9'"),
    "a 0.2 m block's D": (("axle_to_block", "block1"), 0.46, "axle_to_block.block1: 0.46 m, but a 0.1 m block"),
    "old table wrong": (("block_offsets", "block1"), 0.46, "block_offsets.block1: 0.46 m"),
    "car.block_offset negative": (("car", "block_offset"), -0.41, "car.block_offset: must be > 0, got -0.41"),
    "no robots": (("robots",), _DELETE, "plan: missing key 'robots'"),
    "unknown robot": (("robots", "car9"), {"states": []}, "robots.car9: not a robot of the scenario"),
    "statistics a list": (("statistics",), [], "statistics: expected an object, got []"),
    "wrong format": (("format",), "pushr-plan/2", "format: expected 'pushr-plan/1', got 'pushr-plan/2'"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_the_loader_names_the_bad_field_on_one_line(name: str) -> None:
    path, value, expected = BAD[name]
    doc = document()
    _set(doc, path, value)
    with pytest.raises(PlanFormatError) as info:
        Plan.from_dict(doc)
    message = str(info.value)
    assert message.startswith(expected) and "\n" not in message
    assert isinstance(info.value, FieldError) and info.value.field == expected.split(":")[0]


def test_every_problem_is_kept_and_counted_in_the_message() -> None:
    doc = document()
    for k in (2, 3, 4):
        doc["robots"]["car2"]["states"][k]["x"] = math.inf
    with pytest.raises(PlanFormatError) as info:
        Plan.from_dict(doc)
    assert info.value.lines() == [f"robots.car2.states[{k}].x: must be finite, got inf" for k in (2, 3, 4)]
    assert str(info.value) == "robots.car2.states[2].x: must be finite, got inf (and 2 more problems)"


def test_a_file_from_before_the_tables_gets_each_blocks_distance_from_its_size() -> None:
    """The one value the loader fills in, as docs/plan-format.md documents: car front + size / 2."""
    doc = document()
    del doc["axle_to_block"], doc["block_offsets"], doc["car"]["block_offset"]
    plan = Plan.from_dict(doc)
    assert {b.id: b.axle_to_block for b in plan.blocks} == {b["id"]: FRONT + 0.05 for b in doc["scenario"]["blocks"]}
    old = document()
    del old["axle_to_block"]  # the table under its old name only
    old["block_offsets"]["block1"] += 5e-7  # within the tolerance: the file's value is kept
    assert Plan.from_dict(old).block("block1").axle_to_block == old["block_offsets"]["block1"]


def test_load_plan_reads_and_checks_a_file(tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    _s2a().save(path)
    assert json.loads(path.read_text()) == document()
    assert load_plan(path).to_dict() == document()
    broken = document()
    broken["dt"] = 0
    path.write_text(json.dumps(broken))
    with pytest.raises(FieldError, match=r"^dt: must be > 0, got 0$"):
        load_plan(path)
    path.write_text('{"format": "pushr-plan/0"}')
    with pytest.raises(FieldError, match="^PLAN: .*expected 'pushr-plan/1'"):
        load_plan(path)


def test_a_plan_object_is_not_mutated_through_its_robot_plans() -> None:
    plan = Plan.from_dict(document())
    before = copy.deepcopy(plan.to_dict())
    robot = plan.robot_plan("car1")
    robot.poses[0, 0] += 1.0  # a robot plan's arrays are its own
    assert plan.to_dict() == before
