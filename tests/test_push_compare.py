"""The clipped sampling MPC against the pushing NMPC: a push turn only the NMPC can make, the slip measure, the
controllers' options, and ``pushr mpc compare-push`` (JSON contract, resume, errors)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from experiments.studies.push_compare import PushTrialRecord, load_runs, summarize
from experiments.studies.push_figures import bumper_slip
from experiments.studies.synthetic import plan_from_arcs
from pushr.control.factory import make_controller
from pushr.metrics.trial import GOAL_TOLERANCE
from pushr.models.car import CarParams
from pushr.sim.blocks import BlockPhysics
from pushr.sim.executor import TrialLog, execute
from pushr.sim.plant import KinematicPlant
from pushr.util.errors import FieldError

SIM_MU = 0.3
RADIUS = 1.45  # m: the push turn


def tight_push() -> tuple[object, CarParams, np.ndarray]:
    """A block on the bumper, pushed 0.4 m straight, then a quarter turn left of radius 1.45 m: tighter than the
    paper's 0.17 rad clip allows (R = L / tan 0.17 = 1.69 m), inside the stable set at mu 0.3 (D / mu = 1.37 m).
    The plan's push limit (0.21 rad) admits the arc, so its reference path follows it; returns (plan, car,
    the block's goal)."""
    car = CarParams(steer_push=0.21)
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(0.4, 0.0, "push"), (RADIUS * math.pi / 2, 1.0 / RADIUS, "push")], car=car)
    d = car.axle_to_block(0.1)
    plan = replace(plan, default_axle_to_block=d)
    end = plan.poses[-1]
    return plan, car, end[:2] + d * np.array([math.cos(end[2]), math.sin(end[2])])


def push_run(name: str, options: dict[str, float]) -> tuple[float, float, list[str], TrialLog]:
    """(block error to its goal m, steepest steering rad, block events, log) of one closed-loop run at SIM_MU."""
    plan, car, goal = tight_push()
    controller = make_controller(name, plan, None, options)  # type: ignore[arg-type]
    d = car.axle_to_block(0.1)
    plant = KinematicPlant(
        np.zeros((1, 3)), car=car, blocks=np.array([[d, 0.0, 0.0]]), block_size=0.1, block_physics=BlockPhysics(SIM_MU)
    )
    log = execute(["car1"], [controller], plant, plan.duration + 3.0)  # type: ignore[attr-defined]
    error = float(np.hypot(*(log.final_block_poses[0, :2] - goal)))
    return error, float(np.abs(log.commands[:, 0, 1]).max()), [e.kind for e in plant.block_events], log


@pytest.mark.slow
def test_a_push_turn_tighter_than_the_clip_is_delivered_by_the_nmpc_only() -> None:
    clipped, clipped_steer, _, _ = push_run("sampling", {"push_steer": 0.17})
    nmpc, nmpc_steer, events, log = push_run("pushing-nmpc", {"mu": SIM_MU})
    assert clipped > 2 * GOAL_TOLERANCE  # held to 1.69 m, it ends ~35 cm wide of the goal
    assert clipped_steer <= 0.17 + 1e-9
    assert nmpc < 0.02  # the NMPC turns as the plan needs and delivers the block
    assert "lost" not in events
    stable = math.atan(0.29 / (0.41 / SIM_MU))  # the centred stable limit at mu 0.3: 0.209 rad
    assert 0.19 < nmpc_steer <= stable + 1e-3
    assert bumper_slip(log) < 0.005  # it stays inside the cone: the block sticks
    # Told a lower friction than the simulator's, it keeps to that cone and misses, as the clip does.
    cautious, cautious_steer, _, _ = push_run("pushing-nmpc", {"mu": 0.25})
    assert cautious > GOAL_TOLERANCE and cautious_steer <= math.atan(0.29 / (0.41 / 0.25)) + 1e-3


def _log(offsets: list[float], contact: list[int]) -> TrialLog:
    """A one-robot, one-block log: the car at the origin facing +x, the block at lateral offset offsets[k]."""
    k = len(offsets)
    poses = np.zeros((k, 1, 3))
    blocks = np.array([[[0.41, e, 0.0]] for e in offsets])
    return TrialLog(
        robots=("car1",),
        times=np.arange(k - 1) * 0.02,
        poses=poses[:-1],
        commands=np.zeros((k - 1, 1, 2)),
        solve_ms=np.zeros((k - 1, 1)),
        final_poses=poses[-1],
        statuses=[{}],
        block_poses=blocks[:-1],
        block_contact=np.array(contact[:-1])[:, None],
        final_block_poses=blocks[-1],
        end_time=(k - 1) * 0.02,
        end_reason="finished",
        final_block_contact=np.array(contact[-1:]),
    )


