"""The lab coordinator (``pushr lab run``) and the fake lab that runs the whole chain on one machine.

A lab trial (:meth:`LabCoordinator.run_trial`):

1. the robots' actual start poses from motion capture; refuse to start if a robot is missing or farther than
   ``start_tolerance`` (0.3 m, 0.5 rad) from its start in the scenario;
2. plan from those starts with the chosen system (:func:`pushr.trial.run.prepare_trial`, no perturbation: the
   measured starts are the perturbation), a system with a global plan (``pushr``, ``gp``, ``gp-ca``);
3. send each robot its plan and controller name until every robot reports it loaded -- which a robot does
   only once its controller is warmed up (:mod:`.node`; ``warmup_ms`` per robot in the row) -- then one common
   start time, one second ahead, sent until every robot has echoed it (else everyone is stopped: a
   :class:`LabError`); every message authenticated, :mod:`.messages`;
4. monitor at 50 Hz (paced: a source that never waits must not make it spin) from motion capture (robots and
   blocks, tracked as rigid bodies named by their ids):
   collisions and the arena with the simulator's checker, the robots' status (a robot that stops for a fault,
   e.g. a stale pose or a lost VESC link, aborts the trial for all: ``fault``), and -- with recovery, the default
   for a controller that tracks the plan's time -- the simulator's supervisor (:mod:`pushr.control.supervisor`)
   on those poses: each repaired plan goes to its robot as a ``plan`` of the running trial with its
   ``revision`` and ``plan_start`` (the repair's time, s on the trial clock; :class:`RepairLink`), which the
   robot's node switches to without stopping (:mod:`.node`); until every robot has finished its current plan
   or the time limit (2 x the plan's makespan + 20 s, :mod:`pushr.planning.timing`, extended by repairs);
5. stop everyone and record the trial in the lab database (the results store's schema: ``plant`` is ``lab``
   or ``fake-lab``), evaluated and made a row as in simulation (:func:`pushr.metrics.evaluate.evaluate`,
   :func:`pushr.metrics.row.trial_row`: success, makespan, minimum distance, block errors, tracking errors;
   ``repairs``, the supervisor's records, beside them).

The fake lab (:class:`FakeLab`): the kinematic plant with quasistatic blocks stepped in real time at 50 Hz
(periods a late thread missed are made up: :meth:`FakeLab.advance_to`) by the commands its fake VESCs decode
from the real byte stream (one pseudo-terminal per robot), a simulated
motion capture of that plant, one real :class:`~.node.RobotNode` per robot (threads) and the real coordinator;
optionally a block nudged off its bumper mid-push (``nudge``), a disturbance for the supervisor to repair.
With a ``replay`` (``pushr lab run --replay``) the fake lab has no world: its nodes see a recorded session's
motion capture (:class:`~hardware_io.mocap.sources.Replay`), which the coordinator monitors, and their commands
move nothing.
"""

from __future__ import annotations

import contextlib
import math
import os
import platform
import socket
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from hardware_io.messages import CommandBus, CoordinatorBus, Message, RobotBus
from hardware_io.mocap.calibration import MocapCalibration
from hardware_io.mocap.sources import MocapSource, Replay, SimulatedSource
from hardware_io.mocap.tracker import PoseTracker, PoseUnavailable
from hardware_io.node import RobotNode
from hardware_io.onboard import OnboardLoop
from hardware_io.vesc.fake import FakeVesc
from hardware_io.vesc.link import VescDriver, VescLink
from pushr.control.base import Command, Diagnostics, Observation
from pushr.control.factory import controller_spec
from pushr.control.supervisor import RecoverySettings, Repair, Supervisor
from pushr.metrics.evaluate import TrialEvaluation, evaluate, never_ran
from pushr.metrics.mcap_log import TrialRecording
from pushr.metrics.row import trial_row
from pushr.models.car import CarParams
from pushr.models.scenario import Scenario
from pushr.planning.plan import Plan, RobotPath, RobotPlan
from pushr.planning.timing import time_limit
from pushr.sim.collisions import CollisionChecker
from pushr.trial.systems import System
from pushr.util.errors import FieldError, PushrError

