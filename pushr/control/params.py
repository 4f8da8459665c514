"""Every controller's settings as dataclasses: what ``--option KEY=VALUE`` and ``controller_options`` can set.

Light on purpose (no solver imports): :mod:`pushr.control.factory` reads these to check options before a
controller (and its CasADi, OSQP or numba code) is built.  A field's type says what a value must be (``bool``,
``float``, ``int``, a ``Literal`` of names); :func:`option` adds a range and a unit; a field whose type is a
dataclass (``weights``) nests: its fields are the options ``weights.NAME``.  The controllers' own modules
re-export their dataclasses (``pushr.control.nmpc.NMPCWeights``, ...).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

# A bound that is a CarParams attribute (e.g. "steer_max") is taken from the plan's car.
Bound = float | str | None


def option(default: Any, *, gt: Bound = None, ge: Bound = None, le: Bound = None, unit: str = "") -> Any:
    """A dataclass field with a range (``gt`` / ``ge`` below, ``le`` above) and a unit, checked by the factory."""
    return field(default=default, metadata={"gt": gt, "ge": ge, "le": le, "unit": unit})


def weight(default: float) -> Any:
    """A cost weight: >= 0."""
    return option(default, ge=0.0)


@dataclass(frozen=True)
class TrackingWeights:
    """The cost terms the formal MPCs share, each summed over the horizon steps (their units as the subclasses
    say): ``position``, ``heading``, ``terminal``, ``speed``, ``steer``, ``rate_v``, ``rate_steer``,
    ``slack_linear`` and ``slack_quadratic``.  The defaults are the NMPC's."""

    position: float = weight(20.0)
    heading: float = weight(1.0)
    terminal: float = weight(5.0)
    speed: float = weight(2.0)
    steer: float = weight(0.05)
    rate_v: float = weight(1.0)
    rate_steer: float = weight(1.0)
    slack_linear: float = weight(1000.0)
    slack_quadratic: float = weight(10000.0)


@dataclass(frozen=True)
class NMPCWeights(TrackingWeights):
    """Cost weights of :class:`~pushr.control.nmpc.NonlinearMPC`; every term is summed over the horizon steps.

    - ``position`` (1/m^2): squared distance of the predicted rear axle to the reference position at ``t + k dt``;
    - ``heading`` (1/rad^2): ``2 (1 - cos(yaw - yaw_ref))`` (~ squared heading error);
    - ``terminal``: multiplier of the position and heading terms at the last step (k = N);
    - ``speed`` (s^2/m^2): squared deviation of ``v`` from the plan's signed speed ``ds/dt``;
    - ``steer`` (1/rad^2): input magnitude, the squared steering deviation from the plan's feed-forward steering;
    - ``rate_v`` (s^2/m^2) and ``rate_steer`` (1/rad^2): squared change of each input from one step to the next
      (k = 0: from the previously returned command);
    - ``slack_linear`` (1/m^2) and ``slack_quadratic`` (1/m^4): penalties of the collision slacks (m^2); the
      linear term makes the penalty exact (no violation while avoiding is feasible and cheaper than this
      price), the quadratic term keeps the problem strictly convex in the slacks.
    """


@dataclass(frozen=True)
class LTVWeights(TrackingWeights):
    """Cost weights of the LTV MPCs (:mod:`pushr.control.ltv_mpc`); every term is summed over the horizon steps.

    - ``position`` (1/m^2): squared distance of the predicted rear axle to the reference position at ``t + k dt``;
    - ``heading`` (1/rad^2): squared (unwrapped) heading error;
    - ``terminal``: multiplier of the position and heading terms at the last step (k = N);
    - ``speed`` (s^2/m^2): squared deviation of ``v`` from the plan's signed speed ``ds/dt``;
    - ``steer`` (1/rad^2): squared steering deviation from the plan's feed-forward steering;
    - ``rate_v`` (s^2/m^2) and ``rate_steer`` (1/rad^2): squared change of each input from one step to the next
      (k = 0: from the previously returned command);
    - ``slack_linear`` (1/m) and ``slack_quadratic`` (1/m^2): penalties of the collision slacks (m); the linear
      term makes the penalty exact (no violation while avoiding is feasible and cheaper than this price), the
      quadratic term keeps the QP strictly convex in the slacks (their slacks are distances, not squares: hence
      ten times smaller than the NMPC's).
    """

    slack_linear: float = weight(100.0)
    slack_quadratic: float = weight(1000.0)


