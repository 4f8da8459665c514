"""Blocks of different sizes in one scenario (issue 17, item 3): each is planned, simulated, checked and drawn at
its own size.  With the defaults the car's bumper face is ``front`` = 0.29 + 0.07 = 0.36 m ahead of the rear axle,
so a block of side s sits flush with its centre at 0.36 + s / 2: 0.41 m for a 0.1 m block, 0.46 m for 0.2 m."""

from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from experiments.studies.synthetic import plan_from_arcs
from pushr.control.nhttc import NHTTCController
from pushr.control.pushing_nmpc import PushingNMPC
from pushr.models.car import CarParams
from pushr.models.scenario_io import load_scenario, parse_scenario
from pushr.planning.check import check_plan
from pushr.planning.model import PlannerConfig
from pushr.planning.pipeline import plan_document
from pushr.planning.plan import Plan
from pushr.sim.blocks import initial_block_poses
from pushr.sim.collisions import CollisionChecker
from pushr.sim.plant import PlantNoise
from pushr.trial.run import TrialConfig, goal_plans, make_plant
from pushr.util.errors import ScenarioError

from .test_pushing_nmpc import max_steer

ROOT = Path(__file__).resolve().parent.parent
MIXED = Path(__file__).parent / "data" / "mixed_sizes.yaml"  # small 0.1 m, big 0.2 m, mid 0.15 m
CAR = CarParams()
FRONT = CAR.front  # 0.36 m


def two_blocks(small_x: float = 1.0, big_x: float = 3.0, y: float = 1.0) -> Any:
    """A scenario with a 0.1 m block (first) and a 0.2 m block, each 0.2 m ahead of a car's bumper (heading +x)."""
    return parse_scenario(
        f"""
format: pushr-scenario/1
name: two-sizes
workspace: {{bounds: [0.0, 0.0, 6.0, 4.0], arena: [-0.5, -0.5, 6.5, 4.5]}}
robots:
- {{id: car1, start: [{small_x - 0.2 - FRONT - 0.05}, {y}, 0.0]}}
- {{id: car2, start: [{big_x - 0.2 - FRONT - 0.1}, {y + 2.0}, 0.0]}}
blocks:
- {{id: small, start: [{small_x}, {y}], goal: [{small_x + 1.5}, {y}], push_heading: 0.0, size: 0.1}}
- {{id: big, start: [{big_x}, {y + 2.0}], goal: [{big_x + 1.5}, {y + 2.0}], push_heading: 0.0, size: 0.2}}
"""
    )


# ---- the plan file --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def mixed_plan() -> dict[str, Any]:
    """The mixed scenario's plan with its fixed assignment: car1 pushes small (0.1 m), then big (0.2 m)."""
    return plan_document(load_scenario(MIXED), method="fixed", config=PlannerConfig())


def first_push(plan: dict[str, Any], robot: str, block: str) -> dict[str, Any]:
    return next(s for s in plan["robots"][robot]["states"] if s["phase"] == "push" and s["block"] == block)


def test_the_plan_lists_each_blocks_offset_and_contact_is_bumper_plus_half_its_size(mixed_plan: dict) -> None:
    assert mixed_plan["axle_to_block"] == pytest.approx({"small": FRONT + 0.05, "big": FRONT + 0.1, "mid": 0.435})
    assert mixed_plan["block_offsets"] == mixed_plan["axle_to_block"]  # the old name, for one release
    plan = Plan.from_dict(mixed_plan).robot_plan("car1")
    assert plan.axle_to_block_for("big") == pytest.approx(0.46) and plan.axle_to_block_for("small") == pytest.approx(
        0.41
    )
    assert plan.size_for("big") == pytest.approx(0.2) and plan.largest_block == pytest.approx(0.2)
    assert Plan.from_dict(mixed_plan).robot_plan("car2").largest_block == pytest.approx(0.15)  # car2 pushes mid only
    # The contact state of each push: the block's start lies front + size / 2 ahead of the rear axle (1 cm).
    for robot, block, start, size in (("car1", "small", (0.5, 1.5), 0.1), ("car1", "big", (2.0, 2.0), 0.2)):
        s = first_push(mixed_plan, robot, block)
        centre = (s["x"] + (FRONT + size / 2) * math.cos(s["yaw"]), s["y"] + (FRONT + size / 2) * math.sin(s["yaw"]))
        assert math.dist(centre, start) < 0.01, (block, centre)
    assert check_plan(mixed_plan) == []


def test_a_plan_file_without_block_offsets_still_loads_with_each_blocks_size(mixed_plan: dict) -> None:
    old = copy.deepcopy(mixed_plan)
    del old["axle_to_block"], old["block_offsets"]  # as written before the table existed
    plan = Plan.from_dict(old).robot_plan("car1")
    assert plan.axle_to_block_for("big") == pytest.approx(0.46) and plan.axle_to_block_for("small") == pytest.approx(
        0.41
    )
    assert check_plan(old) == []


