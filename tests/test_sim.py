"""The kinematic plant, the executor and the tracking metrics, against closed forms and an independent loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushr.control.base import Command, Diagnostics, Observation
from pushr.control.reference import Reference
from pushr.metrics.tracking import contacts_reached, cross_track_and_timing, minimum_distance, tracking_metrics
from pushr.models.kinematics import step
from pushr.sim.executor import execute
from pushr.sim.plant import KinematicPlant, PlantNoise
from tests.control_helpers import CAR, plan_from_arcs, straight_plan


class Replay:
    """A controller that returns a fixed command and records what it was told."""

    name = "replay"

    def __init__(self, command: Command) -> None:
        self.command = command
        self.diagnostics = Diagnostics(solve_ms=0.5)
        self.seen: list[Observation] = []

    def __call__(self, obs: Observation) -> Command:
        self.seen.append(obs)
        return self.command


def test_noise_free_plant_is_the_exact_car_with_a_one_step_delay() -> None:
    plant = KinematicPlant([[0.0, 0.0, 0.0]], CAR, dt=0.02, delay_steps=1, noise=PlantNoise.none())
    plant.apply([[0.4, 0.2]])  # the first period still runs the initial (zero) command
    np.testing.assert_array_equal(plant.true_poses, [[0.0, 0.0, 0.0]])
    plant.apply([[0.4, 0.2]])
    np.testing.assert_allclose(plant.true_poses[0], step(np.zeros(3), 0.4, 0.2, 0.02, CAR.wheelbase), atol=1e-15)
    m = plant.measure()
    np.testing.assert_allclose(m.speeds, [0.4])
    yaw = plant.true_poses[0, 2]
    np.testing.assert_allclose(m.velocities[0], [0.4 * math.cos(yaw), 0.4 * math.sin(yaw)])


def test_zero_delay_and_saturation() -> None:
    plant = KinematicPlant([[0.0, 0.0, 0.0]], CAR, dt=0.1, delay_steps=0, noise=PlantNoise.none())
    plant.apply([[2.0, 1.0]])  # beyond the car's limits: saturated
    np.testing.assert_allclose(plant.applied, [[CAR.v_max, CAR.steer_max]])
    np.testing.assert_allclose(plant.true_poses[0], step(np.zeros(3), CAR.v_max, CAR.steer_max, 0.1, CAR.wheelbase))


def test_noise_is_seeded_and_a_stop_is_a_stop() -> None:
    def run(seed: int) -> np.ndarray:
        plant = KinematicPlant([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], CAR, seed=seed)
        for _ in range(50):
            plant.apply([[0.3, 0.1], [0.0, 0.0]])
        return plant.true_poses

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.allclose(run(3)[0], run(4)[0])
    np.testing.assert_array_equal(run(3)[1], [1.0, 0.0, 0.0])  # commanded to stand still: no creep
    noisy = KinematicPlant([[0.0, 0.0, 0.0]], CAR, noise=PlantNoise(position=0.01), seed=1)
    offsets = np.array([noisy.measure().poses[0, :2] for _ in range(2000)])
    assert offsets.std(axis=0) == pytest.approx([0.01, 0.01], rel=0.1)


def test_executor_tells_each_robot_only_the_others() -> None:
    starts = [[0.0, 0.0, 0.0], [1.0, 1.0, math.pi / 2], [2.0, 0.0, math.pi]]
    plant = KinematicPlant(starts, CAR, delay_steps=0, noise=PlantNoise.none())
    controllers = [Replay(Command(0.2, 0.0)), Replay(Command(0.1, 0.0)), Replay(Command(0.0, 0.0))]
    log = execute(["a", "b", "c"], controllers, plant, 1.0)
    assert log.poses.shape == (50, 3, 3) and log.commands.shape == (50, 3, 2)
    obs = controllers[1].seen[10]
    assert obs.t == pytest.approx(0.2)
    np.testing.assert_allclose(obs.pose, log.poses[10, 1])
    np.testing.assert_allclose(obs.others, log.poses[10, [0, 2]])
    np.testing.assert_allclose(obs.others_velocity, [[0.2, 0.0], [0.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(log.final_poses[0], [0.2, 0.0, 0.0], atol=1e-12)  # 1 s at 0.2 m/s
    np.testing.assert_allclose(log.solve_ms, 0.5)
    assert log.statuses[0] == {"ok": 50}


def test_executor_tells_the_robots_where_the_blocks_are_when_it_knows_their_ids() -> None:
    blocks = [[1.0, 0.5, 0.0], [-1.0, 2.0, 0.3]]
    plant = KinematicPlant([[0.0, 0.0, 0.0]], CAR, delay_steps=0, noise=PlantNoise.none(), blocks=blocks)
    told, untold = Replay(Command(0.0, 0.0)), Replay(Command(0.0, 0.0))
    execute(["a"], [told], plant, 0.1, block_ids=["b1", "b2"])
    assert told.seen[-1].block_ids == ("b1", "b2")
    np.testing.assert_allclose(told.seen[-1].blocks, blocks)
    execute(["a"], [untold], plant, 0.1)  # ids not given: blocks not observed
    assert untold.seen[-1].block_ids == () and untold.seen[-1].blocks.shape == (0, 3)
    with pytest.raises(ValueError, match="1 block ids but the plant has 2 blocks"):
        execute(["a"], [told], plant, 0.1, block_ids=["b1"])


def test_metrics_on_a_known_run() -> None:
    plan = straight_plan(4.0)  # 10 s at 0.4 m/s along +x, then waits
    ref = Reference(plan)
    times = np.arange(0.0, 12.0, 0.02)
    on_plan = ref.pose_at(times)
    cte, err = cross_track_and_timing(ref, times, on_plan)
    np.testing.assert_allclose(cte, 0.0, atol=1e-9)
    np.testing.assert_allclose(err, 0.0, atol=1e-9)
    # 5 cm to the left and 1 s late
    late = ref.pose_at(np.maximum(times - 1.0, 0.0)) + np.array([0.0, 0.05, 0.0])
    cte, err = cross_track_and_timing(ref, times, late)
    np.testing.assert_allclose(cte, 0.05, atol=1e-9)
    moving = (times > 1.0) & (times < 10.0)
    np.testing.assert_allclose(err[moving], 1.0, atol=1e-9)
    np.testing.assert_allclose(err[times > 11.0], 0.0, atol=1e-9)  # arrived; the plan is done


def test_contacts_and_minimum_distance() -> None:
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(1.0, 0.0, "approach"), (1.0, 0.0, "push")])
    ref = Reference(plan)
    pre_contact, contact, _ = ref.goals()
    assert pre_contact.pose == pytest.approx((0.5, 0.0, 0.0))  # 0.5 m behind the contact at x = 1
    assert contact.pose == pytest.approx((1.0, 0.0, 0.0))
    near = np.array([[0.0, 0.0, 0.0], [0.97, 0.02, 0.05]])
    assert contacts_reached(ref, near) == (1, 1)
    assert contacts_reached(ref, near + [0.0, 0.04, 0.0]) == (0, 1)  # 6 cm off
    assert contacts_reached(ref, near + [0.0, 0.0, 0.06]) == (0, 1)  # 0.11 rad off
    # The pre-contact pose passed 0.12 rad off and 4 cm aside, straightened out by the contact: reached (what
    # matters for the push; the sampling MPC on S3.b's car3).
    run_in = np.array([[0.5, 0.04, 0.12], [0.75, 0.02, 0.05], [0.99, 0.005, 0.01]])
    assert contacts_reached(ref, run_in) == (1, 1)
    poses = np.zeros((3, 3, 3))
    poses[:, 1, 0] = [3.0, 2.0, 1.0]
    poses[:, 2, 1] = [5.0, 0.5, 5.0]
    assert minimum_distance(poses) == pytest.approx(0.5)
    metrics = tracking_metrics([ref, ref, ref], np.arange(3) * 0.02, poses)
    assert metrics.min_dist_m == pytest.approx(0.5)
    assert metrics.contacts_total == 3
