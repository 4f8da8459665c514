"""One trial = (scenario, system, plant, seed): perturb the starts, assign, plan, execute, measure.

1. The robots' start positions are perturbed uniformly in a disc of radius ``start_noise`` (0.05 m, the paper's)
   by the seed; headings are kept.
2. Task assignment (the system's: manual median or ECBS-TA) and, for the planning systems, CL-CBS from the
   perturbed starts.  A planning failure (or an assignment that cannot be found) ends the trial as
   ``planning_failed``.
3. One controller per robot (the system's), a plant (``kinematic``: exact cars and quasistatic blocks;
   ``pybullet``: the same cars driving into physically simulated cubes), blocks at their starts turned to their
   push headings, the controllers warmed up (their compile/load before t = 0, ``warmup_ms``; counted in
   ``wall_s``, never in the solve times), and :func:`pushr.sim.executor.execute` at 50 Hz from the plan's
   publication at t = 0 until
   a collision or arena failure, until every robot is finished (a tracker 2 s after its plan ends, NH-TTC when
   it has no goal left) and no block is on a bumper (or one is, but nothing has moved for 1 s: a car parked
   against its delivered block), or until the time limit (default 2x the makespan + 20 s;
   without a plan, 2x an estimate from the straight-line distances + 20 s; :mod:`pushr.planning.timing`).
4. Metrics: :func:`pushr.metrics.evaluate.evaluate`, as in the lab (definitions: :mod:`pushr.metrics.trial`).

The systems without a global plan (``lc``, ``ta-lc``) give NH-TTC a *goal plan*: per robot its start and, per
assigned block, the contact pose, the delivery pose and a backoff pose 0.3 m behind it, tagged with the phases
NH-TTC reads its goals from (no path, no timing).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.assignment.solve import AssignmentError, AssignmentTimeout
from pushr.control.block_path import BlockPathTracking
from pushr.control.factory import controller_spec, make_controller
from pushr.control.guard import CollisionGuard
from pushr.control.supervisor import RecoverySettings, Repair, Supervisor
from pushr.metrics.evaluate import EndState, TrialEvaluation, evaluate, never_ran
from pushr.models.car import CarParams
from pushr.models.pose import Pose
from pushr.models.scenario import Scenario
from pushr.planning.clcbs import PlanningFailed
from pushr.planning.model import PlannerConfig, build_legs
from pushr.planning.plan import Plan, RobotPlan
from pushr.planning.timing import FINISH_SETTLE_S, time_limit
from pushr.sim.blocks import BlockPhysics, initial_block_poses
from pushr.sim.collisions import CollisionChecker
from pushr.sim.executor import TrialLog, execute
from pushr.sim.faults import Fault, FaultyPlant, check_faults, delay_steps, fault_records, with_friction
from pushr.sim.plant import KinematicPlant, Plant, PlantNoise
from pushr.trial.systems import System
from pushr.util.errors import FieldError

SIMS = ("kinematic", "pybullet")
# The simulators' default bumper-block friction.  Kinematic: 0.25, for which the ellipsoid model gives the paper's
# 1.6 m pushing radius (1.64 m; the paper's 0.17 rad turns are 1.69 m).  pybullet: the block also needs its
# centripetal force from the bumper, R_min ~ (D + v^2/(mu_floor g))/mu (docs/pushing.md, "Checked in a physics
# engine"): 1.86 m at 0.25 and 0.4 m/s, so the paper's turns slide the block 6-10 cm along the bumper per push
# (measured); at 0.3 it is 1.55 m, inside the paper's turns.
SIM_DEFAULT_MU = {"kinematic": 0.25, "pybullet": 0.3}
STALL_S = 10.0  # s with nothing moving (and no tracker with plan left) after which a run ends as a timeout
PARKED_S = 1.0  # s with nothing moving, every robot finished, after which a block left on a bumper ends the run
BACKOFF_M = 0.3  # m: the goal plan's backoff after a delivery


@dataclass(frozen=True)
class TrialConfig:
    """How a trial runs (everything but the scenario and the system)."""

    sim: str = "kinematic"
    seed: int = 0
    start_noise: float = 0.05  # m: radius of the uniform disc the starts are perturbed in
    time_limit: float | None = None  # s; default 2x the makespan + 20 s
    block_physics: BlockPhysics | None = None  # default: BlockPhysics(mu=SIM_DEFAULT_MU[sim])
    plant_noise: PlantNoise | None = None  # default PlantNoise()
    delay_steps: int = 1
    rate_hz: float = 50.0
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    planning_time_limit: float = 60.0
    weights: Mapping[str, float] | None = None  # the sampling MPC's cost weights (default the paper's)
    controller_options: Mapping[str, Any] | None = None  # the controller's options (its spec's params fields)
    gui: bool = False  # pybullet only
    video: str | None = None  # pybullet only: an .mp4 to record
    faults: tuple[Fault, ...] = ()  # injected into the plant (pushr.sim.faults; make_plant); none: the nominal plant
    recovery: bool = True  # the supervisor repairs the plan when pushing goes wrong (systems that plan)
    recovery_settings: RecoverySettings | None = None  # its thresholds (default RecoverySettings())


@dataclass(frozen=True, kw_only=True)
class TrialResult(TrialEvaluation):
    """Everything a trial produced: its evaluation (the fields of :class:`TrialEvaluation`: success, failure
    reason and detail, makespan, minimum distance, block and tracking errors) and what it ran on and made;
    :meth:`summary` is the ``pushr run --json`` record."""

    scenario: str
    system: str
    sim: str
    seed: int
    planning_s: float
    wall_s: float
    perturbed: Scenario
    assignment: dict[str, list[str]]
    plan: Plan | None = None  # the global plan (None: a system without one); its file: plan.to_dict()
    robot_plans: list[RobotPlan] = field(default_factory=list)
    log: TrialLog | None = None
    block_events: list[Any] = field(default_factory=list)
    warmup_ms: dict[str, float] = field(default_factory=dict)  # each robot's controller warm-up, before t = 0
    # each robot's controller statuses: {robot: {status: control periods}} (pushr.control.base.Diagnostics)
    controller_statuses: dict[str, dict[str, int]] = field(default_factory=dict)
    fallbacks: dict[str, int] = field(default_factory=dict)  # per robot: control calls that fell back
    repairs: list[Repair] = field(default_factory=list)  # the supervisor's repairs, in time order
    plan_history: list[tuple[float, str, RobotPlan]] = field(default_factory=list)  # (start s, robot, plan) each
    faults_injected: list[dict[str, Any]] = field(default_factory=list)  # pushr.sim.faults.fault_records(plant)

    @property
    def evaluation(self) -> TrialEvaluation:
        """The outcome and metrics alone (what :func:`pushr.metrics.evaluate.evaluate` gave)."""
        return TrialEvaluation(**{f.name: getattr(self, f.name) for f in fields(TrialEvaluation)})

    def summary(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "system": self.system,
            "sim": self.sim,
            "seed": self.seed,
            **self.evaluation.as_dict(),
            "assignment": self.assignment,
            "planning_s": self.planning_s,
            "wall_s": self.wall_s,
            "warmup_ms": self.warmup_ms,
            "controller_statuses": self.controller_statuses,
            "fallbacks": self.fallbacks,
            "repairs": [r.as_dict() for r in self.repairs],
            "faults": self.faults_injected,
        }


def perturb_starts(scenario: Scenario, radius: float, seed: int) -> Scenario:
    """The scenario with every robot's start moved uniformly within a disc of ``radius`` m (seeded)."""
    if radius <= 0.0:
        return scenario
    rng = np.random.default_rng([seed, 7919])  # a stream of its own: the plant's noise uses the plain seed
    n = len(scenario.robots)
    r = radius * np.sqrt(rng.uniform(0.0, 1.0, n))
    phi = rng.uniform(-math.pi, math.pi, n)
    starts = scenario.robot_starts().copy()
    starts[:, 0] += r * np.cos(phi)
    starts[:, 1] += r * np.sin(phi)
    return scenario.with_robot_starts(starts)


