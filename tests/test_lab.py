"""The fake lab end to end (hardware_io.lab, ``pushr lab run --fake``): real onboard nodes, fake VESCs on
pseudo-terminals, simulated motion capture, the real coordinator; the lab database read by ``pushr figures``."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from experiments.config import load_config
from experiments.runner import run_group, versions
from experiments.store import COLUMNS, ResultsStore
from hardware_io.lab import BesideMonitor, FakeLab, LabCoordinator, LabError
from hardware_io.messages import CoordinatorBus
from hardware_io.mocap.sources import SimulatedSource
from hardware_io.node import RobotNode
from pushr.cli.lab_cmd import trial_line
from pushr.cli.main import main
from pushr.metrics.trial import FAILURE_REASONS
from pushr.models.scenario_io import load_scenario
from pushr.trial.systems import get_system
from pushr.util.errors import FieldError

SECRET = b"a test secret for the fake lab"
ROW_KEYS = {*COLUMNS, "warmup_ms"}  # a row of pushr.metrics.row.trial_row: the store's columns and the warm-ups


def _virtual_clock(monkeypatch: pytest.MonkeyPatch, module: Any) -> Any:
    """Replace ``module.time`` by a clock that only sleeping advances (from 1000 s); the clock (``.t``)."""
    from types import SimpleNamespace

    clock = SimpleNamespace(t=1000.0)

    def sleep(seconds: float) -> None:
        clock.t += seconds

    virtual = SimpleNamespace(
        monotonic=lambda: clock.t, sleep=sleep, time=lambda: clock.t, perf_counter=lambda: clock.t
    )
    monkeypatch.setattr(module, "time", virtual)
    return clock


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "robots"), [("S2.a", "car1,car2"), ("S4.a", "car1,car2,car3,car4")])
def test_fake_lab_trial_end_to_end(
    scenario: str, robots: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "lab.sqlite"
    mcap = str(tmp_path / "lab-{seed}.mcap")
    assert main(["lab", "run", scenario, "--robots", robots, "--fake", "--db", str(db), "--mcap", mcap, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ran"] == 1 and report["plant"] == "fake-lab"
    trial = report["trials"][0]
    assert trial["success"], trial
    # the trial as MCAP (tests/test_mcap.py checks the values): the poses from motion capture, no commands
    assert report["mcap"] == [str(tmp_path / "lab-0.mcap")]
    from .test_mcap import Mcap

    counts = Mcap(tmp_path / "lab-0.mcap").counts()
    poses = {counts.pop(f"/robots/{r}/pose") for r in robots.split(",")}
    blocks = {k: counts.pop(k) for k in list(counts) if k.startswith("/blocks/")}
    assert len(poses) == 1 and set(blocks.values()) == poses  # one sample of everything per monitor period
    samples = poses.pop()
    assert samples > 500 and counts["/scene/bodies"] == counts["/tf"] == samples  # a 20 s trial at 50 Hz
    assert counts["/log"] == 2 + len(trial["repairs"]) and counts["/scene/plans"] >= 1
    assert set(counts) == {"/scene/world", "/scene/plans", "/scene/bodies", "/tf", "/log"}
    # The same plan tracked in simulation takes about the same time (REPRODUCTION.md: S2.a 22.3 s, S4.a 21.3 s).
    assert trial["makespan_s"] == pytest.approx({"S2.a": 22.3, "S4.a": 21.3}[scenario], abs=1.5)
    with ResultsStore(db) as store:
        rows = store.rows()
    assert [(r["scenario"], r["plant"], r["system"], r["success"]) for r in rows] == [
        (scenario, "fake-lab", "pushr", True)
    ]
    # the one row builder's keys; each car's sampling MPC's statuses as the car counted them, one per period it
    # drove (a 20 s plan at 50 Hz: about a thousand; the last report is up to 0.2 s old)
    assert set(trial) == ROW_KEYS and set(rows[0]) == set(COLUMNS)
    statuses = rows[0]["controller_statuses"]
    # "guard": the collision guard braked the car for a period. On a loaded machine the lab's clocks slip, the
    # supervisor re-times a late car, and a neighbour's guard may brake it for a moment (a CI run saw it once).
    assert set(statuses) == set(robots.split(",")), statuses
    assert all(set(c) <= {"ok", "stop", "guard"} for c in statuses.values()), statuses
    assert all(sum(c.values()) > 500 for c in statuses.values()), statuses
    # The git commit the results store records (docs/experiments.md), and each robot's warm-up, apart.
    assert trial["versions"]["commit"] == versions()["commit"] and trial["versions"]["numpy"] == versions()["numpy"]
    assert set(trial["warmup_ms"]) == set(robots.split(",")) and min(trial["warmup_ms"].values()) > 0.0
    assert trial["failure_reason"] is None
    # Re-running with --trials 1 finds the trial there and runs nothing; --robots defaults to the scenario's.
    assert main(["lab", "run", scenario, "--fake", "--db", str(db), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["ran"] == 0
    # The lab figure from the lab database.
    out = tmp_path / "figs"
    assert main(["figures", "--lab-db", str(db), "--only", "lab", "--out", str(out)]) == 0
    assert (out / "lab.png").read_bytes()[:4] == b"\x89PNG" and (out / "lab.pdf").read_bytes()[:4] == b"%PDF"


@pytest.mark.slow
def test_ctrl_c_in_the_coordinator_stops_every_robot(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = load_scenario("S2.a")
    bus = CoordinatorBus(SECRET)
    moving: list[bool] = []
    try:
        with pytest.raises(KeyboardInterrupt), FakeLab(scenario, SECRET, bus) as lab:
            coordinator = LabCoordinator(scenario, get_system("pushr"), ["car1", "car2"], lab.mocap(), bus, "fake-lab")
            real_read = coordinator._read
            since: list[float] = []

            def read(*timeout: float) -> float:  # Ctrl-C once both cars have been driving for a second
                if all(abs(v.command[0]) > 0.05 for v in lab.vescs.values()):
                    since.append(time.monotonic())
                    if since[-1] - since[0] > 1.0:
                        moving.extend(abs(v.command[0]) > 0.05 for v in lab.vescs.values())
                        raise KeyboardInterrupt
                return real_read(*timeout)

            monkeypatch.setattr(coordinator, "_read", read)
            coordinator.run_trial(0, "h")
        assert moving == [True, True]  # they were driving
        assert lab.final_commands == {"car1": pytest.approx((0.0, 0.0)), "car2": pytest.approx((0.0, 0.0))}
    finally:
        bus.close()


def test_the_coordinator_refuses_misplaced_or_missing_robots() -> None:
    scenario = load_scenario("S2.a")
    bus = CoordinatorBus(SECRET)
    try:
        with pytest.raises(FieldError, match="--robots"):
            LabCoordinator(scenario, get_system("pushr"), ["car1"], None, bus)  # type: ignore[arg-type]
        with pytest.raises(FieldError, match="--system"):
            LabCoordinator(scenario, get_system("lc"), ["car1", "car2"], None, bus)  # type: ignore[arg-type]
        starts = scenario.robot_starts().copy()
        starts[0, 0] += 0.6  # car1 put down 0.6 m off its start
        with FakeLab(scenario.with_robot_starts(starts), SECRET, bus) as lab:
            coordinator = LabCoordinator(scenario, get_system("pushr"), ["car1", "car2"], lab.mocap(), bus, "fake-lab")
            with pytest.raises(LabError, match=r"car1 is 0\.6\d m"):
                coordinator.run_trial(0, "h")
    finally:
        bus.close()


def test_lab_and_robot_commands_reject_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    db = str(tmp_path / "lab.sqlite")
    monkeypatch.delenv("PUSHR_LAB_SECRET", raising=False)
    for argv in (
        ["lab", "run", "S2.a", "--robots", "car1,car2", "--db", db],  # a real lab needs --mocap
        ["lab", "run", "S2.a", "--robots", "car1", "--fake", "--db", db],  # S2.a has two robots
        ["lab", "run", "S2.a", "--robots", "car1,car1", "--fake", "--db", db],
        ["lab", "run", "S2.a", "--robots", "car1,car2", "--fake", "--trials", "0", "--db", db],
        ["lab", "run", "S2.a", "--robots", "car1,car2", "--fake", "--system", "lc", "--db", db],
        ["lab", "run", "S2.a", "--robots", "car1,car2", "--mocap", "optitrack", "--db", db],  # no secret
        ["robot", "--id", "car1", "--vesc", "/dev/null", "--mocap", "replay:x.csv"],  # no secret
        ["lab", "run", "S2.a", "--robots", "car1,car2", "--fake", "--assumed-mu", "0.3", "--db", db],  # not the NMPC
        ["lab", "run", "S2.a", "--robots", "car1,car2", "--fake", "--controller", "pushing", "--db", db],
        ["lab", "run", "S2.a", "--robots", "car1,car2", "--fake", "--controller", "pushing-nmpc", "--assumed-mu", "0"],
        ["lab", "run", "S2.a", "--fake", "--mcap", str(tmp_path / "lab.bag"), "--db", db],  # not .mcap
        ["lab", "run", "S2.a", "--fake", "--trials", "2", "--mcap", str(tmp_path / "a.mcap"), "--db", db],  # no {seed}
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("pushr: error: ") and err.count("\n") == 1, (argv, err)
    monkeypatch.setenv("PUSHR_LAB_SECRET", "a-long-enough-lab-secret")
    assert main(["robot", "--id", "car1", "--vesc", "/dev/null", "--mocap", "x", "--ports", "5601"]) == 2
    assert "--ports" in capsys.readouterr().err
    assert main(["robot", "--id", "car1", "--vesc", "/dev/null", "--mocap", "replay:/nonexistent.csv"]) == 2
    assert "--mocap" in capsys.readouterr().err


def test_a_node_builds_the_controller_with_the_options_sent_with_the_plan() -> None:
    from types import SimpleNamespace

    from hardware_io.mocap.tracker import PoseTracker
    from hardware_io.node import RobotNode
    from hardware_io.onboard import OnboardLoop
    from pushr.planning.pipeline import plan_document

    class Bus:
        def __init__(self) -> None:
            self.sent: list[dict[str, object]] = []

        def send_status(self, body: dict[str, object]) -> None:
            self.sent.append(body)

    class Motor:
        def command(self, v: float, steer: float) -> bool:
            return True

        def stop(self) -> bool:
            return True

    plan = plan_document(load_scenario("S2.a"))
    bus = Bus()
    loop = OnboardLoop("car1", Motor(), SimpleNamespace(), PoseTracker(["car1"]), clock=lambda: 0.0)
    node = RobotNode(loop, bus)  # type: ignore[arg-type]
    body = {"robot": "car1", "trial": "t1", "controller": "pushing-nmpc", "options": {"mu": 0.3}, "plan": plan}
    node.handle([SimpleNamespace(kind="plan", body=body)])
    assert node.trial == "t1" and loop.controller is not None
    assert loop.controller.name == "pushing-nmpc" and loop.controller.mu == 0.3  # type: ignore[attr-defined]
    # A bad option is refused like a bad plan: the robot reports why and loads nothing.
    bad = dict(body, trial="t2", options={"mu": -1})
    node.handle([SimpleNamespace(kind="plan", body=bad)])
    assert node.trial == "t1" and "options.mu" in str(bus.sent[-1]["reason"])


def test_a_plan_message_with_guard_gets_its_controller_guarded_first_plan_and_repairs_alike() -> None:
    from types import SimpleNamespace

    from hardware_io.mocap.tracker import PoseTracker
    from hardware_io.node import RobotNode
    from hardware_io.onboard import OnboardLoop
    from pushr.control.guard import CollisionGuard
    from pushr.planning.pipeline import plan_document

    plan = plan_document(load_scenario("S2.a"))
    motor = SimpleNamespace(command=lambda v, steer: True, stop=lambda: True)
    loop = OnboardLoop("car1", motor, SimpleNamespace(), PoseTracker(["car1"]), clock=lambda: 0.0)  # type: ignore[arg-type]
    node = RobotNode(loop, SimpleNamespace(send_status=lambda body: None))  # type: ignore[arg-type]
    body = {"robot": "car1", "trial": "t1", "controller": "sampling", "plan": plan}
    node.handle([SimpleNamespace(kind="plan", body=body)])
    assert not isinstance(loop.controller, CollisionGuard)  # a trial without recovery: the controller alone
    node.handle([SimpleNamespace(kind="plan", body=dict(body, trial="t2", guard=True))])
    assert isinstance(loop.controller, CollisionGuard) and loop.controller.name == "sampling"
    node.handle([SimpleNamespace(kind="plan", body=dict(body, trial="t2", guard=True, revision=1, plan_start=2.0))])
    assert node.revision == 1 and isinstance(loop.controller.controller, CollisionGuard)  # type: ignore[union-attr]


def test_the_coordinator_asks_for_guarded_controllers_exactly_when_it_recovers() -> None:
    bodies = []
    for recovery in (True, False):
        coordinator = LabCoordinator.__new__(LabCoordinator)  # only what _plan_body reads
        coordinator.recovery, coordinator.controller_options = recovery, {}
        coordinator.system = get_system("pushr")
        bodies.append(coordinator._plan_body("car1", "t1", None))
    assert bodies[0]["guard"] is True and "guard" not in bodies[1]


def test_a_node_refuses_a_plan_the_loader_refuses() -> None:
    """A robot validates the plan it receives (pushr.planning.plan) and executes none it cannot load: it stops
    with the loader's one-line reason and loads nothing."""
    from types import SimpleNamespace

    from hardware_io.mocap.tracker import PoseTracker
    from hardware_io.node import RobotNode
    from hardware_io.onboard import OnboardLoop
    from pushr.planning.pipeline import plan_document

    sent: list[dict[str, Any]] = []
    bus = SimpleNamespace(send_status=sent.append)
    motor = SimpleNamespace(command=lambda v, steer: True, stop=lambda: True)
    loop = OnboardLoop("car1", motor, SimpleNamespace(), PoseTracker(["car1"]), clock=lambda: 0.0)  # type: ignore[arg-type]
    node = RobotNode(loop, bus)  # type: ignore[arg-type]
    plan = plan_document(load_scenario("S2.a"))
    plan["robots"]["car1"]["states"][3]["x"] = float("nan")
    plan["axle_to_block"]["block1"] = 0.5
    body = {"robot": "car1", "trial": "t1", "controller": "sampling", "options": {}, "plan": plan}
    node.handle([SimpleNamespace(kind="plan", body=body)])
    assert [s["state"] for s in sent] == ["warming", "stopped"]
    assert sent[-1]["reason"] == ("bad plan: robots.car1.states[3].x: must be finite, got nan (and 1 more problem)")
    assert node.trial is None and node.plan is None and loop.controller is None
    # Not a plan at all: refused the same way.
    node.handle([SimpleNamespace(kind="plan", body=dict(body, trial="t2", plan=None))])
    assert sent[-1]["state"] == "stopped" and sent[-1]["reason"] == "bad plan: plan: expected a JSON object, got None"