@dataclass(frozen=True)
class NHTTCParams:
    """Tuning of :class:`~pushr.control.nhttc.NHTTCController`; defaults follow upstream ``locl_sys.yaml``.

    Upstream settings:

    - ``speed`` = 0.4 m/s (``speed_lim``): the speed limit (also capped by the car's ``v_max``).
    - ``max_ttc`` = 1.5 s (``max_ttc``; the NH-TTC MuSHR runs used 1.5 to 6 s): obstacles whose time
      to collision exceeds it cost nothing; also the length of the collision prediction.
    - ``safety_radius`` = 0.1 m (``safety_radius``): margin added to the sum of two cars' disc radii.
    - ``delivery_tolerance`` = 0.1 m (``delivery_tolerance``): a delivery farther than this from the
      goal is recorded in ``misses`` (the push itself goes on to ``delivery_precision``).
    - ``time_budget_ms`` = inf: the anytime budget of one call (upstream ``solver_time`` = 30 ms of
      C++ at 40 Hz).  By default only ``max_iterations`` ends a descent, so a trial is reproducible
      from its seed whatever the machine's load (about 1 ms per call with 3 neighbours, see
      BENCHMARKS.md); a finite budget (e.g. 1.5 ms) makes the call anytime: the fixed candidates are
      always evaluated and the budget is checked between iterations.
    - Not taken over: ``carrot_goal_ratio`` (the carrot goal is replaced by an exact cost-to-go, see
      :class:`~pushr.control.nhttc.NHTTCController`), ``allow_reverse`` (reversing follows ``plan.limits`` per phase).

    Geometry: ``discs_per_car`` 2 discs along each car's footprint (:func:`pushr.control.nhttc.footprint_discs`; MuSHR:
    radius 0.167 m at 0.03 and 0.25 m ahead of the rear axle, 0.184 m with the block on the bumper).
    Upstream used one 0.2 m disc per car (0.4 m while pushing); a single disc covering the footprint
    (``discs_per_car=1``: 0.253 m) overstates the car's width by 13 cm, two discs by 4 cm.

    Goal handling:

    - ``position_tolerance`` 0.05 m and ``heading_tolerance`` 0.1 rad: when a pre-contact or contact
      pose counts as reached (the heading only for the pre-contact pose); ``backoff_tolerance`` 0.1 m
      for the end of a backoff; ``delivery_precision`` 0.03 m: the push goes on until the block point
      is this close to its goal point (or the point falls behind it).
    - ``goal_horizon`` 0.3 s: the goal cost is the cost-to-go from where ``u`` puts the robot after
      this long.  Short, because a constant control can only follow the first segment of the
      shortest path; near a goal the robot slows down as ``v = remaining path / goal_horizon``.

    Cost weights (all terms in seconds):

    - ``ttc_weight`` k = 0.3 s^2 and ``tau_floor`` 0.05 s: ``tau`` is floored there, so an imminent
      collision costs a large but finite ``k / tau_floor`` = 6 s; ``ttc_dt`` 0.1 s: spacing of the
      sampled collision times over ``[0, max_ttc]``.
    - ``heading_weight`` 0.1 s/rad of heading error after the goal horizon, ramped in linearly within
      ``heading_radius`` 0.3 m of a pre-contact or contact pose.
    - ``effort_weight`` 0.005 s per (steer / steer_max)^2 and ``smoothness_weight`` 0.01 s per squared
      normalized change (speed / v_max, steer / steer_max) from the previous command.
    - ``speed_weight`` 0.05 s per unit of ``1 - |v| / v_max``: a small price on standing still (the
      preferred-speed term of TTC crowd models).  Without it two robots that have swerved around each
      other can settle into a stand-off where every move that shortens the path to the goal predicts
      a collision and standing still costs nothing.  It causes no overshoot at a goal (the goal cost
      rises faster past the goal than this term falls).

    Optimizer: ``max_iterations`` 8, ``initial_step`` 0.3 and ``min_step`` 1e-3 (normalized control
    units), ``fd_step`` 0.01; ``grid_steers`` 7 steering values in the fixed candidate grid (each at
    full and half speed, forward and, where allowed, reverse).

    Blocks: with ``avoid_blocks`` the robot's own blocks are static obstacles (a disc covering the
    cube, plus ``block_clearance`` 0.05 m), at their start (from the plan's contact pose) until
    delivered and where the robot left them afterwards.  The block being handled is not avoided once
    the robot is within ``block_release`` 0.6 m of its pre-contact pose (from there it lies straight
    ahead, and the push needs it on the bumper), nor during the contact run-in and the push.
    """

    speed: float = 0.4
    max_ttc: float = 1.5
    safety_radius: float = 0.1
    delivery_tolerance: float = 0.1
    delivery_precision: float = 0.03
    time_budget_ms: float = math.inf
    position_tolerance: float = 0.05
    heading_tolerance: float = 0.1
    goal_horizon: float = 0.3
    ttc_weight: float = 0.3
    tau_floor: float = 0.05
    ttc_dt: float = 0.1
    heading_weight: float = 0.1
    heading_radius: float = 0.3
    effort_weight: float = 0.005
    smoothness_weight: float = 0.01
    speed_weight: float = 0.05
    max_iterations: int = 8
    initial_step: float = 0.3
    min_step: float = 1e-3
    fd_step: float = 0.01
    grid_steers: int = 7
    avoid_blocks: bool = True
    block_clearance: float = 0.05
    block_release: float = 0.6
    discs_per_car: int = 2
    backoff_tolerance: float = 0.1

    def __post_init__(self) -> None:
        positive = "speed max_ttc goal_horizon tau_floor ttc_dt position_tolerance heading_tolerance"
        positive += " delivery_tolerance delivery_precision backoff_tolerance heading_radius fd_step initial_step"
        for name in positive.split():
            if not getattr(self, name) > 0.0:
                raise ValueError(f"NHTTCParams.{name} must be > 0, got {getattr(self, name)!r}")
        nonnegative = "safety_radius time_budget_ms ttc_weight heading_weight effort_weight smoothness_weight"
        nonnegative += " speed_weight min_step block_clearance block_release"
        for name in nonnegative.split():
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"NHTTCParams.{name} must be >= 0, got {getattr(self, name)!r}")
        if self.grid_steers < 2 or self.max_iterations < 0 or self.discs_per_car < 1:
            raise ValueError("NHTTCParams: grid_steers >= 2, max_iterations >= 0, discs_per_car >= 1 are required")