def goal_plans(scenario: Scenario, assignment: dict[str, list[str]], config: PlannerConfig) -> list[RobotPlan]:
    """The goal plans of the systems without a global plan (see the module docstring)."""
    car = config.car
    limits = config.phase_limits()
    plans = []
    for robot in scenario.robots:
        poses: list[tuple[float, float, float]] = [robot.start.as_tuple()]
        phases: list[str] = ["approach"]
        blocks: list[str | None] = [None]
        for leg in build_legs(scenario, assignment.get(robot.id, []), config):
            block = scenario.blocks[leg.block].id
            if leg.kind == "approach":
                poses.append(leg.connector[-1] if leg.connector else leg.goal)  # the contact pose
                phases.append("push")
                blocks.append(block)
            else:
                poses.append(leg.goal)  # delivery
                phases.append("backoff")
                blocks.append(block)
                poses.append(Pose(*leg.goal).forward(-BACKOFF_M).as_tuple())
                phases.append("approach")
                blocks.append(None)
        phases[-1] = "wait"
        k = len(poses)
        plans.append(
            RobotPlan(
                robot.id,
                np.arange(k, dtype=float) * config.dt,
                np.array(poses, dtype=float),
                tuple(phases),
                tuple(blocks),
                limits,
                car,
                car.axle_to_block(scenario.blocks[0].size if scenario.blocks else 0.1),
                {b.id: car.axle_to_block(b.size) for b in scenario.blocks},
            )
        )
    return plans


