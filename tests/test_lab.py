"""The fake lab end to end (hardware_io.lab, ``pushr lab run --fake``): real onboard nodes, fake VESCs on
pseudo-terminals, simulated motion capture, the real coordinator; the lab database read by ``pushr figures``."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from experiments.store import ResultsStore
from hardware_io.lab import FakeLab, LabCoordinator, LabError
from hardware_io.messages import CoordinatorBus
from pushr.cli.main import main
from pushr.errors import FieldError
from pushr.scenario_io import load_scenario
from pushr.systems import get_system

SECRET = b"a test secret for the fake lab"


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "robots"), [("S2.a", "car1,car2"), ("S4.a", "car1,car2,car3,car4")])
def test_fake_lab_trial_end_to_end(
    scenario: str, robots: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "lab.sqlite"
    assert main(["lab", "run", scenario, "--robots", robots, "--fake", "--db", str(db), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ran"] == 1 and report["plant"] == "fake-lab"
    trial = report["trials"][0]
    assert trial["success"], trial
    # The same plan tracked in simulation takes about the same time (REPRODUCTION.md: S2.a 22.3 s, S4.a 21.3 s).
    assert trial["makespan_s"] == pytest.approx({"S2.a": 22.3, "S4.a": 21.3}[scenario], abs=1.5)
    with ResultsStore(db) as store:
        rows = store.rows()
    assert [(r["scenario"], r["plant"], r["system"], r["success"]) for r in rows] == [
        (scenario, "fake-lab", "pushr", True)
    ]
    # Re-running with --trials 1 finds the trial there and runs nothing.
    assert main(["lab", "run", scenario, "--robots", robots, "--fake", "--db", str(db), "--json"]) == 0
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

            def read() -> float:  # Ctrl-C once both cars have been driving for a second
                if all(abs(v.command[0]) > 0.05 for v in lab.vescs.values()):
                    since.append(time.monotonic())
                    if since[-1] - since[0] > 1.0:
                        moving.extend(abs(v.command[0]) > 0.05 for v in lab.vescs.values())
                        raise KeyboardInterrupt
                return real_read()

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
    loop = OnboardLoop("car1", Motor(), SimpleNamespace(), PoseTracker(["car1"]), clock=lambda: 0.0)  # type: ignore[arg-type]
    node = RobotNode(loop, bus)  # type: ignore[arg-type]
    body = {"robot": "car1", "trial": "t1", "controller": "pushing-nmpc", "options": {"mu": 0.3}, "plan": plan}
    node.handle([SimpleNamespace(kind="plan", body=body)])
    assert node.trial == "t1" and loop.controller is not None
    assert loop.controller.name == "pushing-nmpc" and loop.controller.mu == 0.3  # type: ignore[attr-defined]
    # A bad option is refused like a bad plan: the robot reports why and loads nothing.
    bad = dict(body, trial="t2", options={"mu": -1})
    node.handle([SimpleNamespace(kind="plan", body=bad)])
    assert node.trial == "t1" and "options.mu" in str(bus.sent[-1]["reason"])
