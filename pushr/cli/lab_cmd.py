"""``pushr lab run`` (the coordinator, or the whole fake lab) and ``pushr robot`` (a car's onboard node)."""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import sys
from typing import Any

from pushr.cli import lab_bag
from pushr.cli.common import add_json_flag, finite_float, print_json
from pushr.util.errors import FieldError

DEFAULT_DB = "lab.sqlite"
DEFAULT_PORTS = (5601, 5602)
SEED_FIELD = "{seed}"  # in --mcap: each trial's seed


def register(groups: Any) -> None:
    lab = groups.add_parser("lab", help="run trials on real robots (or on the fake lab)")
    commands = lab.add_subparsers(title="commands", metavar="COMMAND", parser_class=type(lab))
    commands.required = True
    p = commands.add_parser(
        "run",
        help="coordinate lab trials: measured starts, plan, send, monitor, record in the lab database",
        description="Run lab trials of SCENARIO. Robots must run `pushr robot` (or use --fake: the whole chain "
        "on this machine, fake VESCs on pseudo-terminals and a simulated motion capture). Messages are "
        "authenticated with PUSHR_LAB_SECRET (generated for --fake). Each trial is stored in --db with the "
        "simulation store's schema, so `pushr figures --lab-db` and `pushr experiment tables` read it.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="built-in scenario name or scenario file")
    p.add_argument("--robots", help="comma-separated robot ids (default: the scenario's robots; must be those)")
    p.add_argument("--system", default="pushr", help="pushr (default), gp or gp-ca")
    p.add_argument(
        "--controller",
        metavar="NAME",
        help="replace the system's controller on every robot (e.g. pushing-nmpc, nmpc; default: the system's)",
    )
    p.add_argument(
        "--assumed-mu",
        type=finite_float,
        metavar="MU",
        help="with --controller pushing-nmpc: the bumper-block friction it assumes (default 0.25); the lab does not "
        "estimate the block's offset on the bumper, the controller assumes it centred",
    )
    p.add_argument(
        "--mocap",
        metavar="URL",
        help="optitrack://HOST, vicon://HOST, qualisys://HOST, vrpn://HOST, replay:PATH (a ROS bag or a replay log)",
    )
    p.add_argument("--mocap-calibration", metavar="FILE", help="pushr-mocap-calibration/1 file")
    p.add_argument("--db", default=DEFAULT_DB, metavar="LAB.sqlite", help=f"lab results store (default {DEFAULT_DB})")
    p.add_argument("--trials", type=int, default=1, help="trials to have in the database (default 1)")
    p.add_argument("--fake", action="store_true", help="run the fake lab on this machine")
    p.add_argument(
        "--mcap",
        metavar="OUT.mcap",
        help="write each trial as MCAP for Foxglove (poses from motion capture, plans, repairs; docs/foxglove.md); "
        f"with --trials above 1 the path must hold {SEED_FIELD}, replaced by each trial's seed (lab-{SEED_FIELD}.mcap)",
    )
    p.add_argument("--bind", default="tcp://127.0.0.1", help="interface for the robots (default loopback)")
    p.add_argument(
        "--no-recovery",
        dest="recovery",
        action="store_false",
        help="do not repair the plan when pushing goes wrong (default: the supervisor repairs it from motion "
        "capture and sends the robots their new plans; docs/lab.md, Recovery)",
    )
    lab_bag.add_flags(p)
    add_json_flag(p)
    p.set_defaults(handler=cmd_lab_run)

    r = groups.add_parser(
        "robot",
        help="a car's onboard node: motion capture in, its controller, VESC out, at 50 Hz",
        description="Run on a car: connect to the coordinator, wait for a plan and the start signal, drive. "
        "Stops (zero speed, neutral steering) on a stale pose (> 100 ms), a lost plan, a missing start, an "
        "error or Ctrl-C.",
    )
    r.add_argument("--id", required=True, help="this robot's id (e.g. car1)")
    r.add_argument("--vesc", required=True, metavar="PORT", help="the VESC's serial port (e.g. /dev/ttyACM0)")
    r.add_argument("--mocap", required=True, metavar="URL", help="motion capture URL (see pushr lab run)")
    r.add_argument("--calibration", metavar="FILE", help="pushr-vesc-calibration/1 file (default: MuSHR nano)")
    r.add_argument("--mocap-calibration", metavar="FILE", help="pushr-mocap-calibration/1 file")
    r.add_argument("--robots", help="robots to track before a plan arrives (default: this one; a plan brings the rest)")
    r.add_argument("--coordinator", default="127.0.0.1", metavar="HOST", help="the coordinator's address")
    r.add_argument("--ports", default="5601,5602", help="coordinator's command and status ports (default 5601,5602)")
    r.set_defaults(handler=cmd_robot)


def _robots(text: str) -> list[str]:
    robots = [r.strip() for r in text.split(",") if r.strip()]
    if not robots or len(set(robots)) != len(robots):
        raise FieldError("--robots", f"expected distinct comma-separated ids, got {text!r}")
    return robots


def cmd_lab_run(args: argparse.Namespace) -> int:
    from experiments.runner import versions
    from experiments.store import ResultsStore
    from hardware_io.lab import FakeLab, LabCoordinator
    from hardware_io.messages import CoordinatorBus, lab_secret
    from hardware_io.mocap.calibration import load_mocap_calibration
    from hardware_io.mocap.sources import MocapSource, Replay, open_source
    from pushr.control.factory import controller_spec
    from pushr.models.scenario_io import load_scenario
    from pushr.trial.systems import get_system

    scenario = load_scenario(args.scenario)
    system = get_system(args.system, args.controller)
    options: dict[str, Any] = {}
    if args.assumed_mu is not None:
        if system.controller != "pushing-nmpc":
            raise FieldError("--assumed-mu", "applies to --controller pushing-nmpc only")
        if not args.assumed_mu > 0.0:
            raise FieldError("--assumed-mu", f"must be > 0, got {args.assumed_mu:g}")
        options["mu"] = args.assumed_mu
    robots = _robots(args.robots) if args.robots is not None else list(scenario.robot_ids)
    if args.trials < 1:
        raise FieldError("--trials", f"must be >= 1, got {args.trials}")
    flags = lab_bag.check_flags(args, scenario.name)
    replay = flags.recording
    if not args.fake and not args.mocap and replay is None:
        raise FieldError("--mocap", "required without --fake or --replay")
    if args.mcap:
        check_mcap_pattern(args.mcap, args.trials)
    calibration = load_mocap_calibration(args.mocap_calibration) if args.mocap_calibration else None
    plant = "replay" if replay is not None else "fake-lab" if args.fake else "lab"
    recovery = args.recovery and controller_spec(system.controller).tracks_time
    config_hash = lab_config_hash(plant, system.name, options, recovery, replay.digest if replay else None)
    local = args.fake or replay is not None  # the robots' nodes on this machine
    secret = lab_secret(generate=local)
    bus = CoordinatorBus(secret, args.bind, None if local else DEFAULT_PORTS)
    rows = []
    written: list[str] = []
    try:
        with ResultsStore(args.db) as store:
            done = {k[4] for k in store.done_keys(config_hash) if k[1] == scenario.name and k[2] == system.name}
            wanted = [flags.replay_seed] if replay is not None else range(args.trials)
            seeds = [s for s in wanted if s not in done]
            bags = {}  # seed -> its bag (with --bag)
            if flags.bag_dir is not None:
                bags = {s: lab_bag.bag_path(flags.bag_dir, scenario.name, system.name, plant, s) for s in seeds}
            taken = [str(path) for path in bags.values() if path.exists()]
            if taken:  # refused before any trial runs
                raise FieldError("--bag", f"{', '.join(taken)} exists already; a bag is never overwritten")
            for seed in seeds:
                with contextlib.ExitStack() as stack:
                    source: MocapSource
                    timeline = Replay(replay, hold=True) if replay is not None else None
                    if args.fake or timeline is not None:  # the robots' nodes on this machine (and the fake world)
                        lab = stack.enter_context(FakeLab(scenario, secret, bus, seed, replay=timeline))
                        source = timeline.source() if timeline is not None else lab.mocap()
                    else:
                        source = open_source(args.mocap)
                        stack.callback(source.close)
                    recorder = None
                    if seed in bags:
                        extra = {"options": options, "recovery": recovery, "config_hash": config_hash}
                        if replay is not None:
                            extra["replay_of"] = {"bag": str(flags.replay), "digest": replay.digest}
                        up = calibration.up_axis if calibration is not None else "z"
                        recorder = lab_bag.recorder(scenario, system, robots, plant, seed, extra, up)
                    taps = lab_bag.TrialTaps(recorder, timeline)
                    source, coordinator_bus, log = taps.wrap(source, bus)
                    coordinator = LabCoordinator(
                        scenario,
                        system,
                        robots,
                        source,
                        coordinator_bus,
                        plant,
                        calibration,
                        log=log,
                        controller_options=options,
                        versions=versions(),
                        recovery=recovery,
                    )
                    trial = coordinator.run_trial(seed, config_hash)
                if recorder is not None:  # the bag first: a trial is stored only once its bag is whole
                    recorder.outcome(trial.row)
                    recorder.write(bags[seed])
                store.add(trial.row)
                rows.append(trial.row)
                if args.mcap and trial.recording is not None:
                    from pushr.metrics.mcap_log import write_trial_mcap

                    written.append(str(write_trial_mcap(trial.recording, mcap_path(args.mcap, seed), "--mcap")))
                if not args.json:
                    print(trial_line(scenario.name, seed, trial.row), flush=True)
                    if args.mcap:
                        print(f"wrote {written[-1]}", flush=True)
                    if replay is not None:
                        print(replay_line(flags.replay or "", replay.outcome, trial.row), flush=True)
    finally:
        bus.close()
    if args.json:
        report: dict[str, Any] = {"db": args.db, "plant": plant, "ran": len(rows), "trials": rows}
        if args.mcap:
            report["mcap"] = written  # the files written, one per trial run, in the order of ``trials``
        if replay is not None:
            recorded = replay.outcome
            report["replay"] = {
                "bag": flags.replay,
                "recorded": recorded,
                "differences": None if recorded is None or not rows else lab_bag.outcome_differences(recorded, rows[0]),
            }
        print_json(report)
    return 0


def mcap_path(pattern: str, seed: int) -> str:
    """The ``--mcap`` file of the trial with ``seed``: ``pattern`` with :data:`SEED_FIELD` replaced by it."""
    return pattern.replace(SEED_FIELD, str(seed))


def check_mcap_pattern(pattern: str, trials: int) -> None:
    """``--mcap``: an ``.mcap`` file, writable, with :data:`SEED_FIELD` when more than one trial may run (else
    each trial would replace the last); a :class:`FieldError` otherwise, before any trial runs."""
    from pushr.metrics.mcap_log import check_mcap_path
    from pushr.util.atomic import check_writable

    if trials > 1 and SEED_FIELD not in pattern:
        raise FieldError(
            "--mcap", f"with --trials {trials} the path must hold {SEED_FIELD}, e.g. lab-{SEED_FIELD}.mcap"
        )
    path = mcap_path(pattern, 0)
    check_mcap_path(path, "--mcap")
    check_writable(path, "--mcap")


def replay_line(bag: str, recorded: dict[str, Any] | None, row: dict[str, Any]) -> str:
    """A replay's outcome against the recorded one, in words."""
    if recorded is None:
        return f"replay of {bag}: the bag holds no recorded outcome to compare with"
    differences = lab_bag.outcome_differences(recorded, row)
    if not differences:
        return f"replay of {bag}: the recorded outcome (success, failure reason, block errors) reproduced"
    return f"replay of {bag}: differs from the recorded outcome: " + "; ".join(differences)


def lab_config_hash(plant: str, system: str, options: dict[str, Any], recovery: bool, replay: str | None = None) -> str:
    """The lab trials' config hash (16 hex digits) from what sets them apart: the plant (``lab``, ``fake-lab``,
    ``replay``), the system, its controller options, whether the supervisor repairs the plan and, for a replay,
    the recording's digest (each recording's replay is a trial of its own)."""
    identity: dict[str, Any] = {"plant": plant, "system": system}
    if replay is not None:
        identity["replay"] = replay
    if options:
        identity["options"] = options  # (kept out when empty: the hashes of earlier lab databases stay valid)
    if recovery:  # (kept out when off: earlier lab databases' trials ran without it, and keep their hash)
        identity["recovery"] = True
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:16]