def test_bumper_slip_is_the_largest_offset_change_within_one_contact() -> None:
    # contact 1: 0.02 -> 0.05 -> 0.04 (slip 0.03); free; contact 2 starts at 0.10 -> 0.08 (slip 0.02)
    log = _log([0.02, 0.05, 0.04, 0.3, 0.10, 0.08], [0, 0, 0, -1, 0, 0])
    assert bumper_slip(log) == pytest.approx(0.03, abs=1e-12)
    assert bumper_slip(_log([0.1, 0.2], [-1, -1])) == 0.0  # never pushed
    # The offset is measured in the car's frame: the same block turned with the car slips nothing.
    turned = _log([0.0, 0.0], [0, 0])
    assert bumper_slip(turned) == 0.0


def _run(
    controller: str, seed: int, success: bool, errors: list[float], slip: float, ms: list[float]
) -> PushTrialRecord:
    return PushTrialRecord(
        scenario="S",
        controller=controller,
        sim="kinematic",
        sim_mu=0.2,
        assumed_mu=0.25,
        clip=None,
        plan_steer=0.17,
        seed=seed,
        success=success,
        failure_reason=None if success else "block_missed",
        block_errors_m=errors,
        slip_max_m=slip,
        blocks_lost=0,
        makespan_s=20.0 + seed if success else None,
        solve_ms_median=float(np.median(ms)),
        solve_ms_p95=max(ms),
        solve_ms_push_median=None,
        solve_ms=ms,
    )


def test_summary_pools_seeds() -> None:
    runs = [
        _run("pushing-nmpc", 0, True, [0.01, 0.03], 0.002, [2.0, 4.0]),
        _run("pushing-nmpc", 1, False, [0.2], 0.1, [6.0]),
    ]
    row = summarize(runs)
    assert row["success_rate"] == 0.5 and row["successes"] == 1 and row["seeds"] == 2
    assert row["block_error_mean_m"] == pytest.approx(0.08) and row["block_error_max_m"] == pytest.approx(0.2)
    assert row["slip_max_m"] == pytest.approx(0.1)
    assert row["makespan_mean_s"] == pytest.approx(20.0)  # successful trials only
    assert row["solve_ms_median"] == pytest.approx(4.0)
    assert row["failures"] == {"block_missed": 1}
    assert row["assumed_mu"] == 0.25 and row["clip_rad"] is None


def test_controller_options_are_checked() -> None:
    plan, _, _ = tight_push()
    assert make_controller("pushing-nmpc", plan, None, {"mu": 0.4}).mu == 0.4  # type: ignore[arg-type, attr-defined]
    fast = make_controller("pushing-nmpc", plan, None, {"stable_set": "speed-aware", "floor_mu": 0.5})  # type: ignore[arg-type]
    assert (fast.stable_set, fast.floor_mu) == ("speed-aware", 0.5)  # type: ignore[attr-defined]
    sampling = make_controller("sampling", plan, {"a_cte": 100.0}, {"push_steer": 0.1})  # type: ignore[arg-type]
    assert sampling.params.push_steer == 0.1 and sampling.params.a_cte == 100.0  # type: ignore[attr-defined]
    for name, options, field in [
        ("nmpc", {"mu": 0.3}, "options.mu"),
        ("pushing-nmpc", {"mu": -1.0}, "options.mu"),
        ("pushing-nmpc", {"offset": "left"}, "options.offset"),
        ("pushing-nmpc", {"stable_set": "fast"}, "options.stable_set"),
        ("pushing-nmpc", {"floor_mu": 0.0}, "options.floor_mu"),
        ("sampling", {"push_steer": 2.0}, "options.push_steer"),
        ("sampling", {"push_steer": "x"}, "options.push_steer"),
        ("nmpc", {"d_safe": 0.0}, "options.d_safe"),
        ("nmpc", {"collision": "no"}, "options.collision"),
    ]:
        with pytest.raises(FieldError) as info:
            make_controller(name, plan, None, options)  # type: ignore[arg-type]
        assert info.value.field == field