RATE_HZ = 50.0
START_DELAY_S = 1.0  # s: the common start this far ahead of the robots' acknowledgement of the plan
PLAN_RESEND_S = 0.5  # s: the plan again to a robot that has not answered (a message lost while connecting)
LOAD_TIMEOUT_S = 60.0  # s: for every robot to load the plan and warm its controller up (compiles, when cold)
REPAIR_RESEND_S = 0.2  # s: a repaired plan again to a robot whose status does not report it yet
REPAIR_ACK_S = 1.5  # s: a robot that has not reported its repaired plan by then stops the trial (``fault``)


class LabError(PushrError):
    """The lab cannot run the trial (a robot missing or misplaced, robots not answering): exit code 3."""

    exit_code = 3


@dataclass
class LabTrial:
    """One lab trial's row for the results store (see :mod:`experiments.store`) and its recorded poses; its
    ``recording`` is what ``pushr lab run --mcap`` writes (:func:`pushr.metrics.mcap_log.write_trial_mcap`): the
    poses from motion capture, the plans (the repaired ones too), the repairs, the outcome; no commands or solve
    times (the controllers run on the cars)."""

    row: dict[str, Any]
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    block_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    recording: TrialRecording | None = None


def _contact(car_poses: np.ndarray, blocks: np.ndarray, car: CarParams, sizes: np.ndarray) -> np.ndarray:
    """Which robot's bumper each block rests on (-1: none), judged from poses alone (the lab has no contact
    sensor): the block centre at most its side (+2 cm) ahead of the bumper face and within the bumper's
    reach sideways (half the car's width plus half the block, as the simulator's block model); ``sizes`` ``(m,)``
    the blocks' sides (m)."""
    out = np.full(len(blocks), -1, dtype=np.int64)
    for j, ((bx, by, _), size) in enumerate(zip(blocks, sizes, strict=True)):
        reach = 0.5 * car.width + 0.5 * size
        for i, (x, y, yaw) in enumerate(car_poses):
            c, s = math.cos(yaw), math.sin(yaw)
            ahead = c * (bx - x) + s * (by - y) - car.front
            lateral = -s * (bx - x) + c * (by - y)
            if -0.01 <= ahead <= size + 0.02 and abs(lateral) <= reach:
                out[j] = i
                break
    return out


