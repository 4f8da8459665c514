"""A trial as an MCAP file with Foxglove's well-known schemas (``pushr run --mcap``, ``pushr lab run --mcap``).

The file opens in Foxglove with no configuration (docs/foxglove.md; a layout for the standard view is
docs/foxglove-layout.json).  One writer for simulation and the lab: both hand it a :class:`TrialRecording`, made
from the simulator's :class:`~pushr.sim.executor.TrialLog` (:func:`recording_from_log`) or from what the lab
coordinator recorded from motion capture (:mod:`hardware_io.lab`).

Channels (``n`` robots, ``m`` blocks, ``T`` samples, ``K`` control periods; protobuf unless marked JSON):

=========================  ============================  ===========  =============================================
topic                      schema                        messages     what
=========================  ============================  ===========  =============================================
``/scene/world``           ``foxglove.SceneUpdate``      1            at t = 0: the arena's edge, the obstacles,
                                                                      each block's goal (a disc of the goal
                                                                      tolerance)
``/scene/plans``           ``foxglove.SceneUpdate``      1 + changes  the plan every robot follows: at t = 0 and
                                                                      at every time a repair gave a robot a new
                                                                      plan, each message all robots' current plans
``/scene/bodies``          ``foxglove.SceneUpdate``      ``T``        the cars (their footprints as boxes) and the
                                                                      blocks (cubes of their sizes) at every sample
``/tf``                    ``foxglove.FrameTransforms``  ``T``        ``world`` -> each robot's and block's frame
``/robots/<id>/pose``      ``foxglove.PoseInFrame``      ``T``        the robot's rear-axle pose
``/blocks/<id>/pose``      ``foxglove.PoseInFrame``      ``T``        the block's centre
``/robots/<id>/command``   JSON ``pushr.Command``        ``K``        ``v`` (m/s) and ``steer`` (rad) commanded
``/robots/<id>/solve_ms``  JSON ``pushr.SolveTime``      ``K``        ``ms``: the controller's solve time for it
``/log``                   ``foxglove.Log``              2 + repairs  the trial's start, each repair, its end
=========================  ============================  ===========  =============================================

A recording without commands (the lab's: the controllers run on the cars) has no ``command`` and ``solve_ms``
channels; one that never ran (``planning_failed``) has ``/scene/world`` and ``/log`` only.  The repairs and
the trial's start and end share ``/log`` because Foxglove's Log panel shows one topic (the supervisor's as
``name`` ``supervisor``, the trial's as ``trial``).

Frames and units: one fixed frame, ``world`` (the scenario's: x, y in m, z up, yaw CCW in rad); a robot's pose
is its rear axle's, its box spans ``[-rear_overhang, front] x [-width/2, width/2]`` about it (the car's
footprint, :class:`pushr.models.footprint.Footprint`), :data:`CAR_HEIGHT` tall; ``/tf`` names each robot's
and block's frame by its id.  Times: a message's log and publish times, and its ``timestamp``, are the
trial's time (s since the plan's publication, the log table's ``t``) in ns since :data:`EPOCH_NS`, a fixed
epoch (the MCAP format's times count from an epoch the file's user knows): the same trial gives the same
file, and Foxglove's clock reads the trial's time.  The file's ``pushr`` metadata record says so, with the
trial's identity (scenario, system, plant, seed, ...).

Why ``foxglove-schemas-protobuf`` with the ``mcap`` writer and not ``foxglove-sdk``: the three packages are
pure Python (100 kB wheels; the SDK is a 19 MB compiled one), the protobuf runtime they need a small precompiled
wheel; the schemas are Foxglove's own, so any MCAP reader with protobuf support decodes the file.

Files are written atomically (:func:`pushr.util.atomic.atomic_path`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.KeyValuePair_pb2 import KeyValuePair
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.message import Message
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.writer import Writer
from mcap_protobuf.schema import build_file_descriptor_set
from numpy.typing import NDArray

from pushr.control.supervisor import Repair
from pushr.metrics.evaluate import TrialEvaluation
from pushr.metrics.trial import GOAL_TOLERANCE
from pushr.models.car import CarParams
from pushr.models.scenario import Scenario
from pushr.planning.plan import RobotPlan
from pushr.util.atomic import atomic_path
from pushr.util.errors import FieldError

if TYPE_CHECKING:
    from pushr.sim.executor import TrialLog

MCAP_SUFFIX = ".mcap"
FORMAT = "pushr-mcap/1"  # the metadata record's ``format``: what a reader of these files can rely on
FRAME = "world"
EPOCH_NS = 0  # ns: t = 0 (the plan's publication) on the files' clock (module docstring)
CAR_HEIGHT = 0.12  # m: the cars' boxes (drawing only; the footprint is the car's)
GOAL_HEIGHT = 0.004  # m: the goal discs, flat on the floor
PATH_Z = 0.005  # m: planned paths just above the floor (not hidden in it)
PATH_WIDTH = 0.02  # m
ARENA_WIDTH = 0.03  # m
LABEL_SIZE = 0.12  # m: the labels' text height
OBSTACLE_HEIGHT = 0.2  # m
# The pictures' colours (pushr.viz: matplotlib's Dark2 for the robots, tab10 for the blocks), as RGB 0-255, so a
# file and a PNG of the same trial agree (matplotlib is not loaded for a file).
ROBOT_RGB: tuple[tuple[int, int, int], ...] = (
    (27, 158, 119), (217, 95, 2), (117, 112, 179), (231, 41, 138), (102, 166, 30), (230, 171, 2), (166, 118, 29),
    (102, 102, 102),
)  # fmt: skip
BLOCK_RGB: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75), (227, 119, 194),
    (127, 127, 127), (188, 189, 34), (23, 190, 207),
)  # fmt: skip
ARENA_RGB, OBSTACLE_RGB, LABEL_RGB = (0.35, 0.35, 0.35), (0.47, 0.47, 0.47), (0.08, 0.08, 0.08)
REPAIR_SHADE = 0.55  # a repaired plan: the robot's colour darkened to this fraction, as in the pictures

COMMAND_SCHEMA = {
    "title": "pushr.Command",
    "description": "A robot's command for one control period",
    "type": "object",
    "properties": {
        "v": {"type": "number", "description": "speed, m/s (rear axle; + forward)"},
        "steer": {"type": "number", "description": "steering angle, rad (+ left)"},
    },
    "required": ["v", "steer"],
}
SOLVE_SCHEMA = {
    "title": "pushr.SolveTime",
    "description": "The controller's solve time for one control period",
    "type": "object",
    "properties": {"ms": {"type": ["number", "null"], "description": "ms (null: not measured)"}},
    "required": ["ms"],
}


@dataclass(frozen=True, kw_only=True)
class TrialRecording:
    """What a trial recorded, in simulation or in the lab: what :func:`write_trial_mcap` writes.

    ``scenario``: the trial's (its arena, obstacles, blocks with their goals and sizes; robots in the order of
    ``poses``); ``car``: the cars' geometry.  ``times`` ``(T,)`` s since the plan's publication; ``poses``
    ``(T, n, 3)`` rear axles and ``block_poses`` ``(T, m, 3)`` centres (m, world frame; yaw CCW, rad) at those
    times; ``block_contact`` ``(T, m)`` the index of the robot pushing each block (-1: none) or None (not known);
    ``commands`` ``(K, n, 2)`` (v m/s, steer rad) and ``solve_ms`` ``(K, n)`` (ms) at ``times[:K]`` (K <= T:
    the simulator's last sample is the state after its last period, with no command), or None (not recorded).
    ``plans``: every plan a robot was given, ``(start s, robot, plan)`` (a plan's own times count from its
    start); ``repairs``: the supervisor's, in time order.  ``evaluation``: the outcome (None: not evaluated);
    ``end_reason``: why the run ended (the log's).  ``info``: the trial's identity for the file's metadata
    (e.g. scenario, system, plant, seed), strings."""

    scenario: Scenario
    car: CarParams
    times: NDArray[np.float64]
    poses: NDArray[np.float64]
    block_poses: NDArray[np.float64]
    block_contact: NDArray[np.int64] | None = None
    commands: NDArray[np.float64] | None = None
    solve_ms: NDArray[np.float64] | None = None
    plans: Sequence[tuple[float, str, RobotPlan]] = ()
    repairs: Sequence[Repair] = ()
    evaluation: TrialEvaluation | None = None
    end_reason: str = ""
    info: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n, m = len(self.scenario.robots), len(self.scenario.blocks)
        t = len(self.times)
        # shapes are the caller's business (a programming error, not bad input): checked so a file is never
        # written with one robot's poses under another's name
        if np.shape(self.times) != (t,) or np.shape(self.poses) != (t, n, 3):
            raise ValueError(f"poses {np.shape(self.poses)} do not match {t} times and {n} robots")
        if np.shape(self.block_poses) != (t, m, 3):
            raise ValueError(f"block poses {np.shape(self.block_poses)} do not match {t} times and {m} blocks")
        if self.block_contact is not None and np.shape(self.block_contact) != (t, m):
            raise ValueError(f"block contact {np.shape(self.block_contact)} does not match ({t}, {m})")
        if self.commands is not None:
            k = len(self.commands)
            if k > t or np.shape(self.commands) != (k, n, 2):
                raise ValueError(f"commands {np.shape(self.commands)} do not match {t} times and {n} robots")
            if self.solve_ms is not None and np.shape(self.solve_ms) != (k, n):
                raise ValueError(f"solve times {np.shape(self.solve_ms)} do not match the commands' ({k}, {n})")
        unknown = {robot for _, robot, _ in self.plans} - set(self.scenario.robot_ids)
        if unknown:
            raise ValueError(f"plans of robots not in the scenario: {', '.join(sorted(unknown))}")

    @property
    def end_time(self) -> float:
        """The last sample's time (s), 0 for a trial that never ran."""
        return float(self.times[-1]) if len(self.times) else 0.0


def recording_from_log(
    log: TrialLog,
    scenario: Scenario,
    *,
    car: CarParams,
    plans: Sequence[tuple[float, str, RobotPlan]] = (),
    evaluation: TrialEvaluation | None = None,
    info: Mapping[str, str] | None = None,
) -> TrialRecording:
    """The recording of a simulated trial's ``log`` (its ``K + 1`` samples: every period and the state after the
    last; the commands and solve times of the ``K`` periods; the blocks' contact; the supervisor's repairs)."""
    m = len(scenario.blocks)
    rows = len(log.times) + 1
    blocks = log.all_block_poses if m else np.zeros((rows, 0, 3))
    contact = log.all_block_contact if m else np.zeros((rows, 0), dtype=np.int64)
    return TrialRecording(
        scenario=scenario,
        car=car,
        times=log.all_times,
        poses=log.all_poses,
        block_poses=blocks,
        block_contact=contact,
        commands=log.commands,
        solve_ms=log.solve_ms,
        plans=plans,
        repairs=list(log.repairs),
        evaluation=evaluation,
        end_reason=log.end_reason,
        info=dict(info or {}),
    )


def check_mcap_path(path: str | os.PathLike[str], field: str = "--mcap") -> Path:
    """``path`` if it names an ``.mcap`` file; a :class:`FieldError` on ``field`` otherwise."""
    target = Path(path)
    if target.suffix.lower() != MCAP_SUFFIX:
        raise FieldError(field, f"expected a {MCAP_SUFFIX} file, got '{target.name}'")
    return target


def write_trial_mcap(recording: TrialRecording, path: str | os.PathLike[str], field: str = "--mcap") -> Path:
    """Write ``recording`` to ``path`` (``.mcap``) atomically, the channels of the module docstring; the path."""
    target = check_mcap_path(path, field)
    events = sorted(_events(recording), key=lambda e: e[0])  # stable: same-time messages keep their order
    with atomic_path(target, field) as tmp, open(tmp, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library=f"pushr {_version()}")
        writer.add_metadata("pushr", _metadata(recording))
        channels: dict[str, int] = {}
        for ns, topic, message in events:
            if topic not in channels:
                channels[topic] = _register(writer, topic, message)
            data = message.SerializeToString() if isinstance(message, Message) else _json(message)
            writer.add_message(channels[topic], log_time=ns, data=data, publish_time=ns)
        writer.finish()
    return target


# ---- the messages -----------------------------------------------------------------------------------------------
Event = tuple[int, str, Any]  # (ns, topic, a protobuf message or a JSON-able dict)


def to_ns(t: float) -> int:
    """A trial time (s) as the files' time (ns since :data:`EPOCH_NS`)."""
    return EPOCH_NS + round(t * 1e9)


def _events(rec: TrialRecording) -> Iterable[Event]:
    robots, blocks = list(rec.scenario.robot_ids), list(rec.scenario.block_ids)
    yield to_ns(0.0), "/log", _log(0.0, "trial", Log.INFO, _start_text(rec))
    yield to_ns(0.0), "/scene/world", _world(rec.scenario)
    yield from _plan_updates(rec, robots)
    for k, t in enumerate(rec.times):
        ns, stamp = to_ns(float(t)), _stamp(float(t))
        poses, block_poses = rec.poses[k], rec.block_poses[k]
        contact = rec.block_contact[k] if rec.block_contact is not None else None
        yield ns, "/scene/bodies", _bodies(rec, stamp, poses, block_poses, contact)
        yield ns, "/tf", _transforms(stamp, robots + blocks, np.concatenate([poses, block_poses]))
        for robot, pose in zip(robots, poses, strict=True):
            yield ns, f"/robots/{robot}/pose", _pose_in_frame(stamp, pose)
        for block, pose in zip(blocks, block_poses, strict=True):
            yield ns, f"/blocks/{block}/pose", _pose_in_frame(stamp, pose)
        if rec.commands is not None and k < len(rec.commands):
            for i, robot in enumerate(robots):
                v, steer = rec.commands[k, i]
                yield ns, f"/robots/{robot}/command", {"v": float(v), "steer": float(steer)}
                if rec.solve_ms is not None:
                    ms = float(rec.solve_ms[k, i])
                    yield ns, f"/robots/{robot}/solve_ms", {"ms": ms if math.isfinite(ms) else None}
    for number, repair in enumerate(rec.repairs, start=1):
        level = Log.INFO if repair.ok else Log.WARNING
        yield to_ns(repair.time), "/log", _log(repair.time, "supervisor", level, repair_text(number, repair))
    failed = rec.evaluation is not None and not rec.evaluation.success
    yield to_ns(rec.end_time), "/log", _log(rec.end_time, "trial", Log.ERROR if failed else Log.INFO, end_text(rec))


def _plan_updates(rec: TrialRecording, robots: list[str]) -> Iterable[Event]:
    """The ``/scene/plans`` messages: every robot's current plan at t = 0 and at every time a plan changed (each
    message holds them all: after a seek Foxglove shows a topic's latest message)."""
    given: dict[float, list[tuple[str, RobotPlan]]] = {}
    for start, robot, plan in rec.plans:  # in the order given: a later plan for the same robot and time wins
        given.setdefault(float(start), []).append((robot, plan))
    current: dict[str, tuple[float, RobotPlan]] = {}
    for start in sorted(given):
        current |= {robot: (start, plan) for robot, plan in given[start]}
        stamp = _stamp(start)
        entities = [_plan_entity(stamp, r, robots.index(r), *current[r]) for r in robots if r in current]
        yield to_ns(start), "/scene/plans", SceneUpdate(entities=entities)


def _plan_entity(stamp: Timestamp, robot: str, index: int, start: float, plan: RobotPlan) -> SceneEntity:
    r, g, b = _rgb(ROBOT_RGB, index)
    shade = REPAIR_SHADE if start > 0.0 else 1.0  # a repair's: darker, as the pictures draw it
    line = LinePrimitive(
        type=LinePrimitive.LINE_STRIP,
        pose=_identity(),
        thickness=PATH_WIDTH,
        scale_invariant=False,
        points=[Point3(x=float(x), y=float(y), z=PATH_Z) for x, y, _ in plan.poses],
        color=_color((shade * r, shade * g, shade * b), 0.9),
    )
    meta = [KeyValuePair(key="robot", value=robot), KeyValuePair(key="start_s", value=f"{start:g}")]
    meta.append(KeyValuePair(key="duration_s", value=f"{plan.duration:g}"))
    return SceneEntity(timestamp=stamp, frame_id=FRAME, id=f"plan/{robot}", lines=[line], metadata=meta)


def _world(scenario: Scenario) -> SceneUpdate:
    """The static scene: the arena's edge, the obstacles and the blocks' goals."""
    stamp = _stamp(0.0)
    a = scenario.workspace.arena
    edge = LinePrimitive(
        type=LinePrimitive.LINE_LOOP,
        pose=_identity(),
        thickness=ARENA_WIDTH,
        scale_invariant=False,
        points=[
            Point3(x=x, y=y, z=0.0) for x, y in ((a.xmin, a.ymin), (a.xmax, a.ymin), (a.xmax, a.ymax), (a.xmin, a.ymax))
        ],
        color=_color(ARENA_RGB, 1.0),
    )
    entities = [SceneEntity(timestamp=stamp, frame_id=FRAME, id="arena", lines=[edge])]
    grey = _color(OBSTACLE_RGB, 0.8)
    for obstacle in scenario.workspace.obstacles:
        pose = _pose((obstacle.center[0], obstacle.center[1], obstacle.yaw), 0.5 * OBSTACLE_HEIGHT)
        size = Vector3(x=obstacle.size[0], y=obstacle.size[1], z=OBSTACLE_HEIGHT)
        entity = SceneEntity(timestamp=stamp, frame_id=FRAME, id=f"obstacle/{obstacle.id}")
        if obstacle.is_disc:
            entity.cylinders.append(
                CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0, top_scale=1.0, color=grey)
            )
        else:
            entity.cubes.append(CubePrimitive(pose=pose, size=size, color=grey))
        entities.append(entity)
    for j, block in enumerate(scenario.blocks):
        gx, gy = block.goal
        disc = CylinderPrimitive(
            pose=_pose((gx, gy, 0.0), 0.5 * GOAL_HEIGHT),
            size=Vector3(x=2 * GOAL_TOLERANCE, y=2 * GOAL_TOLERANCE, z=GOAL_HEIGHT),
            bottom_scale=1.0,
            top_scale=1.0,
            color=_color(_rgb(BLOCK_RGB, j), 0.35),
        )
        label = _label((gx, gy, 0.0), 0.05, f"{block.id} goal")
        meta = [KeyValuePair(key="tolerance_m", value=f"{GOAL_TOLERANCE:g}")]
        entities.append(
            SceneEntity(
                timestamp=stamp, frame_id=FRAME, id=f"goal/{block.id}", cylinders=[disc], texts=[label], metadata=meta
            )
        )
    return SceneUpdate(entities=entities)


def _bodies(
    rec: TrialRecording,
    stamp: Timestamp,
    poses: NDArray[np.float64],
    block_poses: NDArray[np.float64],
    contact: NDArray[np.int64] | None,
) -> SceneUpdate:
    """The cars and blocks at one sample."""
    car = rec.car
    ahead = 0.5 * (car.front - car.rear_overhang)  # the footprint's centre, ahead of the rear axle
    size = Vector3(x=car.front + car.rear_overhang, y=car.width, z=CAR_HEIGHT)
    entities = []
    for i, (robot, (x, y, yaw)) in enumerate(zip(rec.scenario.robot_ids, poses, strict=True)):
        centre = (x + ahead * math.cos(yaw), y + ahead * math.sin(yaw), yaw)
        box = CubePrimitive(pose=_pose(centre, 0.5 * CAR_HEIGHT), size=size, color=_color(_rgb(ROBOT_RGB, i), 0.9))
        label = _label((x, y, yaw), CAR_HEIGHT + 0.05, robot)
        entities.append(SceneEntity(timestamp=stamp, frame_id=FRAME, id=f"car/{robot}", cubes=[box], texts=[label]))
    for j, (block, pose) in enumerate(zip(rec.scenario.blocks, block_poses, strict=True)):
        s = block.size
        cube = CubePrimitive(
            pose=_pose(pose, 0.5 * s), size=Vector3(x=s, y=s, z=s), color=_color(_rgb(BLOCK_RGB, j), 1.0)
        )
        meta = []
        if contact is not None:
            pusher = int(contact[j])
            meta.append(KeyValuePair(key="pushed_by", value=rec.scenario.robot_ids[pusher] if pusher >= 0 else ""))
        entities.append(
            SceneEntity(timestamp=stamp, frame_id=FRAME, id=f"block/{block.id}", cubes=[cube], metadata=meta)
        )
    return SceneUpdate(entities=entities)


def _transforms(stamp: Timestamp, frames: list[str], poses: NDArray[np.float64]) -> FrameTransforms:
    out = FrameTransforms()
    for frame, (x, y, yaw) in zip(frames, poses, strict=True):
        out.transforms.append(
            FrameTransform(
                timestamp=stamp,
                parent_frame_id=FRAME,
                child_frame_id=frame,
                translation=Vector3(x=float(x), y=float(y), z=0.0),
                rotation=_yaw(float(yaw)),
            )
        )
    return out


def _pose_in_frame(stamp: Timestamp, pose: NDArray[np.float64]) -> PoseInFrame:
    return PoseInFrame(timestamp=stamp, frame_id=FRAME, pose=_pose(pose, 0.0))


def _log(t: float, name: str, level: Any, text: str) -> Log:
    return Log(timestamp=_stamp(t), level=level, message=text, name=name)


# ---- the texts --------------------------------------------------------------------------------------------------
def _start_text(rec: TrialRecording) -> str:
    info = rec.info
    who = ", ".join(f"{key} {info[key]}" for key in ("system", "plant", "seed") if key in info)
    return f"{info.get('scenario', rec.scenario.name)}: trial starts" + (f" ({who})" if who else "")


def repair_text(number: int, repair: Repair) -> str:
    """A repair in words: ``R1 block_lost at 15.14 s for car1 (block1): re-planned car1, car2 (joint) in 0.21 s``
    (numbered in time order, as in the pictures)."""
    what = f"R{number} {repair.cause} at {repair.time:.2f} s for {', '.join(repair.robots)}"
    if repair.blocks:
        what += f" ({', '.join(repair.blocks)})"
    if not repair.ok:
        return f"{what}: no plan found in {repair.planning_s:.2f} s" + (f": {repair.detail}" if repair.detail else "")
    replanned = ", ".join(repair.replanned) or "none"
    return f"{what}: re-planned {replanned} ({repair.scope}) in {repair.planning_s:.2f} s"


def end_text(rec: TrialRecording) -> str:
    """The trial's end in words: when, why, and the outcome with the makespan or the failure's reason."""
    text = f"trial over at {rec.end_time:.2f} s" + (f" ({rec.end_reason})" if rec.end_reason else "")
    ev = rec.evaluation
    if ev is None:
        return text
    if ev.success:
        makespan = f", makespan {ev.makespan_s:.2f} s" if ev.makespan_s is not None else ""
        return f"{text}: success{makespan}"
    return f"{text}: FAILED, {ev.failure_reason}" + (f": {ev.failure_detail}" if ev.failure_detail else "")


def _metadata(rec: TrialRecording) -> dict[str, str]:
    record = {str(k): str(v) for k, v in rec.info.items()}
    record.setdefault("scenario", rec.scenario.name)
    record |= {
        "format": FORMAT,
        "frame": FRAME,
        "time": f"s since the plan's publication, as ns since {EPOCH_NS} ns",
        "robots": ",".join(rec.scenario.robot_ids),
        "blocks": ",".join(rec.scenario.block_ids),
        "end_s": f"{rec.end_time:g}",
    }
    if rec.evaluation is not None:
        record["success"] = "true" if rec.evaluation.success else "false"
        record["failure_reason"] = rec.evaluation.failure_reason or ""
    return record


# ---- plumbing ---------------------------------------------------------------------------------------------------
def _register(writer: Writer, topic: str, message: Any) -> int:
    """A channel for ``topic``, its schema that of ``message`` (a protobuf class's, or the JSON schema of a
    command or solve time)."""
    if isinstance(message, Message):
        descriptor = type(message).DESCRIPTOR
        data = build_file_descriptor_set(type(message)).SerializeToString()
        schema = writer.register_schema(name=descriptor.full_name, encoding="protobuf", data=data)
        return writer.register_channel(topic=topic, message_encoding="protobuf", schema_id=schema)
    document = COMMAND_SCHEMA if "v" in message else SOLVE_SCHEMA
    schema = writer.register_schema(
        name=str(document["title"]), encoding="jsonschema", data=json.dumps(document).encode()
    )
    return writer.register_channel(topic=topic, message_encoding="json", schema_id=schema)


def _json(message: Mapping[str, Any]) -> bytes:
    return json.dumps(message, allow_nan=False, separators=(",", ":")).encode()


def _stamp(t: float) -> Timestamp:
    ns = to_ns(t)
    return Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def _yaw(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def _pose(pose: Sequence[float] | NDArray[np.float64], z: float) -> Pose:
    x, y, yaw = (float(v) for v in pose)
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=_yaw(yaw))


def _identity() -> Pose:
    return _pose((0.0, 0.0, 0.0), 0.0)


def _label(pose: Sequence[float], z: float, text: str) -> TextPrimitive:
    return TextPrimitive(
        pose=_pose(pose, z),
        billboard=True,
        font_size=LABEL_SIZE,
        scale_invariant=False,
        color=_color(LABEL_RGB, 1.0),
        text=text,
    )


def _rgb(palette: Sequence[tuple[int, int, int]], index: int) -> tuple[float, float, float]:
    r, g, b = palette[index % len(palette)]
    return (r / 255.0, g / 255.0, b / 255.0)


def _color(rgb: Sequence[float], alpha: float) -> Color:
    """A colour from RGB in [0, 1] and its opacity."""
    r, g, b = rgb
    return Color(r=r, g=g, b=b, a=alpha)


def _version() -> str:
    import pushr

    return pushr.__version__