@pytest.mark.slow
def test_a_robot_that_loses_its_pose_ends_the_trial_as_a_fault(monkeypatch: pytest.MonkeyPatch) -> None:
    # car1's own motion capture goes dark 2 s after the start: it stops ("pose stale"), and the coordinator ends
    # the trial for everyone with a failure reason the metrics know.
    scenario = load_scenario("S2.a")
    bus = CoordinatorBus(SECRET)
    started: list[float] = []
    real_start = RobotNode.handle

    def handle(node: RobotNode, messages: list[Any]) -> None:
        real_start(node, messages)
        if node.loop.start_at is not None and not started:
            started.append(node.loop.start_at)

    monkeypatch.setattr(RobotNode, "handle", handle)
    try:
        with FakeLab(scenario, SECRET, bus) as lab:
            car1 = lab.nodes[0].loop
            car1.source = SimulatedSource(
                lab.poses, dropout=lambda name, t: name == "car1" and bool(started) and t > started[0] + 2.0
            )
            coordinator = LabCoordinator(scenario, get_system("pushr"), ["car1", "car2"], lab.mocap(), bus, "fake-lab")
            row = coordinator.run_trial(0, "h").row
        assert (row["success"], row["failure_reason"]) == (False, "fault")
        assert row["failure_reason"] in FAILURE_REASONS
        assert row["failure_detail"].startswith("car1: pose stale")
        # a failed lab row has the keys of a simulated one: both from pushr.metrics.row.trial_row
        spec = next(
            s for s in load_config("ablation-quick").trial_specs(1) if (s.scenario, s.system) == ("S2.a", "pushr")
        )
        assert set(row) == set(run_group([spec])[0]) == ROW_KEYS
        assert lab.final_commands == {"car1": pytest.approx((0.0, 0.0)), "car2": pytest.approx((0.0, 0.0))}
    finally:
        bus.close()