class LabCoordinator:
    """Runs lab trials of one scenario and system with the given robots (module docstring)."""

    def __init__(
        self,
        scenario: Scenario,
        system: System,
        robots: list[str],
        source: MocapSource,
        bus: CommandBus,
        plant_name: str = "lab",
        calibration: MocapCalibration | None = None,
        start_tolerance: tuple[float, float] = (0.3, 0.5),
        log: Callable[[str], None] | None = None,
        controller_options: Mapping[str, Any] | None = None,
        versions: Mapping[str, str] | None = None,
        recovery: bool = True,
        recovery_settings: RecoverySettings | None = None,
    ) -> None:
        if not system.plans:
            raise FieldError(
                "--system", f"the lab runs systems with a global plan (pushr, gp, gp-ca), not {system.name!r}"
            )
        if sorted(robots) != sorted(scenario.robot_ids):
            raise FieldError(
                "--robots", f"{scenario.name} needs robots {', '.join(scenario.robot_ids)}, got {', '.join(robots)}"
            )
        self.scenario, self.system, self.robots = scenario, system, list(scenario.robot_ids)
        self.source, self.bus, self.plant_name = source, bus, plant_name
        self.blocks = list(scenario.block_ids)
        self.tracker = PoseTracker(self.robots + self.blocks, calibration, max_age=0.2)
        self.start_tolerance = start_tolerance
        self.log = log or (lambda text: None)
        self.status: dict[str, dict[str, Any]] = {}
        # sent with the plan to every robot's node (its params dataclass, pushr.control.params), e.g. pushing-nmpc's mu
        self.controller_options = dict(controller_options or {})
        # recorded in every row (``versions``), e.g. the git commit; the CLI gives the results store's
        self.versions = dict(versions or {})
        # the supervisor repairs the plan from motion capture (a controller that tracks the plan's time only)
        self.recovery = recovery and controller_spec(system.controller).tracks_time
        self.recovery_settings = recovery_settings
        # the supervisor's checks in the monitor's thread (a monitor on a virtual clock) instead of beside it
        self.inline_supervisor = False

    def _read(self, timeout: float = 0.02) -> float:
        """Take in the newest frame (waiting up to ``timeout`` s for one) and the robots' messages; the time
        (monotonic, s) the poses are judged at: the newest frame's stamp when it is newer than the start of this
        read (a frame the source waited for), else the start (so this thread's own delays do not age the poses it
        just read)."""
        now = time.monotonic()
        frame = self.source.next_frame(timeout)
        if frame is not None:
            self.tracker.update(frame)
            now = max(now, frame.stamp)
        for message in self.bus.receive(0.0):
            self._note(message)
        return now

    def _note(self, message: Message) -> None:
        if message.kind == "status":
            self.status[message.sender] = message.body

    def _measured_starts(self) -> np.ndarray:
        deadline = time.monotonic() + 2.0
        while True:
            now = self._read()
            try:
                return np.array([self.tracker.latest(r, now).pose for r in self.robots])
            except PoseUnavailable as exc:
                if time.monotonic() > deadline:
                    raise LabError(f"motion capture: {exc}; is every robot's rigid body tracked?") from None

    def run_trial(self, seed: int, config_hash: str) -> LabTrial:
        from pushr.trial.run import TrialConfig, prepare_trial

        started = time.perf_counter()
        starts = self._measured_starts()
        for robot, measured, planned in zip(self.robots, starts, self.scenario.robot_starts(), strict=True):
            dist = math.hypot(*(measured[:2] - planned[:2]))
            turn = abs(math.remainder(measured[2] - planned[2], 2 * math.pi))
            if dist > self.start_tolerance[0] or turn > self.start_tolerance[1]:
                raise LabError(
                    f"{robot} is {dist:.2f} m and {turn:.2f} rad from its start in {self.scenario.name}; "
                    f"place it within {self.start_tolerance[0]:g} m and {self.start_tolerance[1]:g} rad"
                )
        measured = self.scenario.with_robot_starts(starts)
        config = TrialConfig(seed=seed, start_noise=0.0)
        prepared = prepare_trial(measured, self.system, config)
        trial_id = uuid.uuid4().hex[:12]
        base = {
            "config_hash": config_hash,
            "scenario": self.scenario.name,
            "system": self.system.name,
            "plant": self.plant_name,
            "seed": seed,
            "assignment": prepared.assignment,
            "planning_s": prepared.planning_s,
            "overrides": {},
            "versions": {"pushr": _version(), "python": platform.python_version(), **self.versions, "trial": trial_id},
            "host": f"{socket.gethostname()}:{os.getpid()}",
        }
        if prepared.failure is not None:
            failed = never_ran(self.scenario.blocks, "planning_failed", prepared.failure)
            none = (np.zeros(0), np.zeros((0, len(self.robots), 3)), np.zeros((0, len(self.blocks), 3)))
            recording = self._recording(base, none, [], [], failed, "", CarParams())
            return LabTrial(self._row(base | {"warmup_ms": {}}, started, failed, {}, []), recording=recording)
        plans = prepared.plans
        document = prepared.plan.to_dict() if prepared.plan is not None else None  # what each robot's loader reads
        # 3. plans until every robot has loaded its own and is warm, then the start
        self.status = {}
        deadline = time.monotonic() + LOAD_TIMEOUT_S
        while True:
            states = {r: self.status.get(r, {}) for r in self.robots}
            mine = {r: s for r, s in states.items() if s.get("trial") == trial_id}
            refused = [f"{r}: {s.get('reason')}" for r, s in mine.items() if s.get("state") == "stopped"]
            if refused:
                self._abort("a robot refused the plan")
                raise LabError(f"the plan was refused: {'; '.join(refused)}")
            if all(mine.get(r, {}).get("state") == "loaded" for r in self.robots):
                break
            if time.monotonic() > deadline:
                missing = [r for r in self.robots if mine.get(r, {}).get("state") != "loaded"]
                self._abort("robots did not load the plan")
                raise LabError(f"no answer to the plan from {', '.join(missing)} within {LOAD_TIMEOUT_S:g} s")
            for r in self.robots:
                if r not in mine:  # (a robot warming up has it: it is not sent again)
                    self.bus.send("plan", self._plan_body(r, trial_id, document))
            end = time.monotonic() + PLAN_RESEND_S
            while time.monotonic() < end:
                self._read()
        base["warmup_ms"] = {r: self.status[r].get("warmup_ms") for r in self.robots}
        start_mono = self._start(trial_id)
        self.log(f"{self.scenario.name}: trial {trial_id} starts")
        try:
            supervisor = None
            if self.recovery and prepared.plan is not None:
                supervisor = Supervisor(
                    measured,
                    plans,
                    config.planner,
                    lambda plan: OnRobot(self.system.controller),
                    time_limit(max(p.duration for p in plans)),
                    self.recovery_settings,
                )
            return self._monitor(base, started, plans, trial_id, start_mono, supervisor, prepared.plan)
        except BaseException as exc:  # Ctrl-C or a bug here: every robot stops before the coordinator goes
            self._abort(f"coordinator stopped: {type(exc).__name__}")
            raise

    def _plan_body(
        self, robot: str, trial_id: str, document: dict[str, Any] | None, revision: int = 0, plan_start: float = 0.0
    ) -> dict[str, Any]:
        """A ``plan`` message's body; a repair's (``revision`` >= 1) adds its revision and its start (s on the
        trial clock)."""
        body: dict[str, Any] = {
            "robot": robot,
            "trial": trial_id,
            "controller": self.system.controller,
            "options": self.controller_options,
            "plan": document,
        }
        if self.recovery:  # repairs re-time the robots: each car's controller is guarded against the others
            body["guard"] = True
        if revision:
            body |= {"revision": revision, "plan_start": plan_start}
        return body

    def _start(self, trial_id: str) -> float:
        """Send the common start time (``START_DELAY_S`` ahead, this machine's wall clock) until every robot has
        echoed it, and return it on this machine's monotonic clock; :class:`LabError` (everyone stopped) if a
        robot has not acknowledged it by then: no robot drives on a start the others may not have."""
        start_wall = time.time() + START_DELAY_S
        start_mono = time.monotonic() + START_DELAY_S
        while True:
            self.bus.send("start", {"robot": "*", "trial": trial_id, "start_at": start_wall})
            end = time.monotonic() + 0.05
            while time.monotonic() < end:
                self._read()
            pending = [r for r in self.robots if self.status.get(r, {}).get("start_at") != start_wall]
            if not pending:
                return start_mono
            if time.monotonic() >= start_mono:
                self._abort("a robot missed the start signal")
                raise LabError(f"{', '.join(pending)} did not acknowledge the start within {START_DELAY_S:g} s")

    def _monitor(
        self,
        base: dict[str, Any],
        started: float,
        plans: list[RobotPlan],
        trial_id: str,
        t0: float,
        supervisor: Supervisor | None = None,
        plan: Plan | None = None,
    ) -> LabTrial:
        """Monitor the trial from its start (``t0``, monotonic s); with a ``supervisor``, repair its plan: each
        repaired plan goes to its robot as a ``plan`` message of this trial (:class:`RepairLink`), and the time
        limit and the robots' finish follow the repaired plans."""
        scenario = self.scenario
        car = plans[0].car
        checker = CollisionChecker.for_scenario(scenario, car)
        limit = time_limit(max(p.duration for p in plans))
        link = RepairLink(self, trial_id, plan) if supervisor is not None and plan is not None else None
        beside = None
        if supervisor is not None and link is not None:
            beside = BesideMonitor(supervisor, inline=self.inline_supervisor)
        with beside or contextlib.nullcontext():  # a check under way is waited for after the robots are stopped
            times, poses, blocks, end_reason, detail = self._follow(trial_id, t0, limit, checker, car, beside, link)
            self._abort("trial over" if end_reason == "finished" else end_reason)
        times_a = np.array(times)
        poses_a = np.array(poses).reshape(-1, len(self.robots), 3)
        blocks_a = np.array(blocks).reshape(-1, len(self.blocks), 3)
        # what each robot last reported (its status comes five times a second: the last periods may be missing)
        statuses = {r: s.get("statuses") or {} for r, s in self.status.items() if s.get("trial") == trial_id}
        evaluation = evaluate(
            times_a,
            poses_a,
            blocks_a,
            scenario.blocks,
            plans=plans,
            timed_plans=True,
            end_reason=end_reason,
            end_detail=detail,
        )
        repairs = [r.as_dict() for r in supervisor.repairs] if supervisor is not None else []
        row = self._row(base, started, evaluation, statuses, repairs)
        history = supervisor.plan_history() if supervisor is not None else [(0.0, p.robot, p) for p in plans]
        given = list(supervisor.repairs) if supervisor is not None else []
        recording = self._recording(base, (times_a, poses_a, blocks_a), history, given, evaluation, end_reason, car)
        return LabTrial(row, times_a, poses_a, blocks_a, recording)

    def _recording(
        self,
        base: Mapping[str, Any],
        samples: tuple[np.ndarray, np.ndarray, np.ndarray],
        plans: list[tuple[float, str, RobotPlan]],
        repairs: list[Repair],
        evaluation: TrialEvaluation,
        end_reason: str,
        car: CarParams,
    ) -> TrialRecording:
        """The trial as ``--mcap`` writes it (:class:`LabTrial`): ``samples`` the monitor's times ``(T,)`` (s on the
        trial clock) and the robots' ``(T, n, 3)`` and blocks' ``(T, m, 3)`` poses from motion capture then."""
        times, poses, block_poses = samples
        info = {key: str(base[key]) for key in ("scenario", "system", "plant", "seed")}
        trial = base.get("versions", {}).get("trial")
        if trial:
            info["trial"] = str(trial)
        return TrialRecording(
            scenario=self.scenario,
            car=car,
            times=times,
            poses=poses,
            block_poses=block_poses,
            plans=plans,
            repairs=repairs,
            evaluation=evaluation,
            end_reason=end_reason,
            info=info,
        )

    def _follow(
        self,
        trial_id: str,
        t0: float,
        limit: float,
        checker: CollisionChecker,
        car: CarParams,
        beside: BesideMonitor | None,
        link: RepairLink | None,
    ) -> tuple[list[float], list[np.ndarray], list[np.ndarray], str, str]:
        """The monitor's loop (:meth:`_monitor`): the times, robot and block poses it saw, and why it ended (the
        end reason and its detail)."""
        supervisor = beside.supervisor if beside is not None else None
        sizes = np.array([b.size for b in self.scenario.blocks], dtype=float)
        times: list[float] = []
        poses: list[np.ndarray] = []
        blocks: list[np.ndarray] = []
        end_reason, detail = "time limit", ""
        # Paced at RATE_HZ: a source that never waits (the fake lab's simulated motion capture gives a frame per
        # call) would otherwise spin this loop at hundreds of hertz, taking the CPU and the interpreter lock from
        # the robots' nodes and the fake world that share the process.
        period, next_tick = 1.0 / RATE_HZ, time.monotonic()
        while True:
            delay = next_tick - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            else:
                next_tick = time.monotonic()  # late: no burst of catching-up periods
            next_tick += period
            now = self._read(0.0)  # the newest frame (a real capture system's is at most one of its periods old)
            t = now - t0
            if t > (supervisor.time_limit if supervisor is not None else limit):
                break
            try:
                robot_poses = np.array([self.tracker.latest(r, now).pose for r in self.robots])
                block_poses = np.array([self.tracker.latest(b, now).pose for b in self.blocks]).reshape(-1, 3)
            except PoseUnavailable as exc:
                end_reason, detail = "fault", f"motion capture: {exc}"
                break
            if t >= 0.0:
                times.append(t)
                poses.append(robot_poses)
                blocks.append(block_poses)
                failure = checker.check(t, robot_poses, block_poses, _contact(robot_poses, block_poses, car, sizes))
                if failure is not None:
                    end_reason, detail = failure.kind, failure.detail
                    break
                if beside is not None and link is not None:
                    repair = beside.check(t, robot_poses, block_poses)
                    if repair is not None:  # a repair: its plans to their robots
                        link.send(repair.time, repair.plans)
                        self.log(f"{t:.2f} s: repair ({repair.cause}) of {', '.join(repair.replanned)}")
                    late = link.resend(self.status)
                    if late:
                        end_reason, detail = "fault", late
                        break
            faults = [
                (s.get("failure") or "fault", f"{r}: {s.get('reason')}")
                for r, s in self.status.items()
                if s.get("trial") == trial_id
                and s.get("state") == "stopped"
                and t >= 0.0
                and s.get("reason") not in ("", "waiting for the start signal")
            ]
            if faults:  # a controller's exception first: it is the cause, a fault beside it may be its effect
                errors_first = sorted(faults, key=lambda f: f[0] != "controller_error")
                end_reason = "controller_error" if errors_first[0][0] == "controller_error" else "fault"
                detail = "; ".join(d for _, d in errors_first)
                break
            # every robot at the end of its current plan (a repaired one's once it has reported it)
            if t > 0.5 and all(
                self.status.get(r, {}).get("finished") and (link is None or link.acknowledged(r, self.status))
                for r in self.robots
            ):
                end_reason = "finished"
                break
        return times, poses, blocks, end_reason, detail

    def _abort(self, reason: str) -> None:
        for _ in range(5):
            self.bus.send("abort", {"robot": "*", "reason": reason})
            time.sleep(0.01)

    @staticmethod
    def _row(
        base: dict[str, Any],
        started: float,
        evaluation: TrialEvaluation,
        statuses: Mapping[str, Mapping[str, int]],
        repairs: list[dict[str, Any]],
    ) -> dict[str, Any]:
        """The store row (:func:`pushr.metrics.row.trial_row`, as simulation's); ``statuses``: the robots'
        controller statuses as they reported them ({robot: {status: periods}}); ``repairs``: the supervisor's
        records (:meth:`pushr.control.supervisor.Repair.as_dict`, as ``pushr run --json``'s)."""
        wall_s = time.perf_counter() - started
        return trial_row(**base, evaluation=evaluation, wall_s=wall_s, controller_statuses=statuses, repairs=repairs)


