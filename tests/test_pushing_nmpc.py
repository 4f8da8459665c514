"""The pushing-aware NMPC (pushr.control.pushing_nmpc): its motion-cone constraints against closed forms and the
independent NNLS membership oracle, in closed loop."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from experiments.studies.synthetic import plan_from_arcs
from pushing_mechanics.geometry import PusherGeometry
from pushing_mechanics.limits import speed_aware_limit, speed_aware_limits
from pushr.control.pushing_nmpc import PushingNMPC
from pushr.models.car import CarParams

from .control_helpers import closed_loop
from .test_mechanics import nnls_member

MU = 0.25
D = 0.41  # rear axle to block centre (m)
L = 0.29


def push_plan(radius: float = 1.7) -> object:
    """A straight push, then a left push arc; the plan's push steering limit is the stable set's at MU (0.175 rad),
    so that its reference path (Dubins between the planned states at that limit) follows the arc."""
    car = CarParams(steer_push=math.atan(L / (D / MU)))
    return plan_from_arcs((0.0, 0.0, 0.0), [(0.4, 0.0, "push"), (1.2, 1.0 / radius, "push")], car=car)


def push_rows(controller: PushingNMPC, e: float, geometry: tuple[float, float, float] | None = None) -> ca.Function:
    """The controller's push constraints (its own CasADi rows) as a function of one control u = (v, steer), for
    the offset ``e`` and the pushed block's ``geometry`` (a, c, D in m; default: a block the plan does not list)."""
    u = ca.SX.sym("u", 2)
    if geometry is None:
        geometry = (controller.half_side, controller.c, controller.block_distance)
    params = ca.vertcat(ca.DM.ones(controller.horizon), e, controller.mu, *geometry)
    rows, _ = controller._extra_terms(0, ca.SX.zeros(3), u, ca.SX.zeros(5), params)
    return ca.Function("rows", [u], [ca.vertcat(*rows)])


def feasible(
    controller: PushingNMPC, v: float, steer: float, e: float, geometry: tuple[float, float, float] | None = None
) -> bool:
    """Whether the controller's push constraints hold for one control (see :func:`push_rows`)."""
    return bool(np.all(np.asarray(push_rows(controller, e, geometry)([v, steer])) >= -1e-12))


def max_steer(
    controller: PushingNMPC, e: float, side: int, geometry: tuple[float, float, float] | None = None, v: float = 0.3
) -> float:
    rows = push_rows(controller, e, geometry)
    lo, hi = 0.0, controller.car.steer_max
    for _ in range(50):  # bisection on the feasible steering magnitude at speed v (m/s)
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.all(np.asarray(rows([v, side * mid])) >= -1e-12) else (lo, mid)
    return lo


@pytest.mark.parametrize("e", [0.0, 0.03, -0.02])
def test_the_constraints_allow_exactly_the_friction_limited_turns(e: float) -> None:
    controller = PushingNMPC(push_plan(), mu=MU)  # type: ignore[arg-type]
    # Closed form (docs/pushing.md, "The derivation, step by step"): sticking needs D <= mu R about the turning centre, with
    # the offset: R_left = D / mu + e, R_right = D / mu - e (the c^2 + a D <= a R condition does not bind here).
    left = math.atan(L / (D / MU + e))
    right = math.atan(L / (D / MU - e))
    assert max_steer(controller, e, +1) == pytest.approx(left, abs=1e-6)
    assert max_steer(controller, e, -1) == pytest.approx(right, abs=1e-6)
    # Offset e > 0: the block left of the bumper's middle, i.e. the car offset to the block's right; a tighter turn
    # is allowed towards the car's offset side (right) than away from it, and mirrored for e < 0.
    if e > 0.0:
        assert right > left
    elif e < 0.0:
        assert left > right
    assert feasible(controller, 0.3, 0.0, e) and not feasible(controller, 0.3, 0.3, e)


def test_closed_loop_predictions_stay_in_the_motion_cone_and_beyond_the_clip() -> None:
    plan = push_plan(radius=1.68)  # tighter than the 0.17 rad clip (R 1.689 m), inside the stable set (1.64 m)
    controller = PushingNMPC(plan, mu=MU)  # type: ignore[arg-type]
    a, c = controller.half_side, controller.c
    checked, steepest = 0, 0.0
    predictions: list[np.ndarray] = []

    class Recorder:
        name = controller.name

        def __call__(self, obs: object) -> object:
            cmd = controller(obs)  # type: ignore[arg-type]
            predictions.append(controller.predicted_controls.copy())
            self.diagnostics = controller.diagnostics
            return cmd

    times, poses, commands = closed_loop(Recorder(), (0.0, 0.0, 0.0), 5.0)  # type: ignore[arg-type]
    for us in predictions:
        for v, steer in us:
            omega = v * math.tan(steer) / L
            twist = np.array([v, omega * D, omega])  # block centred
            if v > 1e-3:
                inside, residual = nnls_member(twist, MU, a, c)
                assert inside or residual <= 1e-6 * v, (v, steer, residual)
                checked += 1
                steepest = max(steepest, abs(steer))
    assert checked > 500
    assert steepest > 0.1705  # it turned tighter than the constant clip when the plan needed it
    assert steepest <= math.atan(L / (D / MU)) + 1e-4  # and never beyond the stable set
    # It follows the arc: the final pose is close to the plan's end.
    end = plan.poses[-1]
    assert math.hypot(*(poses[-1, :2] - end[:2])) < 0.05