@dataclass(frozen=True)
class SamplingOptions:
    """The sampling MPC's options (``sampling``, ``gp``; its cost weights come as ``weights``, a_cte ...):
    ``push_steer``: the pushing steering clip (rad; default the plan's push limit, the paper's 0.17 rad)."""

    push_steer: float | None = option(None, gt=0.0, le="steer_max", unit="rad")


NLPSolver = Literal["ipopt", "sqp", "sqp-rti"]  # the NLP solvers a formal NMPC offers (pushr.control.nmpc)
NLP_SOLVERS: tuple[NLPSolver, ...] = ("ipopt", "sqp", "sqp-rti")
# The formal NMPCs' default: the converged SQP commands what IPOPT does (docs/mpc.md, "NLP solvers") at a third
# of the time; IPOPT stays the reference.
DEFAULT_NLP_SOLVER: NLPSolver = "sqp"


@dataclass(frozen=True)
class NMPCOptions:
    """:class:`~pushr.control.nmpc.NonlinearMPC`'s options: ``collision`` (keep ``d_safe`` m between body
    centres from the neighbours), its cost ``weights`` and the NLP ``solver`` (``ipopt``, the reference; ``sqp``,
    warm-started SQP with an active-set QP, to convergence; ``sqp-rti``, one QP per call; docs/mpc.md)."""

    collision: bool = True
    d_safe: float = option(0.6, gt=0.0, unit="m")
    weights: NMPCWeights = field(default_factory=NMPCWeights)
    solver: NLPSolver = DEFAULT_NLP_SOLVER


@dataclass(frozen=True)
class PushingNMPCOptions(NMPCOptions):
    """:class:`~pushr.control.pushing_nmpc.PushingNMPC`'s options: the NMPC's and ``mu`` (the assumed
    bumper-block friction), ``offset`` (the block's lateral offset as observed, or assumed centred),
    ``block_weight`` (the block position cost, 1/m^2), ``pressure`` (a pressure distribution name or the moment
    arm c in m), ``stable_set`` (the push constraints: the quasistatic motion cone, or the speed-aware stable set,
    where the bumper also supplies the block's centripetal force at each step's speed) and ``floor_mu`` (the
    block-floor friction the speed-aware set assumes)."""

    mu: float = option(0.25, gt=0.0)
    offset: Literal["observed", "centred"] = "observed"
    block_weight: float = option(20.0, ge=0.0)
    pressure: str | float = "uniform-square"
    stable_set: Literal["quasistatic", "speed-aware"] = "quasistatic"
    floor_mu: float = option(0.3, gt=0.0)


@dataclass(frozen=True)
class LTVOptions:
    """The LTV MPCs' options (``ltv``, ``ltv-cvxpy``): ``collision``, ``d_safe`` (m) and the cost ``weights``."""

    collision: bool = True
    d_safe: float = option(0.6, gt=0.0, unit="m")
    weights: LTVWeights = field(default_factory=LTVWeights)