class OnRobot:
    """A lab robot's controller as the coordinator's supervisor makes it: the controller itself runs on the robot
    (:mod:`.node`, made there by the same factory from the plan message), so this one is never called."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.diagnostics = Diagnostics()

    def __call__(self, obs: Observation) -> Command:
        raise RuntimeError(f"the {self.name} controller of a lab robot runs on the robot, not on the coordinator")


class BesideMonitor:
    """The supervisor checked beside the monitor, in a thread of its own: a check that plans a repair (up to the
    supervisor's ``planning_time_limit``) leaves the monitor's collision checks, status and time limit at 50 Hz
    meanwhile, as the robots keep driving their plans.  One check at a time, each on the poses of the period it
    was handed; its repair is handed back at the first period after it is done.  An exception in a check is
    raised in the monitor.  ``inline``: every check in the monitor's own thread, its repair handed back at once
    (for a monitor on a virtual clock, on which planning takes no time)."""

    def __init__(self, supervisor: Supervisor, inline: bool = False) -> None:
        self.supervisor = supervisor
        self.inline = inline
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="pushr-supervisor")
        self._running: Future[bool] | None = None

    def _check(self, t: float, robot_poses: np.ndarray, block_poses: np.ndarray) -> bool:
        return bool(self.supervisor(t, robot_poses, block_poses))

    def check(self, t: float, robot_poses: np.ndarray, block_poses: np.ndarray) -> Repair | None:
        """The repair a finished check made (None: none, or the check is still running); the supervisor is
        handed these poses (``t`` s on the trial clock; robots ``(n, 3)``, blocks ``(m, 3)``) when it is free."""
        if self.inline:
            return self.supervisor.repairs[-1] if self._check(t, robot_poses, block_poses) else None
        repair = None
        if self._running is not None and self._running.done():
            if self._running.result():
                repair = self.supervisor.repairs[-1]
            self._running = None
        if self._running is None:
            self._running = self._pool.submit(self._check, t, robot_poses.copy(), block_poses.copy())
        return repair

    def __enter__(self) -> BesideMonitor:
        return self

    def __exit__(self, *exc: object) -> None:
        """Wait for the check under way (a repair it makes comes too late: the trial is over) and stop."""
        self._pool.shutdown(wait=True)


class RepairLink:
    """The supervisor's repaired plans on their way to the robots (module docstring): each a ``plan`` message of
    the running trial, the robot's next ``revision`` with its ``plan_start`` (s on the trial clock), whose
    document is the trial's plan with the robots' current paths (and the repaired plan's phase limits: a repair
    may turn harder while pushing); sent again every ``REPAIR_RESEND_S`` until the robot's status reports it."""

    def __init__(self, coordinator: LabCoordinator, trial_id: str, plan: Plan) -> None:
        self.coordinator, self.trial_id, self.plan = coordinator, trial_id, plan
        self.paths = dict(plan.paths)
        self.revision = {r: 0 for r in plan.robot_ids}
        self.pending: dict[str, tuple[dict[str, Any], float, float]] = {}  # robot -> (body, first, last sent)

    def document(self, plan: RobotPlan) -> dict[str, Any]:
        """The ``pushr-plan/1`` document that gives ``plan``'s robot that plan (:meth:`Plan.robot_plan`)."""
        self.paths[plan.robot] = RobotPath(plan.robot, plan.times, plan.poses, plan.phases, plan.blocks)
        return replace(self.plan, phases=dict(plan.limits), paths=dict(self.paths), statistics=None).to_dict()

    def send(self, start: float, plans: Mapping[str, RobotPlan]) -> None:
        """Send each robot its repaired plan, starting at ``start`` (s on the trial clock)."""
        now = time.monotonic()
        for robot, plan in plans.items():
            self.revision[robot] += 1
            body = self.coordinator._plan_body(robot, self.trial_id, self.document(plan), self.revision[robot], start)
            self.coordinator.bus.send("plan", body)
            self.pending[robot] = (body, now, now)

    def acknowledged(self, robot: str, status: Mapping[str, Mapping[str, Any]]) -> bool:
        """Whether the robot's status reports its latest plan."""
        return int(status.get(robot, {}).get("revision") or 0) >= self.revision[robot]

    def resend(self, status: Mapping[str, Mapping[str, Any]]) -> str:
        """Send again what a robot has not reported; the fault detail of one that has not for ``REPAIR_ACK_S``
        ("": none)."""
        now = time.monotonic()
        for robot, (body, first, last) in list(self.pending.items()):
            if self.acknowledged(robot, status):
                del self.pending[robot]
            elif now - first > REPAIR_ACK_S:
                return f"{robot}: no answer to its repaired plan (revision {body['revision']}) in {REPAIR_ACK_S:g} s"
            elif now - last >= REPAIR_RESEND_S:
                self.coordinator.bus.send("plan", body)
                self.pending[robot] = (body, first, now)
        return ""


def _version() -> str:
    import pushr

    return pushr.__version__


class FakeLab:
    """The whole lab on this machine (module docstring); a context manager that stops everything on exit."""

    def __init__(
        self,
        scenario: Scenario,
        secret: bytes,
        bus: CoordinatorBus,
        seed: int = 0,
        nudge: tuple[str, float, float] | None = None,
        replay: Replay | None = None,
    ) -> None:
        """``nudge``: ``(block id, after_s, distance_m)``, a disturbance of the simulated world: once that block has
        been on a bumper for ``after_s`` s, it is moved ``distance_m`` sideways (to the pushing car's left; negative:
        its right) and off the bumper (:meth:`advance_to`), once per fake lab.  ``replay``: a recorded session's
        motion capture instead of the simulated world (``pushr lab run --replay``): the nodes see its poses (each
        read every body's newest, :meth:`Replay.source` ``fresh``), their VESCs' commands move nothing, and the
        plant is not stepped."""
        from pushr.sim.blocks import BlockPhysics, initial_block_poses
        from pushr.sim.plant import KinematicPlant
        from pushr.trial.run import SIM_DEFAULT_MU

        self.scenario = scenario
        blocks0 = initial_block_poses(
            [b.start for b in scenario.blocks], [b.task.push_heading for b in scenario.blocks]
        )
        self.plant = KinematicPlant(
            scenario.robot_starts(),
            dt=1.0 / RATE_HZ,
            seed=seed,
            blocks=blocks0,
            block_size=np.array([b.size for b in scenario.blocks], dtype=float),
            block_physics=BlockPhysics(mu=SIM_DEFAULT_MU["kinematic"]),
        )
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.world_steps = 0  # periods the plant has been stepped
        if nudge is not None and nudge[0] not in scenario.block_ids:
            known = ", ".join(scenario.block_ids)
            raise FieldError("nudge", f"no block {nudge[0]!r} in {scenario.name} (it has {known})")
        self.nudge = nudge
        self._pushed_since: float | None = None  # world time (s) the nudged block's current contact began
        self.nudged_at: float | None = None  # world time (s) of the nudge, once done
        self.replay = replay
        self._dir = tempfile.TemporaryDirectory(prefix="pushr-fake-lab-")
        self.vescs = {r: FakeVesc(link_path=os.path.join(self._dir.name, f"vesc-{r}")) for r in scenario.robot_ids}
        self.nodes: list[RobotNode] = []
        for r in scenario.robot_ids:
            driver = VescDriver(VescLink(self.vescs[r].port, reconnect_s=0.1))
            loop = OnboardLoop(r, driver, self.mocap(), PoseTracker(list(scenario.robot_ids)))
            self.nodes.append(RobotNode(loop, RobotBus(secret, r, *bus.endpoints)))
        self.final_commands: dict[str, tuple[float, float]] = {}  # each VESC's last command, after the exit
        self._threads = (
            [] if replay is not None else [threading.Thread(target=self._world, name="fake-world", daemon=True)]
        )
        self._threads += [
            threading.Thread(target=n.run, args=(self._stop,), name=f"node-{n.loop.robot}", daemon=True)
            for n in self.nodes
        ]

    def poses(self) -> dict[str, tuple[float, float, float]]:
        """True poses of the robots and blocks by id (what the simulated motion capture sees)."""
        with self._lock:
            robots, blocks = self.plant.true_poses.copy(), self.plant.block_poses.copy()
        out = {r: (float(p[0]), float(p[1]), float(p[2])) for r, p in zip(self.scenario.robot_ids, robots, strict=True)}
        out.update(
            {b: (float(p[0]), float(p[1]), float(p[2])) for b, p in zip(self.scenario.block_ids, blocks, strict=True)}
        )
        return out

    def mocap(self) -> MocapSource:
        """A motion-capture source of this lab's world (the replay's, with ``replay``), one per consumer."""
        return SimulatedSource(self.poses) if self.replay is None else self.replay.source(fresh=True)

    def _world(self) -> None:
        started = time.monotonic()
        while not self._stop.is_set():
            self.advance_to(time.monotonic() - started)
            delay = started + self.world_steps / RATE_HZ - time.monotonic()
            if delay > 0:
                time.sleep(delay)

    def advance_to(self, elapsed: float) -> int:
        """Step the plant with the VESCs' commands until its time is ``elapsed`` (s since the world started),
        one period at a time; the number of periods stepped.  The world keeps the clock's time whatever the
        thread's lateness: a late tick makes up the periods it missed (with the commands of now, as the real
        cars would keep driving on theirs) instead of losing them, which would leave the plant behind the clock
        the robots' plans run on."""
        due = int(math.floor(elapsed * RATE_HZ + 1e-9)) + 1 - self.world_steps
        for _ in range(max(due, 0)):
            commands = np.array([self.vescs[r].command for r in self.scenario.robot_ids])
            with self._lock:
                self.plant.apply(commands)
                self.world_steps += 1
                if self.nudge is not None and self.nudged_at is None:
                    self._maybe_nudge(self.world_steps / RATE_HZ)
        return max(due, 0)

    def _maybe_nudge(self, now: float) -> None:
        """The nudge (:meth:`__init__`) when it is due at world time ``now`` (s): the block moved sideways in the
        pushing car's frame and off its bumper (:meth:`pushr.sim.plant.KinematicPlant.move_block`: a ``lost``
        event); the bumper may pick it up again from the next period on."""
        from pushr.sim.blocks import FREE

        assert self.nudge is not None
        block, after_s, distance = self.nudge
        j = self.scenario.block_ids.index(block)
        i = int(self.plant.block_contact[j])
        if i == FREE:
            self._pushed_since = None
            return
        if self._pushed_since is None:
            self._pushed_since = now
        if now - self._pushed_since < after_s:
            return
        yaw = float(self.plant.true_poses[i, 2])
        pose = self.plant.block_poses[j]
        pose[:2] += distance * np.array([-math.sin(yaw), math.cos(yaw)])
        self.plant.move_block(j, pose, f"nudged {distance:g} m sideways")
        self.nudged_at = now

    def __enter__(self) -> FakeLab:
        for thread in self._threads:
            thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        for thread in self._threads:
            if thread.ident is not None:  # (started: a lab used without entering it has none running)
                thread.join(2.0)
        time.sleep(0.05)  # the fake VESCs decode the nodes' last frames
        self.final_commands = {r: vesc.command for r, vesc in self.vescs.items()}
        for node in self.nodes:
            node.bus.close()
            node.loop.motor.link.close()  # type: ignore[attr-defined]
        for vesc in self.vescs.values():
            vesc.unplug()
        with contextlib.suppress(OSError):
            self._dir.cleanup()