def trial_line(scenario: str, seed: int, row: dict[str, Any]) -> str:
    """One lab trial in words, with units: outcome, makespan (s), minimum distance (m), block errors (m),
    tracking errors (m) and the controllers' warm-up (ms)."""

    def unit(value: float | None, fmt: str, suffix: str) -> str:
        return "-" if value is None else f"{value:{fmt}} {suffix}"

    detail = f" ({row['failure_detail']})" if row.get("failure_detail") else ""
    outcome = "success" if row["success"] else f"failed: {row['failure_reason']}{detail}"
    parts = [
        f"makespan {unit(row['makespan_s'], '.2f', 's')}",
        f"min distance {unit(row['min_distance_m'], '.3f', 'm')}",
    ]
    if row["block_errors_m"]:
        parts.append("block errors " + ", ".join(f"{b} {e:.3f} m" for b, e in row["block_errors_m"].items()))
    if row["tracking_error_m"]:
        tracking = ", ".join(f"{r} {unit(e, '.3f', 'm')}" for r, e in row["tracking_error_m"].items())
        parts.append(f"tracking error {tracking}")
    warm = {r: ms for r, ms in (row.get("warmup_ms") or {}).items() if ms is not None}
    if warm:
        parts.append("warm-up " + ", ".join(f"{r} {ms:.0f} ms" for r, ms in warm.items()))
    repairs = row.get("repairs") or []
    if repairs:
        parts.append(
            "repairs "
            + ", ".join(f"{r['cause']} at {r['time_s']:.2f} s{'' if r['ok'] else ' (failed)'}" for r in repairs)
        )
    return f"{scenario} trial {seed}: {outcome}; " + "; ".join(parts)