def _estimated_makespan(plans: list[RobotPlan], car: CarParams) -> float:
    """Without a plan: the longest robot's straight-line tour at v_max, x1.5 for turns and manoeuvres."""
    longest = max((float(np.hypot(*np.diff(p.poses[:, :2], axis=0).T).sum()) for p in plans), default=0.0)
    return 1.5 * longest / car.v_max


def make_plant(
    sim: str,
    scenario: Scenario,
    config: TrialConfig,
    car: CarParams,
    blocks: NDArray[np.float64],
    makespan: float | None = None,
) -> Plant:
    """The plant ``sim`` with the scenario's robots at their (perturbed) starts and its blocks, each at its size.

    With ``config.faults`` (:mod:`pushr.sim.faults`): ``friction`` and ``delay`` set the plant's block friction
    and actuation delay, and the plant is wrapped in a :class:`~pushr.sim.faults.FaultyPlant` for the others;
    ``makespan`` (s, the plan's) scales the default times of ``stop`` and ``dropout``.  Without faults the plant
    is the nominal one, unwrapped."""
    physics = config.block_physics or BlockPhysics(mu=SIM_DEFAULT_MU[sim])
    common: dict[str, Any] = {
        "car": car,
        "dt": 1.0 / config.rate_hz,
        "delay_steps": delay_steps(config.delay_steps, config.faults),
        "noise": config.plant_noise,
        "seed": config.seed,
        "blocks": blocks,
        "block_size": np.array([b.size for b in scenario.blocks], dtype=float),
        "block_physics": with_friction(physics, config.faults),
    }
    if config.faults:  # bad ids before a (pybullet) plant is built
        check_faults(config.faults, scenario.robot_ids, scenario.block_ids)
    plant: Plant
    if sim == "kinematic":
        plant = KinematicPlant(scenario.robot_starts(), **common)
    elif sim == "pybullet":
        from pushr.sim.pybullet_plant import PybulletPlant

        arena = scenario.workspace.arena.as_array()
        plant = PybulletPlant(scenario.robot_starts(), **common, gui=config.gui, video=config.video, view=arena)
    else:
        raise FieldError("sim", f"unknown simulator {sim!r}; choose from {', '.join(SIMS)}")
    if not config.faults:
        return plant
    try:
        return FaultyPlant(plant, config.faults, scenario.robot_ids, scenario.block_ids, config.seed, makespan)
    except BaseException:
        plant.close()
        raise


class _Monitor:
    """Ends the run on a collision or arena failure, or when the work is done (see the module docstring).

    ``finish_times``: when each robot's plan is over (s), or a function giving them now (a supervisor's, whose
    repairs move them)."""

    def __init__(
        self,
        checker: CollisionChecker,
        finish_times: Sequence[float] | Callable[[], Sequence[float]],
        controllers: list[Any],
    ) -> None:
        self.checker = checker
        self.finish_times = finish_times if callable(finish_times) else (lambda fixed=list(finish_times): fixed)
        self.controllers = controllers
        self.failure: Any = None
        self._still: tuple[float, NDArray[np.float64], NDArray[np.float64]] | None = None  # since when, where
        self._parked: tuple[float, NDArray[np.float64], NDArray[np.float64]] | None = None  # the same, finished

    def __call__(self, t: float, plant: Plant) -> str | None:
        poses, blocks, contact = plant.true_poses, plant.block_poses, plant.block_contact
        failure = self.checker.check(t, poses, blocks, contact)
        if failure is not None:
            self.failure = failure
            return failure.kind
        self.finish = np.array(self.finish_times())
        finished = all(
            t >= f or c.diagnostics.status == "done" for f, c in zip(self.finish, self.controllers, strict=True)
        )
        if (contact >= 0).any():
            # A block on a bumper may still be moving -- unless every robot is finished and nothing has moved for
            # PARKED_S: a car that stopped flush against its delivered block (a formal MPC stops exactly there)
            # keeps touching it, and running on to the time limit would change nothing but the cost.
            self._still = None
            if not finished:
                self._parked = None
                return None
            return "finished" if self._parked_for(t, poses, blocks) else None
        self._parked = None
        if finished:
            return "finished"
        return "stalled" if self._stalled(t, poses, blocks) else None

    def _parked_for(self, t: float, poses: NDArray[np.float64], blocks: NDArray[np.float64]) -> bool:
        """Nothing has moved (robots 1 cm, blocks 5 mm) for PARKED_S, counted while every robot is finished."""
        if self._parked is None or _moved(self._parked[1], self._parked[2], poses, blocks):
            self._parked = (t, poses, blocks)
            return False
        return t - self._parked[0] >= PARKED_S

    def _stalled(self, t: float, poses: NDArray[np.float64], blocks: NDArray[np.float64]) -> bool:
        """Nothing has moved (robots 1 cm, blocks 5 mm) for STALL_S while no tracker has plan left: the state
        will not change any more (goal-seeking robots stuck in a deadlock), so waiting for the limit is moot."""
        if np.isfinite(self.finish).any() and t < float(self.finish[np.isfinite(self.finish)].max()):
            return False
        if self._still is None:
            self._still = (t, poses, blocks)
            return False
        since, p0, b0 = self._still
        if _moved(p0, b0, poses, blocks):
            self._still = (t, poses, blocks)
            return False
        return t - since >= STALL_S