def test_the_checker_refuses_a_block_offset_that_is_not_bumper_plus_half_the_size(mixed_plan: dict) -> None:
    wrong = copy.deepcopy(mixed_plan)
    wrong["block_offsets"]["big"] = 0.41  # a 0.1 m block's
    problems = [v for v in check_plan(wrong) if v.kind == "format"]
    assert len(problems) == 1 and problems[0].message.startswith("block_offsets.big: 0.41 m")
    assert "0.46" in problems[0].message


def test_the_checker_checks_each_block_at_its_own_size(mixed_plan: dict) -> None:
    """Declare big a 0.1 m block: its contact state is then 5 cm short of where a 0.1 m block would sit."""
    shrunk = copy.deepcopy(mixed_plan)
    block = next(b for b in shrunk["scenario"]["blocks"] if b["id"] == "big")
    block["size"] = 0.1
    shrunk["axle_to_block"]["big"] = shrunk["block_offsets"]["big"] = FRONT + 0.05
    contact = [v for v in check_plan(shrunk) if v.kind == "contact"]
    assert len(contact) == 1 and "push of big" in contact[0].message
    assert "0.05 m from the block" in contact[0].message


# ---- the simulators -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("sim, tol", [("kinematic", 1e-6), ("pybullet", 5e-3)])
def test_each_plant_pushes_each_block_flush_at_its_own_offset(sim: str, tol: float) -> None:
    """Both cars drive 1.2 m straight into their blocks; each block ends flush on its bumper: its centre front +
    size / 2 ahead of the rear axle (0.41 m and 0.46 m)."""
    scenario = two_blocks()
    blocks0 = initial_block_poses([b.start for b in scenario.blocks], [0.0, 0.0])
    plant = make_plant(sim, scenario, TrialConfig(sim=sim, plant_noise=PlantNoise.none()), CAR, blocks0)
    try:
        for _ in range(150):  # 3 s at 0.4 m/s
            plant.apply(np.array([[0.4, 0.0], [0.4, 0.0]]))
        cars, blocks = plant.true_poses, plant.block_poses
        assert list(plant.block_contact) == [0, 1]
        ahead = blocks[:, 0] - cars[:, 0]
        assert ahead == pytest.approx([FRONT + 0.05, FRONT + 0.1], abs=tol)
        assert blocks[:, 1] == pytest.approx(cars[:, 1], abs=tol)
        if sim == "pybullet":
            from pushr.sim.pybullet_plant import PybulletPlant, p

            assert isinstance(plant, PybulletPlant)
            # The cubes' collision boxes (pybullet's AABB adds its collision margin on every side).
            sides = np.array([np.subtract(*p.getAABB(b, physicsClientId=plant.cid)[::-1]) for b in plant.block_ids])
            np.testing.assert_allclose(sides, [[0.1] * 3, [0.2] * 3], atol=1e-3)
    finally:
        plant.close()


def test_collisions_use_each_blocks_real_footprint() -> None:
    scenario = two_blocks()
    checker = CollisionChecker.for_scenario(scenario, CAR)
    blocks = initial_block_poses([b.start for b in scenario.blocks], [0.0, 0.0])
    free = np.array([-1, -1])
    small, big = blocks[0, :2], blocks[1, :2]
    # car2's bumper 3 cm into the 0.2 m block (it would be 2 cm clear of a 0.1 m one)
    cars = np.array([[small[0] - 1.0, small[1], 0.0], [big[0] - FRONT - 0.07, big[1], 0.0]])
    failure = checker.check(0.0, cars, blocks, free)
    assert failure is not None and failure.detail == "car2 and block big"
    cars[1, 0] = big[0] - FRONT - 0.1 - 0.002  # 2 mm clear of the big block's face: fine
    assert checker.check(0.0, cars, blocks, free) is None
    # The blocks 0.14 m apart: a 0.1 m and a 0.2 m square overlap by 1 cm (two 0.1 m ones would be 4 cm apart).
    near = blocks.copy()
    near[1, :2] = small + [0.14, 0.0]
    failure = checker.check(0.0, cars, near, free)
    assert failure is not None and failure.detail == "blocks small and big"


# ---- the controllers ------------------------------------------------------------------------------------------
def test_the_pushing_nmpc_takes_the_pushed_blocks_distance_and_size() -> None:
    """Sticking needs D <= mu R (the closed form of tests/test_pushing_nmpc.py): a 0.2 m block (D = 0.46 m) allows
    atan(L mu / D) = 0.1562 rad, a 0.1 m one (D = 0.41 m) 0.1748 rad."""
    mu, L = 0.25, CAR.wheelbase
    base = plan_from_arcs((0.0, 0.0, 0.0), [(1.2, 0.0, "push")], car=CarParams(steer_push=0.2))
    for size in (0.1, 0.2):
        d = FRONT + size / 2
        plan = replace(base, blocks=("b",) * len(base.blocks), axle_to_block={"b": d})
        controller = PushingNMPC(plan, mu=mu)
        pushing, geometry = controller.push_horizon(0.0, 0.0)  # the horizon at t = 0 pushes b: b's geometry
        assert pushing.all() and (geometry[0], geometry[2]) == pytest.approx((size / 2, d))
        assert max_steer(controller, 0.0, +1, geometry) == pytest.approx(math.atan(L * mu / d), abs=1e-6)