def cmd_robot(args: argparse.Namespace) -> int:
    from hardware_io.messages import RobotBus, lab_secret
    from hardware_io.mocap.calibration import load_mocap_calibration
    from hardware_io.mocap.sources import open_source
    from hardware_io.mocap.tracker import PoseTracker
    from hardware_io.node import RobotNode
    from hardware_io.onboard import OnboardLoop
    from hardware_io.vesc.calibration import VescCalibration, load_calibration
    from hardware_io.vesc.link import VescDriver, VescLink

    robots = _robots(args.robots) if args.robots else [args.id]
    if args.id not in robots:
        robots.insert(0, args.id)
    try:
        ports = tuple(int(p) for p in args.ports.split(","))
    except ValueError:
        ports = ()
    if len(ports) != 2:
        raise FieldError("--ports", f"expected two port numbers, got {args.ports!r}")
    secret = lab_secret()
    calibration = load_calibration(args.calibration) if args.calibration else VescCalibration()
    mocap_cal = load_mocap_calibration(args.mocap_calibration) if args.mocap_calibration else None
    source = open_source(args.mocap)
    driver = VescDriver(VescLink(args.vesc), calibration)
    loop = OnboardLoop(args.id, driver, source, PoseTracker(robots, mocap_cal))
    host = args.coordinator
    bus = RobotBus(secret, args.id, f"tcp://{host}:{ports[0]}", f"tcp://{host}:{ports[1]}")
    node = RobotNode(loop, bus)
    print(f"{args.id}: waiting for a plan from {host} (Ctrl-C stops the car)", file=sys.stderr)
    try:
        node.run()
    except KeyboardInterrupt:
        print(f"{args.id}: stopped (Ctrl-C); zero speed sent", file=sys.stderr)
        return 130
    finally:
        bus.close()
        source.close()
        driver.link.close()
    return 0
