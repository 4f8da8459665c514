"""Trials as MCAP files for Foxglove (``pushr run --mcap``, ``pushr lab run --mcap``; pushr.metrics.mcap_log):
each file read back with the ``mcap`` reader, every channel's topic, schema and message count checked against
the trial, and messages decoded and compared with the trial's log."""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

import pushr.trial.run
from pushr.metrics.mcap_log import (
    CAR_HEIGHT,
    EPOCH_NS,
    TrialRecording,
    check_mcap_path,
    write_trial_mcap,
)
from pushr.metrics.trial import GOAL_TOLERANCE
from pushr.metrics.trial_log import read_trial_log
from pushr.models.car import CarParams
from pushr.models.scenario_io import load_scenario
from pushr.trial.recording import trial_recording
from pushr.trial.run import TrialResult
from pushr.util.errors import FieldError

from .test_trial_gif import never_ran


class Mcap:
    """An MCAP file as read back: per topic its schema name, schema and message encodings, message count (the
    summary's statistics), and its messages in log-time order as (log time ns, publish time ns, decoded)."""

    def __init__(self, path: Path) -> None:
        with open(path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            assert summary is not None and summary.statistics is not None
            self.channels = {
                ch.topic: (
                    summary.schemas[ch.schema_id].name,
                    summary.schemas[ch.schema_id].encoding,
                    ch.message_encoding,
                    summary.statistics.channel_message_counts.get(cid, 0),
                )
                for cid, ch in summary.channels.items()
            }
            self.metadata = {record.name: dict(record.metadata) for record in reader.iter_metadata()}
            self.messages: dict[str, list[tuple[int, int, Any]]] = defaultdict(list)
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                if channel.message_encoding == "json":
                    decoded: Any = json.loads(message.data)
                else:
                    decoded = DecoderFactory().decoder_for(channel.message_encoding, schema)(message.data)  # type: ignore[misc]
                self.messages[channel.topic].append((message.log_time, message.publish_time, decoded))

    def counts(self) -> dict[str, int]:
        return {topic: count for topic, (_, _, _, count) in self.channels.items()}

    def schemas(self) -> dict[str, str]:
        return {topic: name for topic, (name, _, _, _) in self.channels.items()}


def _yaw(q: Any) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def _expected_schemas(robots: list[str], blocks: list[str], commands: bool) -> dict[str, str]:
    topics = {
        "/scene/world": "foxglove.SceneUpdate",
        "/scene/plans": "foxglove.SceneUpdate",
        "/scene/bodies": "foxglove.SceneUpdate",
        "/tf": "foxglove.FrameTransforms",
        "/log": "foxglove.Log",
    }
    for robot in robots:
        topics[f"/robots/{robot}/pose"] = "foxglove.PoseInFrame"
        if commands:
            topics[f"/robots/{robot}/command"] = "pushr.Command"
            topics[f"/robots/{robot}/solve_ms"] = "pushr.SolveTime"
    topics |= {f"/blocks/{block}/pose": "foxglove.PoseInFrame" for block in blocks}
    return topics


def test_pushr_run_s4a_mcap_reads_back_with_every_channel_and_the_logs_values(
    cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, trials: list[TrialResult]
) -> None:
    monkeypatch.chdir(tmp_path)  # relative paths, as a user types them
    result = cli("run", "S4.a", "--mcap", "out/trial.mcap", "--log", "out/trial.parquet", "--json")
    assert result.code == 0, result.err
    summary = json.loads(result.out)
    assert summary["outputs"] == {"log": "out/trial.parquet", "mcap": "out/trial.mcap"}
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["trial.mcap", "trial.parquet"]  # no temporaries
    (trial,) = trials
    assert trial.log is not None
    robots, blocks = trial.perturbed.robot_ids, trial.perturbed.block_ids
    k = len(trial.log.times)  # control periods; the log has k + 1 samples (the state after the last)
    table = read_trial_log(tmp_path / "out" / "trial.parquet")
    file = Mcap(tmp_path / "out" / "trial.mcap")

    # every channel, its schema and its count
    assert file.schemas() == _expected_schemas(robots, blocks, commands=True)
    protobuf = {t for t, (_, enc, msg, _) in file.channels.items() if (enc, msg) == ("protobuf", "protobuf")}
    json_channels = {t for t, (_, enc, msg, _) in file.channels.items() if (enc, msg) == ("jsonschema", "json")}
    assert protobuf | json_channels == set(file.channels) and len(json_channels) == 2 * len(robots)
    want = {"/scene/world": 1, "/scene/plans": 1 + len({r.time for r in trial.repairs if r.plans}), "/tf": k + 1}
    want |= {"/scene/bodies": k + 1, "/log": 2 + len(trial.repairs)}
    want |= {f"/robots/{r}/pose": k + 1 for r in robots} | {f"/blocks/{b}/pose": k + 1 for b in blocks}
    want |= {f"/robots/{r}/command": k for r in robots} | {f"/robots/{r}/solve_ms": k for r in robots}
    assert file.counts() == want
    assert {topic: len(messages) for topic, messages in file.messages.items()} == want

    # the poses are the log table's, at its times (ns since the epoch), message stamps and log times alike
    for entity, ids in (("robot", robots), ("block", blocks)):
        for name in ids:
            rows = table[(table["entity"] == entity) & (table["id"] == name)]
            got = file.messages[f"/{entity}s/{name}/pose"]
            times = np.array([ns for ns, _, _ in got])
            np.testing.assert_array_equal(times, EPOCH_NS + np.round(rows["t"].to_numpy() * 1e9).astype(np.int64))
            assert all(ns == publish for ns, publish, _ in got)
            stamps = [m.timestamp.seconds * 10**9 + m.timestamp.nanos for _, _, m in got]
            np.testing.assert_array_equal(stamps, times)
            assert {m.frame_id for _, _, m in got} == {"world"}
            xy = np.array([(m.pose.position.x, m.pose.position.y) for _, _, m in got])
            np.testing.assert_allclose(xy, rows[["x", "y"]].to_numpy(), atol=1e-12)
            yaw = np.array([_yaw(m.pose.orientation) for _, _, m in got])
            np.testing.assert_allclose(_wrap(yaw - rows["yaw"].to_numpy()), 0.0, atol=1e-9)

    # commands and solve times: the log's, per control period
    for i, robot in enumerate(robots):
        commands = file.messages[f"/robots/{robot}/command"]
        np.testing.assert_allclose([(m["v"], m["steer"]) for _, _, m in commands], trial.log.commands[:, i])
        solve = [m["ms"] for _, _, m in file.messages[f"/robots/{robot}/solve_ms"]]
        np.testing.assert_allclose(solve, trial.log.solve_ms[:, i])
        assert [ns for ns, _, _ in commands] == [EPOCH_NS + round(t * 1e9) for t in trial.log.times]

    # the cars as boxes of their footprint about the rear axle; the blocks as cubes of their size, who pushes them
    car = trial.robot_plans[0].car
    _, _, bodies = file.messages["/scene/bodies"][-1]
    entities = {e.id: e for e in bodies.entities}
    assert set(entities) == {f"car/{r}" for r in robots} | {f"block/{b}" for b in blocks}
    for i, robot in enumerate(robots):
        (box,) = entities[f"car/{robot}"].cubes
        x, y, yaw = trial.log.final_poses[i]
        ahead = 0.5 * (car.front - car.rear_overhang)
        assert (box.size.x, box.size.y, box.size.z) == pytest.approx(
            (car.front + car.rear_overhang, car.width, CAR_HEIGHT)
        )
        assert (box.pose.position.x, box.pose.position.y) == pytest.approx(
            (x + ahead * math.cos(yaw), y + ahead * math.sin(yaw)), abs=1e-12
        )
        assert entities[f"car/{robot}"].texts[0].text == robot
    pushers = {e.id: {kv.key: kv.value for kv in e.metadata}.get("pushed_by") for e in bodies.entities}
    for j, block in enumerate(trial.perturbed.blocks):
        (cube,) = entities[f"block/{block.id}"].cubes
        assert cube.size.x == cube.size.y == cube.size.z == pytest.approx(block.size)
        assert (cube.pose.position.x, cube.pose.position.y) == pytest.approx(tuple(trial.log.final_block_poses[j, :2]))
        final = int(trial.log.final_block_contact[j])
        assert pushers[f"block/{block.id}"] == (robots[final] if final >= 0 else "")
    # somewhere in the run each block was on a bumper: the scene says whose, as the log table does
    pushed = {
        {kv.key: kv.value for kv in e.metadata}["pushed_by"]
        for _, _, update in file.messages["/scene/bodies"]
        for e in update.entities
        if e.id.startswith("block/")
    }
    assert pushed == set(table.loc[table["entity"] == "block", "contact"]) == {"", *robots}

    # the world: the arena's edge, a goal disc per block at its goal; the plan every robot was given
    _, _, world = file.messages["/scene/world"][0]
    ids = [e.id for e in world.entities]
    assert ids == ["arena", *(f"goal/{b}" for b in blocks)]
    arena = trial.perturbed.workspace.arena
    corners = [(p.x, p.y) for p in world.entities[0].lines[0].points]
    assert corners == [
        (arena.xmin, arena.ymin),
        (arena.xmax, arena.ymin),
        (arena.xmax, arena.ymax),
        (arena.xmin, arena.ymax),
    ]
    for entity, block in zip(world.entities[1:], trial.perturbed.blocks, strict=True):
        (disc,) = entity.cylinders
        assert (disc.pose.position.x, disc.pose.position.y) == pytest.approx(block.goal)
        assert disc.size.x == pytest.approx(2 * GOAL_TOLERANCE)
    ns, _, plans = file.messages["/scene/plans"][0]
    assert ns == EPOCH_NS
    lines = {e.id: e.lines[0] for e in plans.entities}
    assert set(lines) == {f"plan/{r}" for r in robots}
    for plan in trial.robot_plans:
        points = np.array([(p.x, p.y) for p in lines[f"plan/{plan.robot}"].points])
        np.testing.assert_allclose(points, plan.poses[:, :2], atol=1e-12)

    # the log: the start, then the end with the outcome; the file's metadata names the trial
    texts = [(ns, m.name, m.message, m.level) for ns, _, m in file.messages["/log"]]
    assert texts[0][:2] == (EPOCH_NS, "trial") and texts[0][2].startswith("S4.a: trial starts")
    end_ns, name, message, level = texts[-1]
    assert end_ns == EPOCH_NS + round(trial.log.end_time * 1e9) and name == "trial"
    assert (f"makespan {summary['makespan_s']:.2f} s" in message) == summary["success"]
    assert level == (2 if summary["success"] else 4)  # foxglove.Log INFO / ERROR
    meta = file.metadata["pushr"]
    assert (meta["scenario"], meta["system"], meta["plant"], meta["seed"]) == ("S4.a", "pushr", "kinematic", "0")
    assert meta["success"] == str(summary["success"]).lower() and meta["robots"] == ",".join(robots)


@pytest.mark.parametrize("name", ["trial.txt", "trial", "trial.mcap.gz"])
def test_pushr_run_refuses_an_mcap_path_that_is_not_mcap_before_the_trial(
    cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name: str
) -> None:
    def never(*_a: Any, **_k: Any) -> None:
        raise AssertionError("the trial ran despite bad input")

    monkeypatch.setattr(pushr.trial.run, "run_trial", never)
    result = cli("run", "S2.a", "--mcap", str(tmp_path / name))
    assert result.code == 2 and result.out == ""
    lines = result.err.strip().splitlines()
    assert lines == [f"pushr: error: --mcap: expected a .mcap file, got '{name}'"]
    assert list(tmp_path.iterdir()) == []  # nothing written
    (tmp_path / "dir.mcap").mkdir()
    result = cli("run", "S2.a", "--mcap", str(tmp_path / "dir.mcap"))
    assert result.code == 2 and "--mcap:" in result.err and "is a directory" in result.err


def test_a_trial_that_never_ran_has_its_scene_and_its_failure(tmp_path: Path) -> None:
    rec = trial_recording(never_ran("S2.a"))
    assert len(rec.times) == 0 and rec.commands is None
    path = write_trial_mcap(rec, tmp_path / "failed.mcap")
    file = Mcap(path)
    assert file.counts() == {"/log": 2, "/scene/world": 1}
    (_, _, start), (_, _, end) = file.messages["/log"]
    assert start.message == "S2.a: trial starts (system pushr, plant kinematic, seed 0)"
    assert end.message == "trial over at 0.00 s: FAILED, planning_failed: no plan" and end.level == 4


def test_a_recording_refuses_arrays_that_do_not_match_its_scenario() -> None:
    scenario = load_scenario("S2.a")  # two robots, two blocks
    good = {"times": np.zeros(3), "poses": np.zeros((3, 2, 3)), "block_poses": np.zeros((3, 2, 3))}
    TrialRecording(scenario=scenario, car=CarParams(), **good)
    for bad, match in (
        ({"poses": np.zeros((3, 1, 3))}, "poses"),
        ({"block_poses": np.zeros((2, 2, 3))}, "block poses"),
        ({"commands": np.zeros((4, 2, 2))}, "commands"),
        ({"commands": np.zeros((2, 2, 2)), "solve_ms": np.zeros((3, 2))}, "solve times"),
        ({"block_contact": np.zeros((3, 1), dtype=np.int64)}, "block contact"),
    ):
        with pytest.raises(ValueError, match=match):
            TrialRecording(scenario=scenario, car=CarParams(), **(good | bad))
    with pytest.raises(FieldError, match="--mcap: expected a .mcap file"):
        check_mcap_path("x.bag")
    assert check_mcap_path("X.MCAP") == Path("X.MCAP")


def test_a_lab_trial_with_repairs_reads_back_with_its_poses_plans_and_repairs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The lab coordinator's recording (hardware_io.lab) on a virtual clock, robots that never move: the supervisor
    repairs both robots' plans (behind schedule), car1 reports its new plan, car2 never does (the trial ends as
    a fault). The file: motion capture's poses at the monitor's samples, no commands (they are the cars'),
    a plans message at t = 0 and at each repair with every robot's current plan, each repair in the log."""
    from pushr.metrics.mcap_log import repair_text

    from .test_lab import stalled_lab_trial

    base = {"config_hash": "h", "scenario": "S2.a", "system": "pushr", "plant": "fake-lab", "seed": 3}
    base |= {"assignment": {}, "planning_s": 0.0, "overrides": {}, "versions": {"trial": "abc"}, "host": ""}
    stalled = stalled_lab_trial(monkeypatch, base | {"warmup_ms": {}})
    scenario, trial, supervisor = stalled.scenario, stalled.trial, stalled.supervisor
    assert trial.recording is not None and trial.row["failure_reason"] == "fault"
    repairs = supervisor.repairs
    assert len(repairs) >= 2 and all(r.ok for r in repairs)

    file = Mcap(write_trial_mcap(trial.recording, tmp_path / "lab.mcap"))
    t = len(trial.times)
    assert t > 50  # the monitor's samples until the fault, at 50 Hz
    assert file.schemas() == _expected_schemas(scenario.robot_ids, scenario.block_ids, commands=False)
    changes = sorted({r.time for r in repairs if r.plans})
    want = {"/scene/world": 1, "/scene/plans": 1 + len(changes), "/scene/bodies": t, "/tf": t, "/log": 2 + len(repairs)}
    want |= {f"/robots/{r}/pose": t for r in scenario.robot_ids} | {f"/blocks/{b}/pose": t for b in scenario.block_ids}
    assert file.counts() == want
    for i, robot in enumerate(scenario.robot_ids):
        got = file.messages[f"/robots/{robot}/pose"]
        assert [ns for ns, _, _ in got] == [EPOCH_NS + round(s * 1e9) for s in trial.times]
        xy = np.array([(m.pose.position.x, m.pose.position.y) for _, _, m in got])
        np.testing.assert_allclose(xy, trial.poses[:, i, :2], atol=1e-12)
    # /tf: world -> every robot and block, at the same poses
    _, _, tf = file.messages["/tf"][-1]
    frames = {f.child_frame_id: f for f in tf.transforms}
    assert set(frames) == {*scenario.robot_ids, *scenario.block_ids} and {f.parent_frame_id for f in tf.transforms} == {
        "world"
    }
    assert (frames["car2"].translation.x, frames["car2"].translation.y) == pytest.approx(tuple(trial.poses[-1, 1, :2]))

    # plans: at t = 0 the first plans, then at each repair every robot's plan in force (the repaired ones from then)
    plan_messages = file.messages["/scene/plans"]
    assert [ns for ns, _, _ in plan_messages] == [EPOCH_NS] + [EPOCH_NS + round(c * 1e9) for c in changes]
    history = supervisor.plan_history()
    for (_, _, update), at in zip(plan_messages, [0.0, *changes], strict=True):
        current = {robot: plan for start, robot, plan in sorted(history, key=lambda h: h[0]) if start <= at}
        lines = {e.id: e for e in update.entities}
        assert set(lines) == {f"plan/{r}" for r in scenario.robot_ids}
        for robot, plan in current.items():
            points = np.array([(p.x, p.y) for p in lines[f"plan/{robot}"].lines[0].points])
            np.testing.assert_allclose(points, plan.poses[:, :2], atol=1e-12)
    # the log: start, each repair at its time in words, the end with the fault
    log = file.messages["/log"]
    assert log[0][2].message == "S2.a: trial starts (system pushr, plant fake-lab, seed 3)"
    middle = [(ns, m.name, m.message) for ns, _, m in log[1:-1]]
    assert middle == [
        (EPOCH_NS + round(r.time * 1e9), "supervisor", repair_text(i, r)) for i, r in enumerate(repairs, 1)
    ]
    assert "behind_schedule" in middle[0][2] and "re-planned" in middle[0][2]
    _, _, end = log[-1]
    assert end.level == 4 and end.message.endswith("FAILED, fault: " + trial.row["failure_detail"])
    assert file.metadata["pushr"]["trial"] == "abc" and file.metadata["pushr"]["plant"] == "fake-lab"


def test_the_layout_plots_and_shows_channels_the_files_have(tmp_path: Path) -> None:
    """docs/foxglove-layout.json names topics and fields of an S4.a file (its robots car1..car4): every plotted
    path is a JSON channel's field in its schema, the 3D panel's topics are scene channels, the log panel's is
    the log's."""
    from pushr.metrics.mcap_log import COMMAND_SCHEMA, SOLVE_SCHEMA
    from pushr.planning.model import PlannerConfig
    from pushr.trial.run import goal_plans

    scenario = load_scenario("S4.a")
    plans = [(0.0, plan.robot, plan) for plan in goal_plans(scenario, {}, PlannerConfig())]  # (no planning)
    n, m = len(scenario.robots), len(scenario.blocks)
    rec = TrialRecording(
        scenario=scenario,
        car=CarParams(),
        times=np.array([0.0, 0.02]),
        poses=np.repeat(scenario.robot_starts()[None], 2, axis=0),
        block_poses=np.zeros((2, m, 3)),
        commands=np.full((1, n, 2), 0.1),
        solve_ms=np.full((1, n), 2.0),
        plans=plans,
    )
    file = Mcap(write_trial_mcap(rec, tmp_path / "s4.mcap"))
    layout = json.loads((Path(__file__).resolve().parents[1] / "docs" / "foxglove-layout.json").read_text())
    panels = layout["configById"]
    fields = {"pushr.Command": set(COMMAND_SCHEMA["properties"]), "pushr.SolveTime": set(SOLVE_SCHEMA["properties"])}
    schemas = file.schemas()
    plotted = [p["value"] for key, panel in panels.items() if key.startswith("Plot!") for p in panel["paths"]]
    assert len(plotted) == 3 * n
    for path in plotted:
        topic, _, field = path.partition(".")
        assert field in fields[schemas[topic]], path
    (scene,) = [panel for key, panel in panels.items() if key.startswith("3D!")]
    assert set(scene["topics"]) == {t for t, s in schemas.items() if s == "foxglove.SceneUpdate"}
    assert scene["followTf"] == "world"
    (log,) = [panel for key, panel in panels.items() if key.startswith("RosOut!")]
    assert schemas[log["topicToRender"]] == "foxglove.Log"

    def leaves(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)  # every panel placed, none missing