@pytest.mark.slow
def test_no_robot_drives_unless_every_robot_acknowledged_the_start(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = load_scenario("S2.a")
    bus = CoordinatorBus(SECRET)
    real_handle = RobotNode.handle

    def handle(node: RobotNode, messages: list[Any]) -> None:  # car2 never hears the start
        real_handle(node, [m for m in messages if not (node.loop.robot == "car2" and m.kind == "start")])

    monkeypatch.setattr(RobotNode, "handle", handle)
    try:
        with FakeLab(scenario, SECRET, bus) as lab:
            coordinator = LabCoordinator(scenario, get_system("pushr"), ["car1", "car2"], lab.mocap(), bus, "fake-lab")
            with pytest.raises(LabError, match="car2 did not acknowledge the start"):
                coordinator.run_trial(0, "h")
            time.sleep(0.2)
            assert all(node.loop.controller is None for node in lab.nodes)  # aborted: nobody drives
        assert lab.final_commands == {"car1": pytest.approx((0.0, 0.0)), "car2": pytest.approx((0.0, 0.0))}
    finally:
        bus.close()


def test_the_fake_world_keeps_the_clocks_time() -> None:
    # The plant is stepped once per 20 ms period that has begun, and a late tick makes up the periods it missed
    # (with the VESCs' commands of now), so the plant's time is the clock's however late its thread runs.
    scenario = load_scenario("S2.a")
    bus = CoordinatorBus(SECRET)
    try:
        lab = FakeLab(scenario, SECRET, bus)  # not entered: no world or node thread runs; the plant by hand
        try:
            start = lab.plant.true_poses[0].copy()
            vesc = lab.vescs["car1"]
            vesc.erpm = vesc.calibration.erpm(0.3)
            v = vesc.command[0]
            assert lab.advance_to(0.0) == 1 and lab.advance_to(0.01) == 0
            assert lab.advance_to(0.5) == 25  # a tick 490 ms late: every period it missed
            assert lab.advance_to(1.0) == 25 and lab.world_steps == 51
            moved = float(np.hypot(*(lab.plant.true_poses[0, :2] - start[:2])))
        finally:
            lab.__exit__(None, None, None)
        # 51 periods of 20 ms at v, less the plant's one-period actuation delay (and its actuation noise)
        assert moved == pytest.approx(v * 0.02 * 50, rel=0.05)
    finally:
        bus.close()


def test_a_node_reports_loaded_only_once_its_controller_is_warm(monkeypatch: pytest.MonkeyPatch) -> None:
    from types import SimpleNamespace

    from hardware_io import node as node_module
    from hardware_io.mocap.tracker import PoseTracker
    from hardware_io.onboard import OnboardLoop
    from pushr.control.base import Command, Diagnostics, Observation
    from pushr.planning.pipeline import plan_document

    events: list[Any] = []

    class Bus:
        def send_status(self, body: dict[str, object]) -> None:
            events.append(("status", body.get("state"), body.get("warmup_ms"), body.get("start_at")))

    class Motor:
        def command(self, v: float, steer: float) -> bool:
            events.append(("drive", v))
            return True

        def stop(self) -> bool:
            events.append(("stop",))
            return True

    class Recorder:
        name = "recorder"
        diagnostics = Diagnostics()

        def warm_up(self, obs: Observation) -> None:
            events.append(("warm_up", obs))

        def __call__(self, obs: Observation) -> Command:
            return Command(0.0, 0.0)

    monkeypatch.setattr(node_module, "make_controller", lambda *args: Recorder())
    plan = plan_document(load_scenario("S2.a"))
    loop = OnboardLoop("car1", Motor(), SimpleNamespace(), PoseTracker(["car1"]), clock=lambda: 0.0)
    node = RobotNode(loop, Bus())  # type: ignore[arg-type]
    body = {"robot": "car1", "trial": "t1", "controller": "sampling", "plan": plan}
    node.handle([SimpleNamespace(kind="plan", body=body)])
    kinds = [e[0] for e in events]
    # told "warming" first (the coordinator does not resend the plan), the car stopped, then the warm-up ...
    assert events[0][:2] == ("status", "warming") and kinds[1:] == ["stop", "warm_up"]
    obs = events[2][1]
    assert obs.t == 0.0 and obs.speed == 0.0
    car1, car2 = (plan["robots"][r]["states"][0] for r in ("car1", "car2"))
    np.testing.assert_allclose(obs.pose, [car1["x"], car1["y"], car1["yaw"]])
    np.testing.assert_allclose(obs.others, [[car2["x"], car2["y"], car2["yaw"]]])
    # ... and only then "loaded", with the warm-up time
    status = node.status()
    assert status["state"] == "loaded" and status["warmup_ms"] is not None and status["warmup_ms"] >= 0.0
    # The start is acknowledged at once, with the coordinator's start time (the status echoes it).
    assert status["start_at"] is None
    node.handle([SimpleNamespace(kind="start", body={"robot": "*", "trial": "t1", "start_at": time.time() + 1.0})])
    assert node.status()["start_at"] == node.start_wall and node._last_status < 0


def test_lab_run_recovers_by_default_and_no_recovery_keeps_the_earlier_hash() -> None:
    import hashlib

    from pushr.cli.lab_cmd import lab_config_hash
    from pushr.cli.main import build_parser

    parse = build_parser().parse_args
    assert parse(["lab", "run", "S2.a", "--fake"]).recovery is True
    args = parse(["lab", "run", "S2.a", "--fake", "--no-recovery", "--trials", "2", "--system", "gp"])
    assert (args.recovery, args.trials, args.system) == (False, 2, "gp")
    # without recovery, the hash lab databases had before it (their trials ran without it); with it, its own
    before = hashlib.sha256(json.dumps({"plant": "fake-lab", "system": "pushr"}, sort_keys=True).encode())
    assert lab_config_hash("fake-lab", "pushr", {}, False) == before.hexdigest()[:16]
    assert lab_config_hash("fake-lab", "pushr", {}, True) != before.hexdigest()[:16]
    assert lab_config_hash("fake-lab", "pushr", {"mu": 0.3}, True) != lab_config_hash("fake-lab", "pushr", {}, True)


def test_lab_text_output_gives_units() -> None:
    row = {
        "success": True,
        "failure_reason": None,
        "failure_detail": "",
        "makespan_s": 22.2987,
        "min_distance_m": 0.51234,
        "block_errors_m": {"block1": 0.0312, "block2": 0.0451},
        "tracking_error_m": {"car1": 0.0047, "car2": None},
        "warmup_ms": {"car1": 812.4, "car2": 790.0},
    }
    assert trial_line("S2.a", 0, row) == (
        "S2.a trial 0: success; makespan 22.30 s; min distance 0.512 m; block errors block1 0.031 m, "
        "block2 0.045 m; tracking error car1 0.005 m, car2 -; warm-up car1 812 ms, car2 790 ms"
    )
    repaired = dict(row, repairs=[{"cause": "block_lost", "time_s": 15.14, "ok": True}])
    repaired["repairs"].append({"cause": "block_missed", "time_s": 20.02, "ok": False})
    assert trial_line("S2.a", 0, repaired).endswith("; repairs block_lost at 15.14 s, block_missed at 20.02 s (failed)")
    failed = dict(row, success=False, failure_reason="fault", failure_detail="car1: pose stale", makespan_s=None)
    assert trial_line("S2.a", 1, failed).startswith("S2.a trial 1: failed: fault (car1: pose stale); makespan -;")


def test_the_coordinator_monitors_at_50_hz_even_from_a_source_that_never_waits(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The fake lab's simulated motion capture gives a frame on every call without waiting: the monitor must pace
    # itself (in virtual time here: the clock advances only in sleeps), not spin and starve the robots' threads.
    from types import SimpleNamespace

    from hardware_io import lab as lab_module
    from pushr.planning.pipeline import plan_document
    from pushr.planning.plan import Plan

    clock = _virtual_clock(monkeypatch, lab_module)
    scenario = load_scenario("S2.a")
    doc = plan_document(scenario)
    poses = {r: (s[0], s[1], s[2]) for r, s in zip(scenario.robot_ids, scenario.robot_starts(), strict=True)}
    poses |= {b.id: (b.start[0], b.start[1], 0.0) for b in scenario.blocks}
    reads = []

    def frames() -> dict[str, tuple[float, float, float]]:
        reads.append(clock.t)
        if len(reads) > 10_000:
            raise RuntimeError("the monitor spins: 10,000 frames read without the clock moving on")
        return poses

    bus = SimpleNamespace(receive=lambda timeout=0.0: [], send=lambda kind, body: None)
    source = SimulatedSource(frames, clock=lambda: clock.t)
    coordinator = LabCoordinator(scenario, get_system("pushr"), ["car1", "car2"], source, bus, "x")  # type: ignore[arg-type]
    coordinator.status = {r: {"trial": "t", "state": "driving", "finished": True} for r in ("car1", "car2")}
    plans = [Plan.from_dict(doc).robot_plan(r) for r in ("car1", "car2")]
    base = {"config_hash": "h", "scenario": "S2.a", "system": "pushr", "plant": "x", "seed": 0, "assignment": {}}
    base |= {"planning_s": 0.0, "overrides": {}, "versions": {}, "host": "", "warmup_ms": {}}  # run_trial's part
    trial = coordinator._monitor(base, clock.t, plans, "t", clock.t)  # ends once finished and past t = 0.5 s
    assert np.diff(trial.times) == pytest.approx(np.full(len(trial.times) - 1, 0.02))
    assert len(trial.times) == 27  # t = 0, 0.02, ..., 0.52 (the first check past 0.5 s ends it): one per period


@pytest.mark.slow
def test_fake_lab_recovers_a_block_nudged_mid_push() -> None:
    """block1 is knocked 0.15 m sideways off car1's bumper 2 s into its push, in the simulated world: the
    coordinator's supervisor sees it from motion capture, repairs car1's plan, car1's node switches to the new
    plan without stopping, and the rearrangement is finished (without recovery the trial fails: block_missed,
    block1 3.3 m from its goal)."""
    scenario = load_scenario("S2.a")
    bus = CoordinatorBus(SECRET)
    try:
        with FakeLab(scenario, SECRET, bus, nudge=("block1", 2.0, 0.15)) as lab:
            coordinator = LabCoordinator(scenario, get_system("pushr"), ["car1", "car2"], lab.mocap(), bus, "fake-lab")
            row = coordinator.run_trial(0, "h").row
            events = [(e.kind, e.detail) for e in lab.plant.blocks.events if e.block == 0]
            car1 = lab.nodes[0]
    finally:
        bus.close()
    assert lab.nudged_at is not None and ("lost", "nudged 0.15 m sideways") in events
    assert row["success"], row
    assert set(row) == ROW_KEYS and row["block_errors_m"]["block1"] < 0.1
    ok = [r for r in row["repairs"] if r["ok"]]
    assert ok, row["repairs"]
    first = ok[0]
    assert (first["robots"], first["blocks"], first["replanned"]) == (["car1"], ["block1"], ["car1"])
    assert first["cause"] in ("block_off_path", "block_lost") and first["planning_s"] < 2.0
    # car1 drove every repaired plan of its own, and its car was never stopped from the start to the trial's end
    assert car1.revision == sum("car1" in r["replanned"] for r in ok)
    stops = [e.reason for e in car1.loop.events if e.kind == "stop"]
    assert stops[stops.index("waiting for the start signal") + 1] == "trial over", car1.loop.events


def test_a_node_switches_to_a_repaired_plan_without_stopping(monkeypatch: pytest.MonkeyPatch) -> None:
    """A ``plan`` of the running trial with a higher revision: the node makes its controller by the same factory
    and drives it from the next period, told the time since the plan's start; the start, the statuses and the
    car's motion go on; an old revision is ignored, a broken one stops the car as a fault."""
    from types import SimpleNamespace

    from hardware_io import node as node_module
    from hardware_io.mocap.tracker import PoseTracker
    from hardware_io.onboard import OnboardLoop
    from pushr.control.base import Command, Diagnostics, Observation
    from pushr.planning.pipeline import plan_document

    seen: list[tuple[str, float]] = []
    made: list[str] = []

    class Recorder:
        diagnostics = Diagnostics()

        def __init__(self, plan: Any) -> None:
            self.name = f"plan of {len(plan.times)} states"
            made.append(self.name)

        def warm_up(self, obs: Observation) -> None:
            """Nothing to compile: the node's warm-up path is exercised, the plans are what is checked."""

        def __call__(self, obs: Observation) -> Command:
            seen.append((self.name, obs.t))
            return Command(0.5, 0.0)

    monkeypatch.setattr(node_module, "make_controller", lambda kind, plan, *rest: Recorder(plan))
    scenario = load_scenario("S2.a")
    doc = plan_document(scenario)
    clock = SimpleNamespace(t=100.0)
    poses = {r: (s[0], s[1], s[2]) for r, s in zip(scenario.robot_ids, scenario.robot_starts(), strict=True)}
    sent: list[dict[str, Any]] = []
    motor = SimpleNamespace(command=lambda v, steer: True, stop=lambda: True)
    source = SimulatedSource(lambda: poses, clock=lambda: clock.t)
    loop = OnboardLoop("car1", motor, source, PoseTracker(["car1", "car2"]), clock=lambda: clock.t)  # type: ignore[arg-type]
    node = RobotNode(loop, SimpleNamespace(send_status=sent.append, receive=lambda timeout: []))  # type: ignore[arg-type]
    body = {"robot": "car1", "trial": "t1", "controller": "sampling", "plan": doc}
    node.handle([SimpleNamespace(kind="plan", body=body)])
    loop.start(clock.t)
    for _ in range(3):
        loop.step()
        clock.t += 0.02
    # the repair: car1's plan cut to its first 40 states, starting 5.5 s into the trial
    short = json.loads(json.dumps(doc))
    short["robots"]["car1"]["states"] = short["robots"]["car1"]["states"][:40]
    repair = dict(body, plan=short, revision=1, plan_start=5.5)
    clock.t = 106.0  # 6 s into the trial
    node.handle([SimpleNamespace(kind="plan", body=repair)])
    loop.step()
    assert made == [made[0], "plan of 40 states"] and seen[-1] == ("plan of 40 states", pytest.approx(0.5))
    assert [(e.kind, e.reason) for e in loop.events] == [("stop", "warming up"), ("drive", "after: warming up")]
    assert sum(loop.statuses.values()) == 4 and loop.start_at == 100.0
    status = node.status()
    assert (status["state"], status["revision"], status["finished"]) == ("driving", 1, False)
    duration = float(short["robots"]["car1"]["states"][-1]["t"])
    clock.t = 100.0 + 5.5 + duration + 2.01  # the repaired plan's end + the settle time: finished
    assert node.status()["finished"]
    node.handle([SimpleNamespace(kind="plan", body=dict(repair, plan=None))])  # an old revision: ignored
    assert node.revision == 1 and loop.controller is not None
    node.handle([SimpleNamespace(kind="plan", body=dict(repair, plan=None, revision=2))])  # broken: the car stops
    status = node.status()
    assert (status["state"], status["failure"]) == ("stopped", "fault") and loop.controller is None
    assert status["reason"] == "bad repaired plan: plan: expected a JSON object, got None"


def stalled_lab_trial(monkeypatch: pytest.MonkeyPatch, base: dict[str, Any]) -> Any:
    """S2.a's lab trial in virtual time with robots that never move (the poses stay at the starts): the
    supervisor finds them behind schedule and repairs their plans; car1's node reports each plan sent to it,
    car2's never answers, and the trial ends as a fault.  ``base``: the row's fields the monitor is given.  A
    namespace of ``scenario``, ``trial`` (the monitor's result), ``supervisor``, ``sent`` ((virtual time, body)
    of every ``plan`` message) and ``clock``."""
    from types import SimpleNamespace

    from hardware_io import lab as lab_module
    from pushr.control.supervisor import Supervisor
    from pushr.trial.run import TrialConfig, prepare_trial

    clock = _virtual_clock(monkeypatch, lab_module)
    scenario = load_scenario("S2.a")
    prepared = prepare_trial(scenario, get_system("pushr"), TrialConfig(start_noise=0.0))
    assert prepared.plan is not None
    poses = {r: (s[0], s[1], s[2]) for r, s in zip(scenario.robot_ids, scenario.robot_starts(), strict=True)}
    poses |= {b.id: (b.start[0], b.start[1], 0.0) for b in scenario.blocks}
    status = {r: {"trial": "t", "state": "driving", "finished": False, "revision": 0} for r in scenario.robot_ids}
    sent: list[tuple[float, dict[str, Any]]] = []

    def send(kind: str, body: dict[str, Any]) -> None:
        if kind == "plan":
            sent.append((clock.t, body))
            if body["robot"] == "car1":  # car1 loads it; car2's node never answers
                status["car1"] = dict(status["car1"], revision=body["revision"])

    bus = SimpleNamespace(receive=lambda timeout=0.0: [], send=send)
    source = SimulatedSource(lambda: poses, clock=lambda: clock.t)
    coordinator = LabCoordinator(scenario, get_system("pushr"), ["car1", "car2"], source, bus, "x")  # type: ignore[arg-type]
    coordinator.status = status
    coordinator.inline_supervisor = True  # on the virtual clock planning takes no time
    plans = prepared.plans
    supervisor = Supervisor(scenario, plans, TrialConfig().planner, lambda p: lab_module.OnRobot("sampling"), 60.0)
    trial = coordinator._monitor(base, clock.t, plans, "t", clock.t, supervisor, prepared.plan)
    return SimpleNamespace(scenario=scenario, trial=trial, supervisor=supervisor, sent=sent, clock=clock)


def test_the_coordinator_sends_each_repaired_plan_until_its_robot_reports_it(monkeypatch: pytest.MonkeyPatch) -> None:
    """In virtual time, robots that never move: the supervisor finds them behind schedule and repairs their
    plans; each new plan goes to its robot as a ``plan`` of the trial (revision, start on the trial clock, the
    repaired plan itself in the document), sent again until the robot reports it: car1 does, car2 never does,
    and the trial ends as a fault naming it."""
    from pushr.planning.plan import Plan

    base = {"config_hash": "h", "scenario": "S2.a", "system": "pushr", "plant": "x", "seed": 0, "assignment": {}}
    base |= {"planning_s": 0.0, "overrides": {}, "versions": {}, "host": "", "warmup_ms": {}}
    stalled = stalled_lab_trial(monkeypatch, base)
    row, supervisor, sent = stalled.trial.row, stalled.supervisor, stalled.sent
    repairs = {r.robots[0]: r for r in supervisor.repairs if r.ok}
    assert [r["cause"] for r in row["repairs"]] == ["behind_schedule", "behind_schedule"]
    assert row["repairs"] == [r.as_dict() for r in supervisor.repairs] and set(repairs) == {"car1", "car2"}
    assert (row["failure_reason"], row["failure_detail"]) == (
        "fault",
        "car2: no answer to its repaired plan (revision 1) in 1.5 s",
    )
    car1 = [b for _, b in sent if b["robot"] == "car1"]
    car2 = [(t, b) for t, b in sent if b["robot"] == "car2"]
    assert len(car1) == 1  # reported at once: not sent again
    # sent again every 0.2 s (the first 50 Hz period from then) for 1.5 s, the same message
    gaps = np.diff([t for t, _ in car2])
    assert len(car2) >= 7 and all(b == car2[0][1] for _, b in car2)
    assert gaps.min() >= 0.2 - 1e-9 and gaps.max() <= 0.22 + 1e-9 and gaps.sum() <= 1.5
    for robot, body in (("car1", car1[0]), ("car2", car2[0][1])):
        assert (body["trial"], body["revision"], body["controller"]) == ("t", 1, "sampling")
        assert body["plan_start"] == repairs[robot].time
        # the document gives the robot its repaired plan, with its phases' limits, as the plan loader reads it
        got, want = Plan.from_dict(body["plan"]).robot_plan(robot), repairs[robot].plans[robot]
        np.testing.assert_array_equal(got.times, want.times)
        np.testing.assert_array_equal(got.poses, want.poses)
        assert (got.phases, got.blocks, dict(got.limits)) == (want.phases, want.blocks, dict(want.limits))


class _SlowSupervisor:
    """A supervisor whose second check plans a repair until it is let go (a repair's planning, up to 1.5 s)."""

    def __init__(self) -> None:
        self.go = threading.Event()
        self.seen: list[float] = []
        self.repairs: list[str] = []
        self.threads: set[str] = set()

    def __call__(self, t: float, robot_poses: np.ndarray, block_poses: np.ndarray) -> dict[int, Any]:
        self.seen.append(t)
        self.threads.add(threading.current_thread().name)
        if len(self.seen) == 2:
            self.go.wait(10.0)
            self.repairs.append(f"repair at {t}")
            return {0: "its controller"}
        if t < 0.0:
            raise ValueError("a programming error in a check")
        return {}


def test_the_supervisor_plans_beside_the_monitor_which_goes_on_meanwhile() -> None:
    supervisor = _SlowSupervisor()
    poses, blocks = np.zeros((1, 3)), np.zeros((1, 3))
    with BesideMonitor(supervisor) as beside:  # type: ignore[arg-type]
        assert beside.check(0.00, poses, blocks) is None  # handed the first period's poses
        while len(supervisor.seen) < 1 or not beside._running or not beside._running.done():
            time.sleep(0.001)
        assert beside.check(0.02, poses, blocks) is None  # the first check found nothing; the second starts
        while len(supervisor.seen) < 2:
            time.sleep(0.001)
        for k in range(3, 10):  # the monitor's periods go on while the second check plans: none is handed over
            assert beside.check(0.02 * k, poses, blocks) is None
        assert supervisor.seen == [0.0, 0.02]
        supervisor.go.set()
        while not beside._running.done():
            time.sleep(0.001)
        assert beside.check(0.2, poses, blocks) == "repair at 0.02"  # handed back at the next period ...
        while len(supervisor.seen) < 3:
            time.sleep(0.001)
        assert supervisor.seen == [0.0, 0.02, 0.2]  # ... which hands its poses to the next check
    assert all(name.startswith("pushr-supervisor") for name in supervisor.threads)
    with BesideMonitor(supervisor) as beside, pytest.raises(ValueError, match="programming error"):  # type: ignore[arg-type]
        beside.check(-1.0, poses, blocks)
        while not beside._running.done():
            time.sleep(0.001)
        beside.check(0.0, poses, blocks)  # raised here, in the monitor
