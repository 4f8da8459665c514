"""The public Python API (pushr.api, re-exported lazily by ``pushr``): the CLI's twin, typed results, errors on
its keywords."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pushr
import pushr.api
import pushr.trial.run
from experiments.store import COLUMNS
from pushing_mechanics.limits import steering_limit
from pushr.metrics.trial_log import COLUMNS as LOG_COLUMNS
from pushr.metrics.trial_log import read_trial_log
from pushr.util.errors import FieldError

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TINY: dict[str, Any] = {  # one trial: PuSHR on S2.a, seed 0
    "format": "pushr-experiment/1",
    "name": "api-tiny",
    "systems": ["pushr"],
    "scenarios": ["S2.a"],
    "plant": "kinematic",
    "trials": 1,
    "overrides": {"recovery": False},
}


def _python(code: str) -> str:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return proc.stdout.strip()


def test_import_pushr_loads_nothing_of_the_api_until_a_name_is_used() -> None:
    loaded = _python(
        "import sys, pushr\n"
        "print(sorted(m for m in ('pushr.api', 'numpy', 'pandas', 'matplotlib') if m in sys.modules))\n"
        "pushr.load_scenario\n"
        "print('pushr.api' in sys.modules)"
    )
    assert loaded.splitlines() == ["[]", "True"]
    # the command line's parser (pushr --help) does not load it either
    assert (
        _python(
            "import sys; from pushr.cli.main import build_parser; build_parser(); print('pushr.api' in sys.modules)"
        )
        == "False"
    )


def test_every_public_name_is_the_api_s_and_nothing_else_is_made_up() -> None:
    assert set(pushr.__all__) - {"__version__"} == set(pushr.api.__all__)
    for name in pushr.api.__all__:
        assert getattr(pushr, name) is getattr(pushr.api, name), name
        assert name in dir(pushr)
        assert getattr(pushr.api, name).__doc__, f"{name} has no docstring"
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        pushr.nope  # noqa: B018
    assert pushr.__version__ == "0.1.0"


def test_scenarios_as_the_cli_lists_and_validates_them(cli) -> None:
    listed = pushr.list_scenarios()
    assert [i.to_dict() for i in listed] == json.loads(cli("scenario", "list", "--json").out)
    assert (listed[-1].name, listed[-1].robots, listed[-1].blocks) == ("S4.c", 4, 3)
    checked = pushr.validate_scenario("S4.c")
    assert checked.to_dict() == json.loads(cli("scenario", "validate", "S4.c", "--json").out)
    assert cli("scenario", "validate", "S4.c").out.strip() == f"valid: {checked.summary}"
    assert pushr.load_scenario(checked.scenario) is checked.scenario  # a scenario passes through
    with pytest.raises(FieldError, match="^SCENARIO: no built-in scenario or file named 'nope'"):
        pushr.load_scenario("nope")


def test_draw_scenario_writes_the_picture_and_names_path_when_it_cannot(tmp_path: Path) -> None:
    fig = pushr.draw_scenario("S2.a", tmp_path / "s.png")
    assert (tmp_path / "s.png").read_bytes().startswith(PNG_MAGIC) and fig.axes
    with pytest.raises(FieldError, match=r"^path: unsupported picture format '\.xyz'") as bad:
        pushr.draw_scenario("S2.a", tmp_path / "s.xyz")
    assert "\n" not in str(bad.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.png"]


def test_assign_is_the_cli_s_assignment(cli) -> None:
    result = pushr.assign("S3.c", method="manual")
    printed = json.loads(cli("assign", "S3.c", "--method", "manual", "--json").out)
    mine = result.to_dict()
    for key in ("assignment", "cost", "rounds", "method", "cost_model", "w", "cell", "ranking"):
        assert mine[key] == printed[key], key
    assert sorted(b for blocks in result.assignment.values() for b in blocks) == [
        "block1",
        "block2",
        "block3",
        "block4",
    ]
    with pytest.raises(FieldError, match="^time_limit: must be > 0 s, got 0$"):
        pushr.assign("S2.a", time_limit=0)
    with pytest.raises(FieldError, match="^mu: friction coefficient must be a finite number > 0, got -1$"):
        pushr.assign("S2.a", cost="kinematic", mu=-1)


def test_plan_save_and_check(tmp_path: Path, cli) -> None:
    planned = pushr.plan("S2.a", mu=0.3)
    assert planned.assignment == {"car1": ["block1"], "car2": ["block2"]}
    assert planned.statistics["assignment_method"] == "ecbs-ta" and planned.makespan_s > 10.0
    assert planned.to_dict()["scenario"] == "S2.a" and planned.to_dict()["makespan_s"] == planned.makespan_s
    planned.save(tmp_path / "plan.json")
    by_path, by_object = pushr.check_plan(tmp_path / "plan.json"), pushr.check_plan(planned)
    assert by_path.valid and by_object.valid and by_path.to_dict() == {"valid": True, "violations": []}
    assert json.loads(cli("plan", "check", str(tmp_path / "plan.json"), "--json").out)["valid"] is True
    assert pushr.load_plan(tmp_path / "plan.json").robot_ids == ("car1", "car2")
    # a state moved 1 m sideways: the checker finds the jump, the CLI reports the same violations
    document = json.loads((tmp_path / "plan.json").read_text())
    document["robots"]["car1"]["states"][5]["y"] += 1.0
    (tmp_path / "moved.json").write_text(json.dumps(document))
    moved = pushr.check_plan(document)
    assert not moved.valid and "kinematics" in {v.kind for v in moved.violations}
    assert moved.summary().splitlines()[0].startswith(moved.violations[0].kind)
    printed = json.loads(cli("plan", "check", str(tmp_path / "moved.json"), "--json").out)
    assert printed == {"plan": str(tmp_path / "moved.json"), **moved.to_dict()}
    with pytest.raises(FieldError, match=r"^steer_push: must be in \(0, 1.5\) rad, got 2$"):
        pushr.plan("S2.a", steer_push=2.0)
    with pytest.raises(FieldError, match="^steer_push: give mu or steer_push, not both$"):
        pushr.plan("S2.a", mu=0.3, steer_push=0.2)
    with pytest.raises(FieldError, match="^assignment: scenario 'S4.c' has no fixed assignment"):
        pushr.plan("S4.c", "fixed")


def test_a_trial_s_log_metrics_and_json(tmp_path: Path, cli, monkeypatch: pytest.MonkeyPatch) -> None:
    run = pushr.run_trial("S2.b", seed=1)
    metrics = run.metrics
    assert run.success is True and metrics["success"] is True and metrics["seed"] == 1
    assert set(metrics["block_errors_m"]) == {"block1", "block2"} and max(metrics["block_errors_m"].values()) < 0.1
    assert json.loads(run.to_json()) == metrics
    # the CLI prints the same record (and its outputs); the trial is seeded, so the same numbers
    printed = json.loads(cli("run", "S2.b", "--seed", "1", "--json").out)
    assert set(printed) == set(metrics) | {"outputs"}
    for key in ("success", "makespan_s", "min_distance_m", "block_errors_m", "tracking_error_m", "assignment"):
        assert printed[key] == metrics[key], key
    # .log: the table --log writes, one row per period and entity (and repair)
    log = run.log
    assert list(log.columns) == list(LOG_COLUMNS)
    trace = run.result.log
    assert trace is not None
    states = log[log["entity"] != "repair"]
    assert len(states) == (len(trace.times) + 1) * 4 and set(states["id"]) == {"car1", "car2", "block1", "block2"}
    final = states[states["t"] == states["t"].iloc[-1]]
    np.testing.assert_allclose(final[final["entity"] == "block"][["x", "y", "yaw"]], trace.final_block_poses)
    assert set(states["contact"]) == {"", "car1", "car2"}
    written = read_trial_log(run.write_log(tmp_path / "log.parquet"))
    assert written.equals(log)
    assert run.write_picture(tmp_path / "t.png").read_bytes().startswith(PNG_MAGIC)

    def never(*_a: Any, **_k: Any) -> None:
        raise AssertionError("the trial ran despite bad input")

    monkeypatch.setattr(pushr.trial.run, "run_trial", never)
    for kwargs, message in [
        ({"time_limit": 0.0}, "time_limit: must be > 0 s, got 0"),
        ({"seed": -1}, "seed: must be >= 0, got -1"),
        ({"mu": -0.2}, "mu: must be > 0, got -0.2"),
        ({"sim": "nope"}, "sim: unknown simulator 'nope'"),
        ({"controller": "nope"}, "controller: unknown controller 'nope'"),
        ({"options": {"mu": 0.3}}, "options: 'mu' is not an option of controller 'sampling'"),
        ({"faults": ["stop:robot=car9"]}, "faults: stop.robot: no robot 'car9' in the scenario"),
        ({"gui": True}, "gui: only with --sim pybullet"),
        ({"assignment": "nope"}, "assignment: unknown assignment 'nope'"),
    ]:
        with pytest.raises(FieldError) as bad:
            pushr.run_trial("S2.b", **kwargs)
        assert str(bad.value).startswith(message) and "\n" not in str(bad.value), (kwargs, str(bad.value))
    with pytest.raises(FieldError, match="^system: unknown system 'nope'"):
        pushr.trial_setup("S2.b", "nope")
    alone = pushr.trial_setup("S2.b", faults="stop:robot=car1,at=2").config.faults  # one fault, not its letters
    assert [(f.kind, f.get("robot"), f.get("at")) for f in alone] == [("stop", "car1", 2.0)]


def test_a_trial_that_never_ran_has_an_empty_log() -> None:
    setup = pushr.trial_setup("S2.a", time_limit=5.0)
    assert setup.config.time_limit == 5.0 and setup.system.name == "pushr"
    from pushr.metrics.evaluate import never_ran

    scenario = setup.scenario
    result = pushr.trial.run.TrialResult(
        scenario=scenario.name,
        system="pushr",
        sim="kinematic",
        seed=0,
        **never_ran(scenario.blocks, "planning_failed", "no plan").as_dict(),
        planning_s=0.1,
        wall_s=0.1,
        perturbed=scenario,
        assignment={},
    )
    run = pushr.TrialRun(result)
    assert run.success is False and run.metrics["failure_reason"] == "planning_failed"
    assert list(run.log.columns) == list(LOG_COLUMNS) and len(run.log) == 0


def test_an_experiment_into_a_store_read_back_and_tabled(tmp_path: Path, cli) -> None:
    db = tmp_path / "results.sqlite"
    rows: list[dict[str, Any]] = []
    summary = pushr.run_experiment(TINY, db, workers=1, on_row=rows.append)
    assert (summary.total, summary.ran, summary.already_done) == (1, 1, 0) and len(rows) == 1
    again = pushr.run_experiment(TINY, db, workers=1, systems="pushr")  # a name alone: a list of one
    assert (again.ran, again.already_done) == (0, 1)  # resumed: nothing run twice
    frame = pushr.read_results(db)
    assert list(frame.columns) == list(COLUMNS) and len(frame) == 1
    trial = frame.iloc[0]
    assert (trial["system"], trial["scenario"], trial["seed"]) == ("pushr", "S2.a", 0)
    assert bool(trial["success"]) is rows[0]["success"] and trial["makespan_s"] == rows[0]["makespan_s"]
    assert set(trial["block_errors_m"]) == {"block1", "block2"}
    assert len(pushr.read_results(db, where={"recovery": False})) == 1
    assert len(pushr.read_results(db, config=TINY)) == 1
    tables = pushr.experiment_tables(db)
    assert tables.records == json.loads(cli("experiment", "tables", "--db", str(db), "--json").out)
    assert tables.render("csv") == cli("experiment", "tables", "--db", str(db), "--format", "csv").out
    assert tables.records[0]["trials"] == 1 and tables.frame()["success_rate"].iloc[0] == float(trial["success"])
    swept = pushr.experiment_tables(db, sweep=True)
    assert swept.sweep and swept.records == json.loads(
        cli("experiment", "tables", "--db", str(db), "--sweep", "--json").out
    )
    for call, message in [
        (lambda: pushr.read_results(tmp_path / "none.sqlite"), "db: no such database"),
        (lambda: pushr.read_results(db, where={"sim_mu": 0.1}), "where: no trials in"),
        (lambda: pushr.read_results(db, where={"nope": 1}), "where: unknown field 'nope'"),
        (lambda: pushr.read_results(db, config_hash="zz"), "config_hash: expected hex digits"),
        (lambda: pushr.run_experiment(TINY, db, workers=0), "workers: must be >= 1, got 0"),
        (lambda: pushr.run_experiment(TINY, db, systems=["gp"]), "systems: gp not in config 'api-tiny'"),
        (lambda: pushr.run_experiment(TINY, db, backend="nope"), "backend: unknown backend 'nope'"),
        (lambda: pushr.run_experiment({**TINY, "trials": 0}, db), "trials: must be >= 1, got 0"),
        (lambda: pushr.experiment_tables(db).render("html"), "format: unknown format 'html'"),
        (lambda: pushr.experiment_tables(db, sweep=["nope"]), "sweep: unknown field 'nope'"),
    ]:
        with pytest.raises(FieldError) as bad:
            call()
        assert str(bad.value).startswith(message), str(bad.value)
    assert len(pushr.read_results(db)) == 1  # nothing else stored


def test_figures_from_a_store(tmp_path: Path) -> None:
    made = pushr.figures(tmp_path / "figs", ["pushing"], mu=0.3, dpi=40)
    assert [o.name for o in made] == ["pushing"] and made[0].skipped is None
    assert [Path(f).name for f in made[0].files] == ["pushing.png", "pushing.pdf"]
    assert Path(made[0].files[0]).read_bytes().startswith(PNG_MAGIC)
    for kwargs, message in [
        ({"only": ["nope"]}, "only: unknown figure 'nope'"),
        ({"only": ["tables"]}, "db: figure 'tables' needs a results database"),
        ({"where": {"sim_mu": 0.1}}, "where: chooses trials of --db"),
        ({"dpi": 5}, "dpi: must be within 10..1200, got 5"),
        ({"mu": -1.0}, "mu: must be a number > 0"),
    ]:
        with pytest.raises(FieldError) as bad:
            pushr.figures(tmp_path / "none", **kwargs)
        assert str(bad.value).startswith(message), str(bad.value)
    assert not (tmp_path / "none").exists()


def test_the_steering_limit_and_its_sweep(tmp_path: Path, cli) -> None:
    derived = pushr.derive_limit(0.25)
    # the simulator's default friction: the ellipsoid model's 1.64 m radius (docs/pushing.md)
    assert math.isclose(derived.ellipsoid.r_min_m, 1.64, abs_tol=0.005)
    assert derived.ellipsoid == steering_limit(0.25, derived.geometry)
    assert derived.stable.r_min_m > derived.ellipsoid.r_min_m  # STABLE is conservative below mu 1
    assert derived.rows() == json.loads(cli("mechanics", "derive", "--mu", "0.25", "--json").out)
    fast = pushr.derive_limit(0.3, speed=0.4, model="ellipsoid")
    assert fast.speed_aware is not None and fast.speed_aware.r_min_m > fast.ellipsoid.r_min_m  # wider at speed
    with pytest.raises(FieldError, match="^model: the stable limit was not derived"):
        fast.stable  # noqa: B018
    steep = pushr.derive_limit(0.9)
    assert [w.field for w in steep.warnings["ellipsoid"]] == ["steer_max"]  # the car's limit binds
    assert steep.ellipsoid.usable_steer_rad == pytest.approx(steep.geometry.steer_max)

    mu = np.round(np.arange(0.1, 0.91, 0.1), 2)
    sweep = pushr.sweep_limits(mu)
    frame = sweep.frame
    assert len(sweep) == 9 and list(frame["mu"]) == list(mu)
    assert (np.diff(frame["stable_r_min_m"]) < 0).all()  # more friction, tighter turns
    assert frame["ellipsoid_r_min_m"].iloc[1] == pytest.approx(pushr.derive_limit(0.2).ellipsoid.r_min_m)
    sweep.write_csv(tmp_path / "api.csv")
    cli("mechanics", "sweep", "--mu", "0.1:0.9:0.1", "--csv", str(tmp_path / "cli.csv"))
    assert (tmp_path / "api.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    speeds = pushr.sweep_limits([0.2, 0.3], speed=[0.1, 0.4])
    assert len(speeds) == 4 and list(speeds.columns["speed_m_s"]) == [0.1, 0.4, 0.1, 0.4]
    assert speeds.figure().axes
    for call, message in [
        (lambda: pushr.derive_limit(0.3, block_size=0.5), "block_size: the 0.5 m block is wider than"),
        (lambda: pushr.derive_limit(0.3, offset=0.2), "offset: |0.2| m is beyond half the block"),
        (lambda: pushr.derive_limit(-1.0), "mu: friction coefficient must be a finite number > 0, got -1"),
        (lambda: pushr.derive_limit(0.3, floor_mu=0.2), "floor_mu: is used only with --speed"),
        (lambda: pushr.derive_limit(0.3, model="stable", speed=0.4), "speed: the speed-aware limit is derived"),
        (lambda: pushr.sweep_limits([0.3, math.nan]), "mu: friction coefficient must be a finite number > 0"),
        (lambda: pushr.sweep_limits([]), "mu: expected one friction value or a non-empty list"),
        (lambda: pushr.pusher_geometry(pressure="nope"), "pressure: unknown distribution 'nope'"),
    ]:
        with pytest.raises(FieldError) as bad:
            call()
        assert str(bad.value).startswith(message), str(bad.value)


MYPY_FILES = [
    "pushr/__init__.py",
    "pushr/api",
    *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "examples").glob("*.py")),
]


def _mypy_strict(*files: str) -> subprocess.CompletedProcess[str]:
    # --follow-imports=silent: the modules below the API are checked, their findings not reported (they are
    # checked by the repo's own mypy config, tests/test_static.py); only the public surface must be strict
    return subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--follow-imports=silent", "--no-error-summary", *files],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )


def test_the_public_surface_and_the_examples_pass_mypy_strict() -> None:
    pytest.importorskip("mypy")
    proc = _mypy_strict(*MYPY_FILES)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_strict_catches_a_misuse_of_the_api(tmp_path: Path) -> None:
    pytest.importorskip("mypy")
    misuse = tmp_path / "misuse.py"
    misuse.write_text(
        "import pushr\n"
        "radius: str = pushr.derive_limit(0.3).ellipsoid.r_min_m\n"  # a float
        "run = pushr.run_trial('S2.a', seed='0')\n"  # seed is an int
        "print(run.metrics['success'], radius)\n"
    )
    proc = _mypy_strict("pushr/__init__.py", "pushr/api", str(misuse))
    assert proc.returncode == 1
    found = [line for line in proc.stdout.splitlines() if "misuse.py:" in line]
    assert len(found) == 2, proc.stdout
    assert "misuse.py:2: error" in found[0] and "[assignment]" in found[0]
    assert "misuse.py:3: error" in found[1] and "[arg-type]" in found[1]