def test_a_trial_is_keyed_by_what_its_controller_is_told() -> None:
    """A cell's config hash (with scenario, system, plant and seed: a trial's key in the store) covers what its
    controller is told, not the rest."""
    from experiments.studies.push_compare import cells, controller_options

    def key(
        controller: str, sim_mu: float = 0.2, assumed_mu: float = 0.25, clip: float | None = None, **kw: Any
    ) -> str:
        (cell,) = cells([controller], [sim_mu], assumed_mu, clip, 0.17, **kw)
        return cell.config("S", "kinematic", 1).config_hash

    # The sampling MPC is not told the assumed mu (nor the NMPC the clip): its trial is the same at any value.
    sampling = key("sampling")
    assert sampling == key("sampling", assumed_mu=0.4, avoidance=False, d_safe=0.4)
    assert sampling != key("sampling", clip=0.15)
    assert sampling != key("sampling", sim_mu=0.25)  # the simulator's friction tells every trial apart
    nmpc = key("pushing-nmpc")
    assert nmpc == key("pushing-nmpc", clip=0.15)
    assert nmpc != key("pushing-nmpc", assumed_mu=0.3)
    assert nmpc != key("pushing-nmpc", avoidance=False)
    assert nmpc != key("pushing-nmpc", d_safe=0.4)
    assert nmpc != sampling  # the controller is in the overrides
    assert controller_options("pushing-nmpc", 0.3, 0.15, True, 0.4) == {"mu": 0.3, "d_safe": 0.4}
    assert controller_options("nmpc", 0.3, None, False, None) == {"collision": False}
    assert controller_options("sampling", 0.3, 0.15, False, 0.4) == {"push_steer": 0.15}


def test_the_sampling_clip_binds_only_while_pushing() -> None:
    from pushr.control.base import Observation

    car = CarParams(steer_push=0.3)
    plan = plan_from_arcs((0.0, 0.0, 0.0), [(1.0, 0.0, "approach"), (2.0, 1.0 / 1.2, "push")], car=car)
    controller = make_controller("sampling", plan, None, {"push_steer": 0.12})
    none = np.zeros((0, 3)), np.zeros((0, 2))
    controller(Observation(0.0, np.zeros(3), 0.0, *none))
    assert controller.diagnostics.extra["steer_limit"] == pytest.approx(car.steer_max)  # approach: the car's
    on_arc = plan.poses[int(np.searchsorted(plan.times, 4.0))]
    command = controller(Observation(4.0, on_arc, 0.4, *none))
    assert controller.diagnostics.extra["steer_limit"] == pytest.approx(0.12)
    assert abs(command.steer) <= 0.12 + 1e-12


@pytest.mark.slow
def test_compare_push_cli_json_and_resume(cli, tmp_path: Path) -> None:
    runs, db = tmp_path / "runs.jsonl", tmp_path / "r.sqlite"
    args = ("mpc", "compare-push", "S2.a", "--seeds", "1", "--sim-mu", "0.25,0.15", "--runs", str(runs), "--json")
    args += ("--db", str(db))
    result = cli(*args)
    assert result.code == 0, result.err
    rows = json.loads(result.out)
    assert [(r["controller"], r["sim_mu"]) for r in rows] == [
        ("sampling", 0.25),
        ("pushing-nmpc", 0.25),
        ("sampling", 0.15),
        ("pushing-nmpc", 0.15),
    ]
    keys = {
        "controller", "sim_mu", "assumed_mu", "clip_rad", "seeds", "successes", "success_rate", "block_error_mean_m",
        "block_error_max_m", "slip_max_m", "blocks_lost", "makespan_mean_s", "solve_ms_median", "solve_ms_p95",
        "solve_ms_push_median", "failures",
    }  # fmt: skip
    assert keys <= set(rows[0])
    at = {(r["controller"], r["sim_mu"]): r for r in rows}
    # Matched friction: both deliver, with the block sticking.
    for name in ("sampling", "pushing-nmpc"):
        assert at[(name, 0.25)]["successes"] == 1 and at[(name, 0.25)]["slip_max_m"] < 0.02
    # Measured, per call (its size is a benchmark: benchmarks/bench_control.py, BENCHMARKS.md).
    assert at[("pushing-nmpc", 0.25)]["solve_ms_median"] > 0.0
    # mu 0.15 is below both models (the clip's 0.243, the NMPC's 0.25): the paper's turns slide the block.
    for name in ("sampling", "pushing-nmpc"):
        assert at[(name, 0.15)]["successes"] == 0 and at[(name, 0.15)]["slip_max_m"] > 0.05
    assert len(load_runs(runs)) == 4
    from experiments.store import ResultsStore

    with ResultsStore(db) as store:  # the trials are in the store, each with its controller and frictions
        stored = store.rows()
    assert sorted((r["overrides"]["controller"], r["overrides"]["sim_mu"]) for r in stored) == sorted(at)
    assert {r["system"] for r in stored} == {"pushr"} and len({r["config_hash"] for r in stored}) == 4
    # Resumed: every trial is taken from the store, the figures are the same.
    with runs.open("a") as f:
        f.write('{"scenario": "S2.a", "contr')  # a torn last line (interrupted while writing) is ignored
    again = cli(*args)
    assert again.code == 0 and json.loads(again.out) == rows
    with ResultsStore(db) as store:
        assert store.count() == 4 and len(load_runs(runs)) == 4  # nothing ran again


