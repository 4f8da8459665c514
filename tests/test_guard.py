"""The collision guard (pushr.control.guard): when it stops a car, by the footprints' closed-form gaps."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pushr.control.base import Command, Diagnostics, Observation
from pushr.control.guard import CollisionGuard, GuardSettings
from pushr.models.car import CarParams
from pushr.planning.model import PlannerConfig
from pushr.planning.plan import RobotPlan

CAR = CarParams()
SETTINGS = GuardSettings()
TRAVEL = CAR.v_max * SETTINGS.horizon_s  # m the car covers over the horizon at full speed


class _Constant:
    """A controller that always commands the same."""

    name = "constant"

    def __init__(self, command: Command) -> None:
        self.command = command
        self.diagnostics = Diagnostics(status="ok")

    def __call__(self, obs: Observation) -> Command:
        return self.command


def _plan(phase: str, at: float = 0.0) -> RobotPlan:
    """A straight plan along +x in one phase, at x = ``at`` at t = 0.5 s (the guard reads only its phases, car,
    block size, and where it puts the car)."""
    poses = np.array([[at - 0.2, 0.0, 0.0], [at + 0.8, 0.0, 0.0]])
    block = "b" if phase == "push" else None
    return RobotPlan(
        "r", np.array([0.0, 2.5]), poses, (phase, phase), (block, block), PlannerConfig().phase_limits(), CAR
    )


def _guarded(v: float, phase: str = "approach") -> CollisionGuard:
    return CollisionGuard(_Constant(Command(v, 0.0)), _plan(phase), SETTINGS)


def _obs(other_x: float, other_yaw: float = 0.0, other_vx: float = 0.0) -> Observation:
    return Observation(0.5, np.zeros(3), 0.0, np.array([[other_x, 0.0, other_yaw]]), np.array([[other_vx, 0.0]]))


# A car standing ahead facing away shows its rear (rear_overhang behind its axle); the guarded car's front
# reaches ``front + TRAVEL`` (+ the block while it pushes): it stops where that comes within the margin.
BARE_REACH = CAR.front + TRAVEL + SETTINGS.margin_m + CAR.rear_overhang


@pytest.mark.parametrize(
    ("phase", "reach"), [("approach", BARE_REACH), ("push", BARE_REACH + 0.1)], ids=["bare", "pushing"]
)
def test_a_car_stops_exactly_where_its_horizon_would_bring_it_within_the_margin(phase: str, reach: float) -> None:
    near, far = _guarded(CAR.v_max, phase), _guarded(CAR.v_max, phase)
    assert near(_obs(reach - 0.01)) == Command(0.0, 0.0)
    assert far(_obs(reach + 0.01)) == Command(CAR.v_max, 0.0)
    assert (near.stops, far.stops) == (1, 0)
    assert near.diagnostics.status == "guard" and far.diagnostics.status == "ok"


def test_a_car_coming_the_other_way_counts_at_its_predicted_pose() -> None:
    # Head-on, the other's front and its (unobserved) block face us; both cover TRAVEL over the horizon.
    reach = CAR.front + TRAVEL + SETTINGS.margin_m + CAR.front + 0.1 + TRAVEL
    assert _guarded(CAR.v_max)(_obs(reach - 0.01, np.pi, -CAR.v_max)).v == 0.0
    assert _guarded(CAR.v_max)(_obs(reach + 0.01, np.pi, -CAR.v_max)).v == CAR.v_max
    # the same car standing: only our own travel closes the gap
    assert _guarded(CAR.v_max)(_obs(reach - 0.01, np.pi, 0.0)).v == CAR.v_max


def test_a_car_driving_away_ahead_is_also_taken_as_standing_over_the_distance_to_stop_in() -> None:
    # It drives away as fast as we follow (the gap holds), but it may stop at once: within our stopping
    # distance of its rear (``standing_horizon_s`` at full speed), plus the margin, we stop.
    reach = CAR.front + CAR.v_max * SETTINGS.standing_horizon_s + SETTINGS.margin_m + CAR.rear_overhang
    assert _guarded(CAR.v_max)(_obs(reach - 0.005, 0.0, CAR.v_max)).v == 0.0
    assert _guarded(CAR.v_max)(_obs(reach + 0.005, 0.0, CAR.v_max)).v == CAR.v_max


def test_motion_that_opens_the_gap_is_never_stopped() -> None:
    close = _obs(CAR.front + CAR.rear_overhang)  # touching the car ahead
    assert _guarded(-CAR.v_max)(close).v == -CAR.v_max  # backing away
    assert _guarded(CAR.v_max)(close).v == 0.0


def test_a_lone_car_and_a_stopped_one_pass_through_untouched() -> None:
    guard = _guarded(0.25)
    assert guard(Observation(0.0, np.zeros(3), 0.0)) == Command(0.25, 0.0)
    assert _guarded(0.0)(_obs(0.5)) == Command(0.0, 0.0)


def _walled(v: float, phase: str = "approach", at: float = 0.0) -> CollisionGuard:
    """Guarded against an arena whose edge is at x = 2 (and far away elsewhere), its plan at x = ``at`` now."""
    return CollisionGuard(_Constant(Command(v, 0.0)), _plan(phase, at), SETTINGS, arena=(-5.0, -5.0, 2.0, 5.0))


def _alone(x: float, yaw: float = 0.0) -> Observation:
    return Observation(0.5, np.array([x, 0.0, yaw]), 0.0)


# Heading at the edge x = 2, the car's front reaches ``front + WALL_TRAVEL`` (+ the block while it pushes) over
# the arena's horizon: it stops where that would leave the arena.
WALL_TRAVEL = CAR.v_max * SETTINGS.arena_horizon_s
WALL_REACH = CAR.front + WALL_TRAVEL + SETTINGS.arena_margin_m


@pytest.mark.parametrize(
    ("phase", "reach"), [("approach", WALL_REACH), ("push", WALL_REACH + 0.1)], ids=["bare", "pushing"]
)
def test_a_car_stops_where_its_horizon_would_bring_it_within_the_margin_of_the_arenas_edge(
    phase: str, reach: float
) -> None:
    x = 2.0 - reach
    near, far = _walled(CAR.v_max, phase, at=x + 0.01), _walled(CAR.v_max, phase, at=x - 0.01)
    assert near(_alone(x + 0.01)) == Command(0.0, 0.0)
    assert far(_alone(x - 0.01)) == Command(CAR.v_max, 0.0)
    assert (near.stops, far.stops) == (1, 0) and near.diagnostics.status == "guard"
    # backing towards the edge: the rear overhang leads
    back = 2.0 - (CAR.rear_overhang + WALL_TRAVEL + SETTINGS.arena_margin_m)
    assert _walled(-CAR.v_max)(_alone(back + 0.01, np.pi)).v == 0.0
    assert _walled(-CAR.v_max)(_alone(back - 0.01, np.pi)).v == -CAR.v_max


def test_a_car_late_on_its_push_is_guarded_without_the_block_it_has_yet_to_reach() -> None:
    # 0.05 m further out than a pushing car may come, its plan (pushing by the clock) 0.3 m ahead of it
    x = 2.0 - WALL_REACH - 0.05
    assert _walled(CAR.v_max, "push", at=x)(_alone(x)).v == 0.0  # where the plan has it: its block rides along
    assert _walled(CAR.v_max, "push", at=x + 0.3)(_alone(x)).v == CAR.v_max  # late: no block on its bumper yet


def test_motion_away_from_the_arenas_edge_or_along_it_is_never_stopped() -> None:
    flush = 2.0 - CAR.front  # the front on the edge
    assert _walled(-CAR.v_max)(_alone(flush)).v == -CAR.v_max  # backing away
    assert _walled(CAR.v_max)(_alone(flush)).v == 0.0
    # along the edge, its side 5 mm from it, not closing: driven on
    along = Observation(0.5, np.array([0.0, 0.0, np.pi / 2]), 0.0)
    side = CollisionGuard(
        _Constant(Command(CAR.v_max, 0.0)),
        _plan("approach"),
        SETTINGS,
        arena=(-5.0, -5.0, 0.5 * CAR.width + 0.005, 5.0),
    )
    assert side(along).v == CAR.v_max


# ---- blocks ------------------------------------------------------------------------------------------------------
BLOCK = 0.1  # m: the plans' block (RobotPlan's default)
BLOCK_REACH = CAR.front + TRAVEL + SETTINGS.block_margin_m + 0.5 * BLOCK  # to a block's centre, straight ahead


def _blocks(*where: tuple[str, float, float]) -> Observation:
    """The car at the origin facing +x, alone, the blocks ``(id, x, y)`` observed (yaw 0)."""
    poses = np.array([[x, y, 0.0] for _, x, y in where]).reshape(-1, 3)
    return Observation(0.5, np.zeros(3), 0.0, blocks=poses, block_ids=tuple(b for b, _, _ in where))


def test_a_car_stops_exactly_where_its_horizon_would_bring_it_within_the_margin_of_a_block() -> None:
    near, far = _guarded(CAR.v_max), _guarded(CAR.v_max)
    assert near(_blocks(("other", BLOCK_REACH - 0.005, 0.0))) == Command(0.0, 0.0)
    assert far(_blocks(("other", BLOCK_REACH + 0.005, 0.0))) == Command(CAR.v_max, 0.0)
    assert (near.stops, far.stops) == (1, 0) and near.diagnostics.status == "guard"
    # a block beside the path, 5 mm beyond the margin from the car's side: passed
    beside = 0.5 * CAR.width + SETTINGS.block_margin_m + 0.5 * BLOCK + 0.005
    assert _guarded(CAR.v_max)(_blocks(("other", CAR.front, beside))).v == CAR.v_max
    # backing away from a block touching the bumper: never stopped
    assert _guarded(-CAR.v_max)(_blocks(("other", CAR.front + 0.5 * BLOCK, 0.0))).v == -CAR.v_max


def test_its_own_plans_block_in_front_of_the_bumper_is_met_but_not_from_behind() -> None:
    # "b" is the block its plan pushes: met with the bumper (approached, then pushed), it is not an obstacle ...
    assert _guarded(CAR.v_max, "push")(_blocks(("b", CAR.front + 0.5 * BLOCK, 0.0))).v == CAR.v_max
    ahead = CAR.front + 0.5 * BLOCK + 0.03  # 3 cm ahead of the bumper: the approach's last centimetres
    assert _guarded(CAR.v_max, "push")(_blocks(("b", ahead, 0.0))).v == CAR.v_max
    assert _guarded(CAR.v_max, "push")(_blocks(("other", ahead, 0.0))).v == 0.0
    # ... near the bumper's centre; 0.12 m along it, it is met only if it is the one riding there
    side = SETTINGS.meet_within_m + 0.02
    flush = CAR.front + 0.5 * BLOCK
    assert _guarded(CAR.v_max, "push")(_blocks(("b", ahead, side))).v == 0.0
    riding = replace(_blocks(("b", flush, side)), lateral_offset=side)
    assert _guarded(CAR.v_max, "push")(riding).v == CAR.v_max
    assert _guarded(CAR.v_max, "push")(replace(riding, lateral_offset=side - 0.05)).v == 0.0  # another rides there
    # ... but backing into it is a collision like any other
    behind = -(CAR.rear_overhang + TRAVEL + SETTINGS.block_margin_m + 0.5 * BLOCK)
    assert _guarded(-CAR.v_max)(_blocks(("b", behind + 0.005, 0.0))).v == 0.0
    assert _guarded(-CAR.v_max)(_blocks(("b", behind - 0.005, 0.0))).v == -CAR.v_max


def test_its_own_block_is_judged_where_the_rollout_meets_it_not_where_the_car_is_now() -> None:
    """Turning left at full steer, the car meets the block centred on its bumper 0.3 s on, though the block is
    well to the left of its heading now: met, not an obstacle (another robot's block there is one)."""
    from pushr.models.kinematics import rollout

    turn = Command(CAR.v_max, CAR.steer_max)
    poses = rollout(np.zeros(3), np.tile([turn.v, turn.steer], (3, 1)), SETTINGS.step_s, CAR.wheelbase)
    x, y, yaw = poses[3]
    reach = CAR.front + 0.5 * BLOCK + 0.005  # 5 mm ahead of the bumper there: within the margin first at step 3
    block = (x + reach * np.cos(yaw), y + reach * np.sin(yaw))
    settings = replace(SETTINGS, meet_within_m=0.05)  # a 5 cm allowance: the turn's 0.3 s put it 6.4 cm off now
    assert block[1] > settings.meet_within_m + 0.01  # now, it is to the left of the car's heading
    plan_pushing = _plan("push")
    for name, v in (("b", CAR.v_max), ("other", 0.0)):
        guard = CollisionGuard(_Constant(turn), plan_pushing, settings)
        obs = Observation(0.5, np.zeros(3), 0.0, blocks=np.array([[*block, yaw]]), block_ids=(name,))
        assert guard(obs).v == v


def test_a_block_observed_near_the_bumpers_end_sweeps_where_a_centred_one_would_not() -> None:
    """A block 0.15 m left along the bumper (observed: ``lateral_offset``) reaches a car standing ahead and to
    the left, facing away; without it on the bumper the guarded car passes that car 6.5 cm clear."""
    offset = 0.15
    left = offset + 0.5 * BLOCK - 0.01 + 0.5 * CAR.width  # the other's right side 1 cm inside the block's reach
    x = CAR.front + BLOCK + TRAVEL + SETTINGS.margin_m + CAR.rear_overhang - 0.01
    other = (np.array([[x, left, 0.0]]), np.zeros((1, 2)))
    assert _guarded(CAR.v_max)(Observation(0.5, np.zeros(3), 0.0, *other, lateral_offset=offset)).v == 0.0
    assert _guarded(CAR.v_max)(Observation(0.5, np.zeros(3), 0.0, *other)).v == CAR.v_max


def test_a_block_seen_flush_on_the_bumper_is_carried_though_the_contact_state_has_let_go_of_it() -> None:
    """As above, with no offset told (a stop-and-go pusher's contact lapses for a period) but its block seen flush
    on the bumper 0.15 m left: it is carried (the car ahead stops it) and pushed (alone, the car drives on)."""
    offset = 0.15
    left = offset + 0.5 * BLOCK - 0.01 + 0.5 * CAR.width
    x = CAR.front + BLOCK + TRAVEL + SETTINGS.margin_m + CAR.rear_overhang - 0.01
    flush = (np.array([[CAR.front + 0.5 * BLOCK, offset, 0.0]]), ("b",))
    alone = Observation(0.5, np.zeros(3), 0.0, blocks=flush[0], block_ids=flush[1])
    assert _guarded(CAR.v_max, "push")(alone).v == CAR.v_max
    ahead = replace(alone, others=np.array([[x, left, 0.0]]), others_velocity=np.zeros((1, 2)))
    assert _guarded(CAR.v_max, "push")(ahead).v == 0.0
    # 3 cm ahead of the bumper it is not on it yet: to be met 0.15 m off the bumper's centre, it is an obstacle
    apart = replace(alone, blocks=np.array([[CAR.front + 0.5 * BLOCK + 0.03, offset, 0.0]]))
    assert _guarded(CAR.v_max, "push")(apart).v == 0.0


def test_where_blocks_are_observed_a_neighbour_is_drawn_without_a_block_allowance() -> None:
    # head-on as above, both covering TRAVEL; the other's block (if any) is among the observed ones
    reach = CAR.front + TRAVEL + SETTINGS.margin_m + CAR.front + TRAVEL
    far_block = (np.array([[-3.0, 3.0, 0.0]]), ("b",))
    for x, v in ((reach - 0.01, 0.0), (reach + 0.01, CAR.v_max)):
        obs = Observation(0.5, np.zeros(3), 0.0, np.array([[x, 0.0, np.pi]]), np.array([[-CAR.v_max, 0.0]]))
        assert _guarded(CAR.v_max)(obs).v == 0.0  # blocks unobserved: the allowance stops it 0.1 m further out
        assert _guarded(CAR.v_max)(replace(obs, blocks=far_block[0], block_ids=far_block[1])).v == v


# A shelf whose face is at x = 2 (a placed box 1 m deep, 4 m wide): heading at it, the car's front reaches
# ``front + TRAVEL`` over the horizon, and the guard stops it where that comes within the obstacle margin.
SHELF = np.array([[2.5, 0.0, 1.0, 0.0, 0.5, 2.0]])
SHELF_REACH = CAR.front + TRAVEL + SETTINGS.obstacle_margin_m


def _shelved(v: float, steer: float = 0.0) -> CollisionGuard:
    return CollisionGuard(_Constant(Command(v, steer)), _plan("approach"), SETTINGS, obstacles=SHELF)


def test_a_car_stops_where_its_horizon_would_bring_it_within_the_margin_of_an_obstacle() -> None:
    x = 2.0 - SHELF_REACH
    near, far = _shelved(CAR.v_max), _shelved(CAR.v_max)
    assert near(_alone(x + 0.01)) == Command(0.0, 0.0) and near.stops == 1
    assert far(_alone(x - 0.01)) == Command(CAR.v_max, 0.0) and far.stops == 0
    # backing away from it, or driving along its face (the gap holds), is never stopped
    assert _shelved(-CAR.v_max)(_alone(2.0 - CAR.front - 0.005)).v == -CAR.v_max
    along = 2.0 - 0.5 * CAR.width - 0.005  # beside the face, heading +y: the gap to it does not narrow
    assert _shelved(CAR.v_max)(_alone(along, np.pi / 2)).v == CAR.v_max