def test_the_goal_plans_and_nhttc_put_each_block_at_its_own_offset() -> None:
    """Without a global plan NH-TTC knows a block only through the plan: its contact pose plus the offset."""
    scenario = two_blocks()
    plans = goal_plans(scenario, {"car1": ["small"], "car2": ["big"]}, PlannerConfig())
    known = {
        block.id: NHTTCController(plan)._blocks[block.id] for plan, block in zip(plans, scenario.blocks, strict=True)
    }
    for block in scenario.blocks:  # where NH-TTC expects each block: its contact pose + its own offset
        assert known[block.id] == pytest.approx(block.start, abs=1e-9), block.id
    for plan, block in zip(plans, scenario.blocks, strict=True):
        assert plan.axle_to_block_for(block.id) == pytest.approx(FRONT + block.size / 2)


# ---- the lab --------------------------------------------------------------------------------------------------
def test_the_lab_judges_contact_with_each_blocks_size() -> None:
    from hardware_io.lab import _contact

    car = np.array([[0.0, 0.0, 0.0]])
    # A 0.2 m block flush on the bumper, 0.2 m to the left: within the reach 0.125 + 0.1 m (not 0.125 + 0.05).
    blocks = np.array([[FRONT + 0.1, 0.2, 0.0], [FRONT + 0.1, 0.2, 0.0]])
    assert list(_contact(car, blocks, CAR, np.array([0.2, 0.1]))) == [0, -1]


# ---- the pictures ---------------------------------------------------------------------------------------------
def test_the_trial_figure_draws_each_block_at_its_size() -> None:
    from matplotlib.patches import Polygon

    from pushr.trial.run import run_trial
    from pushr.trial.systems import get_system
    from pushr.viz.trial import trial_figure

    result = run_trial(two_blocks(), get_system("gp", None), TrialConfig(time_limit=0.2, start_noise=0.0))
    fig = trial_figure(result)
    # the blocks where the run left them: filled squares over the paths (zorder 7)
    squares = [p for p in fig.axes[0].patches if isinstance(p, Polygon) and p.get_zorder() == 7 and p.get_fill()]
    sides = sorted(float(np.hypot(*np.subtract(q.get_xy()[1], q.get_xy()[0]))) for q in squares)
    assert sides == pytest.approx([0.1, 0.2], abs=1e-9)


# ---- validation ----------------------------------------------------------------------------------------------
def test_a_block_wider_than_the_bumper_is_refused_with_one_line() -> None:
    text = MIXED.read_text().replace("size: 0.2", "size: 0.3")
    with pytest.raises(ScenarioError) as err:
        parse_scenario(text)
    assert str(err.value) == (
        "blocks[big].size: 0.3 m is wider than the car's 0.25 m bumper; the pushing model needs the block's whole "
        "face on the bumper"
    )


def test_scenario_validate_refuses_a_block_wider_than_the_bumper(tmp_path: Path) -> None:
    path = tmp_path / "wide.yaml"
    path.write_text(MIXED.read_text().replace("size: 0.2", "size: 0.3"))
    proc = run_cli("scenario", "validate", str(path))
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "blocks[big].size: 0.3 m is wider than the car's 0.25 m bumper" in lines[0]
    assert run_cli("scenario", "validate", str(MIXED)).returncode == 0


# ---- end to end ----------------------------------------------------------------------------------------------
def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "pushr.cli.main", *args], capture_output=True, text=True, env=env, cwd=cwd, timeout=600
    )


def check_trial(proc: subprocess.CompletedProcess[str]) -> dict[str, Any]:
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["success"], result
    # Every block on its goal, well inside the 0.1 m tolerance: a plant that put the 0.2 m blocks at 0.41 m on
    # the bumper would leave it 5 cm short of where the plan delivers it.
    assert max(result["block_errors_m"].values()) < 0.05, result["block_errors_m"]
    return result


def test_mixed_sizes_plan_check_and_kinematic_trial(tmp_path: Path) -> None:
    plan = tmp_path / "plan.json"
    proc = run_cli("plan", str(MIXED), "--assignment", "fixed", "--out", str(plan))
    assert proc.returncode == 0, proc.stderr
    proc = run_cli("plan", "check", str(plan))
    assert proc.returncode == 0 and "valid" in proc.stdout, proc.stdout + proc.stderr
    # gp-ca: the scenario's manual assignment, in which car1 pushes the 0.2 m block, then the 0.15 m one.
    result = check_trial(run_cli("run", str(MIXED), "--system", "gp-ca", "--json"))
    assert result["assignment"]["car1"] == ["big", "mid"]


@pytest.mark.slow
def test_mixed_sizes_pybullet_trial() -> None:
    check_trial(run_cli("run", str(MIXED), "--system", "gp-ca", "--sim", "pybullet", "--json"))