@pytest.mark.parametrize(
    "args, field",
    [
        (("--sim-mu", "0.2,abc"), "--sim-mu"),
        (("--sim-mu", "-0.1"), "--sim-mu"),
        (("--assumed-mu", "0"), "--assumed-mu"),
        (("--seeds", "0"), "--seeds"),
        (("--sim", "mujoco"), "--sim"),
        (("--controllers", "nhttc"), "--controllers"),
        (("--controllers", "foo"), "--controllers"),
        (("--clip", "1.0"), "--clip"),
        (("--d-safe", "-0.1"), "--d-safe"),
        (("--d-safe", "0.4", "--trust-plan"), "--d-safe"),
    ],
)
def test_compare_push_bad_input_is_one_line_exit_2(cli, args: tuple[str, ...], field: str) -> None:
    result = cli("mpc", "compare-push", "S2.a", *args)
    assert result.code == 2
    assert len(result.err.strip().splitlines()) == 1 and field in result.err, result.err


def test_compare_push_keeps_the_documented_d_safe_by_default(cli, monkeypatch: pytest.MonkeyPatch) -> None:
    """The NMPCs keep 0.4 m between body centres unless told otherwise (docs/mpc.md: their own 0.6 m fails
    S4.b, 1/10); --d-safe overrides it, --trust-plan drops the constraints (no distance)."""
    seen: list[float | None] = []

    def fake_compare_push(*args: Any, **kwargs: Any) -> tuple[list[dict[str, Any]], list[Any]]:
        seen.append(kwargs["d_safe"])
        raise KeyboardInterrupt  # stop before any trial: only the options matter here

    monkeypatch.setattr("experiments.studies.push_compare.compare_push", fake_compare_push)
    for extra in ((), ("--d-safe", "0.5"), ("--trust-plan",)):
        assert cli("mpc", "compare-push", "S2.a", "--no-progress", *extra).code == 130
    assert seen == [0.4, 0.5, None]
    assert "default 0.4 m" in " ".join(cli("mpc", "compare-push", "--help").out.split())


@pytest.mark.slow
def test_the_default_d_safe_delivers_s4b_where_the_controllers_own_fails(cli, tmp_path: Path) -> None:
    """docs/mpc.md: on S4.b the pushing NMPC at d_safe 0.6 m swerves off its plan (1/10); at 0.4 m 10/10."""
    base = ("mpc", "compare-push", "S4.b", "--controllers", "pushing-nmpc", "--seeds", "1", "--json", "--no-progress")
    base += ("--db", str(tmp_path / "r.sqlite"))
    default = cli(*base)
    assert default.code == 0, default.err
    (row,) = json.loads(default.out)
    assert row["d_safe_m"] == 0.4 and row["successes"] == 1
    own = cli(*base, "--d-safe", "0.6")  # the controllers' own distance, compare-push's default before
    assert own.code == 0, own.err
    (row,) = json.loads(own.out)
    assert row["d_safe_m"] == 0.6 and row["successes"] == 0