def _moved(
    poses0: NDArray[np.float64], blocks0: NDArray[np.float64], poses: NDArray[np.float64], blocks: NDArray[np.float64]
) -> bool:
    """Whether a robot has moved more than 1 cm, or a block more than 5 mm, from ``poses0``, ``blocks0``."""
    moved = bool(np.hypot(*(poses[:, :2] - poses0[:, :2]).T).max(initial=0.0) > 0.01)
    return moved or (len(blocks) > 0 and bool(np.hypot(*(blocks[:, :2] - blocks0[:, :2]).T).max(initial=0.0) > 0.005))


@dataclass
class PreparedTrial:
    """A trial's first half: the perturbed scenario, the assignment and the robots' plans (or why there are none).

    It depends only on the scenario, the seed, the system's assignment method and whether it plans, and the
    trial config's planner settings: systems that agree on those (``gp`` and ``gp-ca``) can share it exactly
    (:func:`plan_key`)."""

    perturbed: Scenario
    assignment: dict[str, list[str]]
    plan: Plan | None  # the global plan (None: a system without one, or a failed plan)
    plans: list[RobotPlan]
    planning_s: float
    failure: str | None = None


def plan_key(system: System) -> tuple[str, bool]:
    """What of a system a :class:`PreparedTrial` depends on."""
    return (system.assignment, system.plans)


def prepare_trial(scenario: Scenario, system: System, config: TrialConfig) -> PreparedTrial:
    """Perturb the starts, assign and plan (never raises for a failed plan: ``failure`` says why)."""
    car = config.planner.car
    perturbed = perturb_starts(scenario, config.start_noise, config.seed)
    plan_started = time.perf_counter()
    assignment: dict[str, list[str]] = {}
    try:
        from pushr.planning.pipeline import assignment_for

        assignment, _ = assignment_for(perturbed, system.assignment, car, config.planner.steer_push)
        if system.plans:
            from pushr.planning.pipeline import plan_with_clearance
            from pushr.planning.plan_file import plan_from_result

            result = plan_with_clearance(perturbed, assignment, config.planner, "joint", config.planning_time_limit)
            built = plan_from_result(result)  # no JSON in between: the file's values, as a reader would get
            plan: Plan | None = built
            plans = built.robot_plans()
        else:
            plan = None
            plans = goal_plans(perturbed, assignment, config.planner)
    except (PlanningFailed, AssignmentError, AssignmentTimeout) as exc:
        return PreparedTrial(perturbed, assignment, None, [], time.perf_counter() - plan_started, str(exc))
    return PreparedTrial(perturbed, assignment, plan, plans, time.perf_counter() - plan_started)


