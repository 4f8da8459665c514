"""``pushr lab run --bag DIR`` (each trial recorded as a ROS 2 bag) and ``--replay BAG`` (a recorded trial re-run
offline through the real coordinator and the fake lab's robot nodes); docs/lab.md, "Recording a session as a ROS
bag".  The flags' checks and the wiring around one trial, kept beside :mod:`pushr.cli.lab_cmd`."""

from __future__ import annotations

import argparse
import importlib
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pushr.util.errors import FieldError

if TYPE_CHECKING:
    from hardware_io.bag.write import SessionRecorder
    from hardware_io.messages import CommandBus
    from hardware_io.mocap.sources import MocapSource, Recording, Replay

BLOCK_ERROR_TOLERANCE = 1e-9  # m: a replay's block errors equal the recorded ones within this


def add_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--bag",
        metavar="DIR",
        help="record each trial as a ROS 2 bag (MCAP storage) in DIR, named SCENARIO-SYSTEM-PLANT-SEED: motion "
        "capture poses, the robots' commands, the plan, events and the outcome (needs rosbags: the 'lab' extra)",
    )
    p.add_argument(
        "--replay",
        metavar="BAG",
        help="re-run a recorded trial offline: BAG's motion capture (a ROS 1 .bag, a ROS 2 bag directory or a "
        "replay log) to the coordinator and the fake lab's robot nodes, whose commands move nothing; the row's "
        "plant is 'replay' (not with --fake or --mocap)",
    )
    p.add_argument(
        "--replay-topics",
        metavar="PATTERN",
        help="with --replay: the geometry_msgs/PoseStamped topics, {body} the rigid body "
        "(default /vrpn_client_node/{body}/pose)",
    )


@dataclass(frozen=True)
class BagFlags:
    """The checked flags: where bags go (None: not recorded) and the recording replayed (None: none)."""

    bag_dir: Path | None
    recording: Recording | None
    replay: str | None

    @property
    def replay_seed(self) -> int:
        """The recorded trial's seed (0 when the bag does not say)."""
        session = self.recording.session if self.recording is not None else None
        return int((session or {}).get("seed", 0))


def check_flags(args: argparse.Namespace, scenario_name: str) -> BagFlags:
    """``--bag``, ``--replay`` and ``--replay-topics`` checked (one-line errors naming the flag); the replay's
    recording read."""
    if args.replay_topics is not None and args.replay is None:
        raise FieldError("--replay-topics", "applies to --replay only")
    bag_dir = Path(args.bag) if args.bag is not None else None
    if bag_dir is not None and bag_dir.exists() and not bag_dir.is_dir():
        raise FieldError("--bag", f"'{bag_dir}' is a file, expected a directory for the bags")
    if bag_dir is not None:  # missing, said before any trial runs (the CLI names the extra that has it)
        importlib.import_module("rosbags")
    if args.replay is None:
        return BagFlags(bag_dir, None, None)
    if args.fake or args.mocap:
        raise FieldError(
            "--replay", "replays its motion capture to the fake lab's robot nodes: not with --fake or --mocap"
        )
    if args.trials != 1:
        raise FieldError("--trials", "a replay runs its recording's one trial")
    from hardware_io.mocap.sources import read_recording

    recording = read_recording(args.replay, args.replay_topics, "--replay")
    recorded = (recording.session or {}).get("scenario")
    if recorded is not None and recorded != scenario_name:
        raise FieldError("--replay", f"'{args.replay}' records a trial of {recorded}, not {scenario_name}")
    return BagFlags(bag_dir, recording, args.replay)


def bag_path(bag_dir: Path, scenario: str, system: str, plant: str, seed: int) -> Path:
    """A trial's bag in ``bag_dir``: ``SCENARIO-SYSTEM-PLANT-SEED`` (a rosbag2 directory)."""
    name = f"{scenario}-{system}-{plant}-{seed}".replace("/", "_")
    return bag_dir / name


class TrialTaps:
    """One trial's recorder and replay around the coordinator's source, bus and log: a :class:`SessionRecorder`
    watching them (``recorder``, with ``--bag``) and a replay aligned on the trial's start (``replay``)."""

    def __init__(self, recorder: SessionRecorder | None, replay: Replay | None) -> None:
        self.recorder, self.replay = recorder, replay

    def wrap(
        self, source: MocapSource, bus: CommandBus
    ) -> tuple[MocapSource, CommandBus, Callable[[str], None] | None]:
        """The coordinator's source, bus and log callback."""
        from hardware_io.messages import TappedBus

        if self.replay is not None:
            bus = TappedBus(bus, sent=self._align)
        if self.recorder is None:
            return source, bus, None
        recorder = self.recorder
        return recorder.source(source), TappedBus(bus, recorder.sent, recorder.received), recorder.event

    def _align(self, kind: str, body: Mapping[str, Any]) -> None:
        """The replay starts its recorded trial at the replayed trial's start: the start message's time (the
        coordinator's wall clock, this machine's) on the monotonic clock, as each robot's node converts it."""
        if kind == "start" and self.replay is not None:
            self.replay.align(float(body["start_at"]) - (time.time() - time.monotonic()))


def recorder(
    scenario: Any, system: Any, robots: list[str], plant: str, seed: int, extra: Mapping[str, Any], up_axis: str
) -> SessionRecorder:
    """A trial's recorder with its session record (``extra``: e.g. the options, recovery, the config hash)."""
    from hardware_io.bag.types import BAG_FORMAT, POSE_TOPIC
    from hardware_io.bag.write import SessionRecorder

    session = {
        "format": BAG_FORMAT,
        "scenario": scenario.name,
        "system": system.name,
        "controller": system.controller,
        "plant": plant,
        "seed": seed,
        "robots": robots,
        "blocks": list(scenario.block_ids),
        "pose_topic": POSE_TOPIC,
        **extra,
    }
    return SessionRecorder(session, "world" if up_axis == "z" else f"mocap_{up_axis}_up")


def outcome_differences(recorded: Mapping[str, Any], row: Mapping[str, Any]) -> list[str]:
    """How a replay's row differs from the recorded one in its outcome (success, failure reason, block errors
    within :data:`BLOCK_ERROR_TOLERANCE`), in words; empty if it does not."""
    out = [
        f"{key} {recorded.get(key)!r} recorded, {row.get(key)!r} replayed"
        for key in ("success", "failure_reason")
        if recorded.get(key) != row.get(key)
    ]
    want, got = recorded.get("block_errors_m") or {}, row.get("block_errors_m") or {}
    for block in sorted(set(want) | set(got)):
        a, b = want.get(block), got.get(block)
        if a is None or b is None or not math.isclose(a, b, rel_tol=0.0, abs_tol=BLOCK_ERROR_TOLERANCE):
            out.append(f"{block}'s error {a} m recorded, {b} m replayed")
    return out