def test_the_executor_tells_a_controller_its_lateral_offset() -> None:
    from pushr.control.base import Command, Diagnostics, Observation
    from pushr.sim.blocks import bumper_offsets
    from pushr.sim.executor import execute
    from pushr.sim.plant import KinematicPlant, PlantNoise

    seen: list[float | None] = []

    class Forward:
        name = "forward"
        diagnostics = Diagnostics()

        def __call__(self, obs: Observation) -> Command:
            seen.append(obs.lateral_offset)
            return Command(0.2, 0.0)

    # A block 3 cm left of the bumper's middle, 2 cm ahead of it: free at first, on the bumper once reached.
    car = CarParams()
    block = np.array([[car.front + 0.05 + 0.02, 0.03, 0.0]])
    plant = KinematicPlant(np.zeros((1, 3)), car=car, blocks=block, block_size=0.1, noise=PlantNoise.none())
    execute(["car1"], [Forward()], plant, 1.0)  # type: ignore[list-item]
    assert seen[0] is None  # not in contact yet
    assert seen[-1] == pytest.approx(0.03, abs=1e-9)  # pushed straight: the offset is kept
    assert np.isnan(bumper_offsets(np.zeros((2, 3)), block, np.array([-1]))).all()


def test_the_offset_is_observed_or_assumed_centred() -> None:
    from pushr.control.base import Observation

    none = np.zeros((0, 3)), np.zeros((0, 2))
    seen = Observation(0.0, np.zeros(3), 0.0, *none, 0.03)  # the executor's contact state: 3 cm left
    lab = Observation(0.0, np.zeros(3), 0.0, *none)  # the lab's onboard loop: no estimate
    observed = PushingNMPC(push_plan(), mu=MU)  # type: ignore[arg-type]
    centred = PushingNMPC(push_plan(), mu=MU, offset="centred")  # type: ignore[arg-type]
    n = observed.horizon
    assert observed._extra_parameter_values(seen, 0.0)[n : n + 2] == pytest.approx([0.03, MU])
    assert observed._extra_parameter_values(lab, 0.0)[n : n + 2] == pytest.approx([0.0, MU])  # no estimate: centred
    assert centred._extra_parameter_values(seen, 0.0)[n : n + 2] == pytest.approx([0.0, MU])
    with pytest.raises(ValueError, match="offset"):
        PushingNMPC(push_plan(), offset="left")  # type: ignore[arg-type]


# ---- the speed-aware stable set (stable_set="speed-aware") -------------------------------------------------------
def test_speed_aware_constraints_allow_exactly_the_speed_aware_turns() -> None:
    """At each speed the rows admit the steering of the derivation's speed-aware radius, R = L / tan(steer)."""
    controller = PushingNMPC(push_plan(), mu=MU, stable_set="speed-aware")  # type: ignore[arg-type]
    e = 0.03
    for v in (0.4, 0.1):
        limit = speed_aware_limit(MU, v, PusherGeometry(lateral_offset=e))
        assert max_steer(controller, e, +1, v=v) == pytest.approx(limit.steer_left_rad, abs=1e-6)
        assert max_steer(controller, e, -1, v=v) == pytest.approx(limit.steer_right_rad, abs=1e-6)
    # 0.4 m/s, centred: R >= 1.875 m, 0.1535 rad, tighter than the quasistatic 1.64 m / 0.175 rad
    assert max_steer(controller, 0.0, +1, v=0.4) == pytest.approx(0.15347, abs=1e-5)
    assert feasible(controller, 0.0, 0.3, 0.0)  # standing still pushes nothing: every margin is 0


def _push_commands(stable_set: str) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """Closed loop on push_plan(1.7) (a left arc tighter than the speed-aware limit at 0.4 m/s, 1.875 m): the
    (v, steer) commanded while pushing, and those the horizons predicted for their push steps."""
    controller = PushingNMPC(push_plan(radius=1.7), mu=MU, stable_set=stable_set)  # type: ignore[arg-type]
    commanded: list[tuple[float, float]] = []
    predicted: list[tuple[float, float]] = []

    class Recorder:
        name = controller.name

        def __call__(self, obs: object) -> object:
            cmd = controller(obs)  # type: ignore[arg-type]
            mask, _ = controller.push_horizon(obs.t)  # type: ignore[attr-defined]
            if mask[0]:
                commanded.append((cmd.v, cmd.steer))  # type: ignore[attr-defined]
            predicted.extend(
                (float(v), float(s)) for (v, s), m in zip(controller.predicted_controls, mask, strict=True) if m
            )
            self.diagnostics = controller.diagnostics
            return cmd

    closed_loop(Recorder(), (0.0, 0.0, 0.0), 2.5)  # type: ignore[arg-type]
    return commanded, predicted


def test_speed_aware_nmpc_steers_within_the_speed_aware_limit_and_quasistatic_beyond_it() -> None:
    fast = speed_aware_limit(MU, 0.4).steer_max_rad  # 0.1535 rad at 0.4 m/s
    commanded, predicted = _push_commands("speed-aware")
    assert len(commanded) > 60 and min(v for v, _ in commanded) > 0.35  # it pushes at about the plan's 0.4 m/s
    # every push step, commanded or predicted, within the speed-aware limit at its own speed (IPOPT's tol 1e-6)
    v, steer = np.array([u for u in commanded + predicted if u[0] > 0.05]).T
    excess = np.abs(steer) - speed_aware_limits(MU, v)["steer_max_rad"]
    assert v.size > 1000 and excess.max() <= 1e-6, (v[excess.argmax()], steer[excess.argmax()])
    steepest = max(abs(s) for _, s in commanded)
    assert fast - 1e-3 < steepest <= fast + 1e-6  # and it does turn that tightly on the arc
    quasistatic, _ = _push_commands("quasistatic")
    steepest = max(abs(s) for _, s in quasistatic)
    assert steepest > fast + 0.01  # 0.170 rad: inside the motion cone, beyond the speed-aware limit
    assert steepest <= math.atan(L / (D / MU)) + 1e-4