def run_trial(
    scenario: Scenario, system: System, config: TrialConfig | None = None, prepared: PreparedTrial | None = None
) -> TrialResult:
    """Run one trial; never raises for a failed plan (``planning_failed``), only for bad input.

    ``prepared``: this trial's :func:`prepare_trial` result, made for a system with the same :func:`plan_key`
    (then its ``planning_s`` is reported, and counted in the wall time as if the trial had planned itself)."""
    config = config or TrialConfig()
    if config.sim not in SIMS:
        raise FieldError("sim", f"unknown simulator {config.sim!r}; choose from {', '.join(SIMS)}")
    # with a shared plan, the wall time is what the trial would have taken alone: its planning counts
    started = time.perf_counter() - (prepared.planning_s if prepared is not None else 0.0)
    car = config.planner.car
    base: dict[str, Any] = {"scenario": scenario.name, "system": system.name, "sim": config.sim, "seed": config.seed}
    if prepared is None:
        prepared = prepare_trial(scenario, system, config)
    perturbed, assignment, plan, plans = prepared.perturbed, prepared.assignment, prepared.plan, prepared.plans
    planning_s = prepared.planning_s
    if prepared.failure is not None:
        return TrialResult(
            **base,
            **never_ran(scenario.blocks, "planning_failed", prepared.failure).as_dict(),
            planning_s=planning_s,
            wall_s=time.perf_counter() - started,
            perturbed=perturbed,
            assignment=assignment,
        )

    tracks_time = controller_spec(system.controller).tracks_time
    recovering = config.recovery and system.plans and tracks_time

    arena = scenario.workspace.arena.as_list()
    obstacles = scenario.workspace.placed_obstacles().reshape(-1, 6)  # a disc as its bounding square

    options = dict(system.controller_options) | dict(config.controller_options or {})

    def make(plan: RobotPlan) -> Any:
        controller = make_controller(system.controller, plan, config.weights, options or None)
        if not recovering:
            return controller
        # closed on the blocks: the car tracks its block's path (a block that slid along the bumper is steered
        # back onto it); repairs re-time the robots: the guard keeps a car from driving into a re-timed one and
        # off the arena's edge, which a plan may touch
        return CollisionGuard(BlockPathTracking(controller, plan), plan, arena=arena, obstacles=obstacles)

    controllers = [make(p) for p in plans]
    finish = [p.duration + FINISH_SETTLE_S if tracks_time else math.inf for p in plans]
    makespan_plan = max(p.duration for p in plans) if system.plans else _estimated_makespan(plans, car)
    limit = config.time_limit if config.time_limit is not None else time_limit(makespan_plan)
    blocks0 = initial_block_poses([b.start for b in perturbed.blocks], [b.task.push_heading for b in perturbed.blocks])
    checker = CollisionChecker.for_scenario(perturbed, car)
    supervisor = None
    if recovering:
        supervisor = Supervisor(perturbed, plans, config.planner, make, limit, config.recovery_settings)
    monitor = _Monitor(checker, supervisor.finish_times if supervisor is not None else finish, controllers)
    plant = make_plant(config.sim, perturbed, config, car, blocks0, makespan=makespan_plan)
    try:
        log = execute(
            perturbed.robot_ids,
            controllers,
            plant,
            limit,
            monitor=monitor,
            supervisor=supervisor,
            block_ids=perturbed.block_ids,
        )
        events = plant.block_events
    finally:
        plant.close()
    injected = fault_records(plant)  # after close(): the faults that never fired are recorded too

    end_detail = monitor.failure.detail if monitor.failure is not None else log.end_detail
    if log.end_reason == "stalled":
        end_detail = f"nothing moved for {STALL_S:g} s (a deadlock) before the time limit"
    evaluation = evaluate(
        log.times,
        log.poses,
        log.block_poses,
        perturbed.blocks,
        plans=plans,
        timed_plans=system.plans,
        end_reason=log.end_reason,
        end_detail=end_detail,
        lost=[e for e in events if e.kind == "lost"],
        end=EndState(log.end_time, log.final_poses, log.final_block_poses),
    )
    return TrialResult(
        **base,
        **evaluation.as_dict(),
        planning_s=planning_s,
        wall_s=time.perf_counter() - started,
        perturbed=perturbed,
        assignment=assignment,
        plan=plan,
        robot_plans=plans,
        log=log,
        block_events=events,
        warmup_ms={r: float(ms) for r, ms in zip(perturbed.robot_ids, log.warmup_ms, strict=True)},
        controller_statuses={r: dict(c) for r, c in zip(perturbed.robot_ids, log.statuses, strict=True)},
        fallbacks={r: int(c) for r, c in zip(perturbed.robot_ids, log.fallbacks, strict=True)},
        repairs=list(supervisor.repairs) if supervisor is not None else [],
        plan_history=supervisor.plan_history() if supervisor is not None else [],
        faults_injected=injected,
    )
