"""The sixth system in the ablation configs, cases with their own plant, the ``grid`` of cases, and the robustness
study's configs: the stores written before keep resuming (same config hashes, same trial keys)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from experiments import runner
from experiments.config import ConfigError, Overrides, load_config, parse_config
from experiments.runner import run_experiments, trial_config
from pushr.cli.main import main
from pushr.models.push_steering import usable_push_steer

from .store_helpers import BASE_ROW

DOC: dict[str, Any] = {
    "format": "pushr-experiment/1", "name": "x", "systems": ["pushr"], "scenarios": ["S2.a"],
    "plant": "kinematic", "trials": 1,
}  # fmt: skip
PAPER_FIVE = ("lc", "ta-lc", "gp", "gp-ca", "pushr")
# The hashes of the built-in configs before grids and case plants existed (pushr at the commit this branch left).
FAULTS_HASHES = (
    "d4cf0573c03ca5ad", "e4aa27af1eefbccb", "4032a3dce922f791", "2364f490712eab57", "d85c53daaac4d565",
    "34de8c83cf9dc51c", "32c0af696976a492", "b6cab8d8ba28aaf9", "3dedcaccfcf1107f", "47262b93ccc5afe2",
)  # fmt: skip


def test_the_built_in_configs_keep_their_hashes_and_the_paper_systems_their_trials() -> None:
    for name in ("ablation", "ablation-quick"):
        config = load_config(name)
        assert config.systems == (*PAPER_FIVE, "pushr-nmpc") and config.config_hashes == ("42ee215548a9e0dc",)
        five = replace(config, systems=PAPER_FIVE)  # the config as it was
        assert [s for s in config.trial_specs() if s.system != "pushr-nmpc"] == five.trial_specs()
    assert load_config("faults").config_hashes == FAULTS_HASHES
    assert parse_config(DOC | {"systems": ["pushr", "pushr-nmpc"]}).config_hash == parse_config(DOC).config_hash


def test_adding_pushr_nmpc_runs_only_its_trials_on_a_store_of_the_five(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A store holding the five systems' S4.a seed-0 trials under the ablation's hash: the six-system config finds
    them done and sends only pushr-nmpc's trial to the workers."""
    from experiments.store import ResultsStore

    config = load_config("ablation-quick").subset(scenarios=["S4.a"])
    db = tmp_path / "r.sqlite"
    with ResultsStore(db) as store:
        for spec in config.trial_specs(1):
            if spec.system != "pushr-nmpc":
                row = {"config_hash": spec.config_hash, "scenario": spec.scenario, "system": spec.system}
                row |= {"plant": spec.plant, "seed": spec.seed, "success": True, "failure_reason": None}
                row |= {"makespan_s": 21.0, "min_distance_m": 0.7, "overrides": spec.overrides.as_dict()}
                store.add(BASE_ROW | row)
    sent: list[list[Any]] = []

    def local(groups: list[list[Any]], workers: int) -> Any:  # the workers' stream, running nothing
        sent.extend(groups)
        yield from ()

    monkeypatch.setattr(runner, "_local", local)
    summary = run_experiments([config], str(db), trials=1, workers=1, progress=False)
    assert (summary.total, summary.already_done, summary.ran) == (6, 5, 0)
    assert [[s.key for s in g] for g in sent] == [[("42ee215548a9e0dc", "S4.a", "pushr-nmpc", "kinematic", 0)]]


def test_a_grid_is_the_cases_it_stands_for() -> None:
    grid = parse_config(
        DOC
        | {
            "overrides": {"planner_mu": 0.25, "recovery": False},
            "grid": {"plant": ["kinematic", "pybullet"], "sim_mu": [0.15, 0.6]},
            "trials": 2,
        }
    )
    names = [c.name for c in grid.cases]
    assert names == [
        "plant=kinematic,sim_mu=0.15",
        "plant=kinematic,sim_mu=0.6",
        "plant=pybullet,sim_mu=0.15",
        "plant=pybullet,sim_mu=0.6",
    ]
    assert grid.grid == ("plant", "sim_mu")
    listed = parse_config(
        DOC
        | {
            "overrides": {"planner_mu": 0.25, "recovery": False},
            "cases": [
                {"name": n, "plant": n.split(",")[0][6:], "overrides": {"sim_mu": float(n.split("=")[-1])}}
                for n in names
            ],
            "trials": 2,
        }
    )
    assert grid.config_hashes == listed.config_hashes and len(set(grid.config_hashes)) == 4
    assert grid.trial_specs() == listed.trial_specs()
    # each case is the config its settings patch to
    alone = parse_config(
        DOC | {"plant": "pybullet", "overrides": {"planner_mu": 0.25, "sim_mu": 0.6, "recovery": False}}
    )
    assert grid.config_hashes[3] == alone.config_hash
    specs = grid.trial_specs()
    assert [(s.seed, s.plant, s.overrides.sim_mu) for s in specs[:4]] == [
        (0, "kinematic", 0.15),
        (0, "kinematic", 0.6),
        (0, "pybullet", 0.15),
        (0, "pybullet", 0.6),
    ]
    trial = trial_config(specs[2])
    assert trial.sim == "pybullet" and trial.block_physics is not None and trial.block_physics.mu == 0.15
    # a grid times cases: every case at every point; the plant may come from the case
    both = parse_config(
        DOC
        | {
            "cases": [{"name": "a"}, {"name": "b", "plant": "pybullet", "overrides": {"noise_scale": 0}}],
            "grid": {"delay_steps": [1, 3]},
        }
    )
    assert [(c.name, c.plant, c.overrides.delay_steps, c.overrides.noise_scale) for c in both.cases] == [
        ("a,delay_steps=1", "kinematic", 1, 1.0),
        ("a,delay_steps=3", "kinematic", 3, 1.0),
        ("b,delay_steps=1", "pybullet", 1, 0.0),
        ("b,delay_steps=3", "pybullet", 3, 0.0),
    ]
    # the config's plant may be left out when every case sets its own
    no_plant = {k: v for k, v in DOC.items() if k != "plant"}
    assert parse_config(no_plant | {"grid": {"plant": ["pybullet"]}}).trial_specs()[0].plant == "pybullet"


def test_the_robustness_configs() -> None:
    full, quick = load_config("robustness"), load_config("robustness-quick")
    assert full.systems == quick.systems == ("pushr", "pushr-nmpc", "gp")
    assert full.scenarios == ("S3.c", "S4.a", "S4.b") and full.trials == 20 and quick.trials == 3
    assert len(full.cases) == 2 * 2 * 6 and len(full.trial_specs()) == 3 * 3 * 24 * 20 == 4320
    assert len(set(full.config_hashes)) == 24 and len(quick.trial_specs()) == 3 * 2 * 12 * 3
    assert {s.key for s in quick.trial_specs()} <= {s.key for s in full.trial_specs()}  # a full run resumes it
    settings = {(s.plant, s.overrides.delay_steps, s.overrides.sim_mu) for s in full.trial_specs()}
    assert settings == {
        (p, d, mu) for p in ("kinematic", "pybullet") for d in (1, 3) for mu in (0.15, 0.2, 0.25, 0.3, 0.45, 0.6)
    }
    spec = full.trial_specs()[0]
    assert spec.overrides == Overrides(sim_mu=0.15, planner_mu=0.25, delay_steps=1, recovery=False)
    trial = trial_config(spec)  # the planner's pushing limit derived for mu 0.25; the NMPC's mu is its default
    assert trial.planner.steer_push == pytest.approx(usable_push_steer(0.25, trial.planner.car))
    assert trial.controller_options is None and trial.delay_steps == 1 and not trial.recovery


def test_the_speed_aware_study_pairs_with_the_robustness_studys_pybullet_nmpc_trials() -> None:
    speed_aware, full = load_config("robustness-speed-aware"), load_config("robustness")
    mine = speed_aware.trial_specs()
    theirs = [s for s in full.trial_specs() if s.system == "pushr-nmpc" and s.plant == "pybullet"]
    assert len(mine) == len(theirs) == 3 * 2 * 6 * 20
    pair = {(s.scenario, s.seed, s.overrides.delay_steps, s.overrides.sim_mu) for s in theirs}
    assert {(s.scenario, s.seed, s.overrides.delay_steps, s.overrides.sim_mu) for s in mine} == pair
    assert not set(speed_aware.config_hashes) & set(full.config_hashes)  # its own trials, in the same store
    trial = trial_config(mine[0])
    assert trial.controller_options == {"stable_set": "speed-aware"} and not trial.recovery


def test_the_speed_aware_plans_study_gives_both_stable_sets_the_same_plans_made_for_the_speed_aware_one() -> None:
    from pushing_mechanics import speed_aware_limit

    study = load_config("robustness-speed-aware-plans")
    specs = study.trial_specs()
    assert len(specs) == 2 * 3 * 3 * 5 and {s.system for s in specs} == {"pushr-nmpc"}
    by_set: dict[str, set[tuple[str, int, float]]] = {}
    for s in specs:
        assert s.plant == "pybullet" and not s.overrides.recovery and s.overrides.delay_steps == 1
        assert s.overrides.controller_options is not None
        by_set.setdefault(s.overrides.controller_options["stable_set"], set()).add(
            (s.scenario, s.seed, s.overrides.sim_mu)
        )
    assert set(by_set) == {"quasistatic", "speed-aware"} and by_set["quasistatic"] == by_set["speed-aware"]
    # The plans' push turns: the speed-aware limit of the assumed mu at the paper's 0.4 m/s (to the 3 decimals
    # the config gives), tighter than the quasistatic one the robustness study plans with.
    trial = trial_config(specs[0])
    assert trial.planner.steer_push == 0.153
    assert speed_aware_limit(0.25, 0.4).steer_max_rad == pytest.approx(0.153, abs=5e-4)
    assert trial.planner.steer_push < usable_push_steer(0.25, trial.planner.car)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"grid": []}, "grid: expected a mapping"),
        ({"grid": {}}, "grid: must not be empty"),
        ({"grid": {"colour": [1]}}, "grid.colour: unknown key"),
        ({"grid": {"sim_mu": 0.2}}, "grid.sim_mu: expected a list"),
        ({"grid": {"sim_mu": []}}, "grid.sim_mu: must list at least one value"),
        ({"grid": {"sim_mu": [0.2, -1]}}, "grid.sim_mu[1]: must be > 0, got -1"),
        ({"grid": {"sim_mu": [0.2, 0.2]}}, "grid.sim_mu[1]: 0.2 is listed twice"),
        ({"grid": {"plant": ["kinematic", "mujoco"]}}, "grid.plant[1]: unknown plant 'mujoco'"),
        ({"grid": {"weights": [{"a_x": 1}]}}, "grid.weights[0].a_x: unknown key"),
        ({"grid": {"sim_mu": [0.2]}, "cases": [{"name": "a", "overrides": {"sim_mu": 0.1}}]}, "grid.sim_mu: is set"),
        ({"cases": [{"name": "a", "plant": "mujoco"}]}, "cases[0].plant: unknown plant 'mujoco'"),
        ({"cases": [{"name": "a"}, {"name": "b", "plant": "kinematic"}]}, "cases[1].overrides: the same settings"),
        ({"plant": None}, "plant: expected"),
    ],
)
def test_bad_grids_and_case_plants_are_one_line_errors(change: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_config(DOC | change)
    assert str(info.value).startswith(message) and "\n" not in str(info.value)
    no_plant = {k: v for k, v in DOC.items() if k != "plant"}
    for doc in (no_plant, no_plant | {"cases": [{"name": "a", "plant": "pybullet"}, {"name": "b"}]}):
        with pytest.raises(ConfigError, match=r"^plant: missing required key"):
            parse_config(doc)


def test_a_bad_grid_on_the_command_line_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, db = tmp_path / "bad.yaml", tmp_path / "r.sqlite"
    path.write_text(json.dumps(DOC | {"grid": {"delay_steps": [1, 2.5]}}))
    assert main(["experiment", "run", str(path), "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "grid.delay_steps[1]:" in err and not db.exists()


def test_the_robustness_grid_shares_plans_in_chunks_of_at_most_max_group() -> None:
    """No swept field reaches the planner: a (scenario, seed)'s pushr and pushr-nmpc trials of all 24 cases share a
    plan (48 trials), sent out as 6 chunks of 8; gp's 24 as 3."""
    from experiments.runner import MAX_GROUP, groups_of, plan_group

    specs = load_config("robustness").trial_specs(1)
    groups = groups_of(specs)
    assert MAX_GROUP == 8 and [len(g) for g in groups] == [8] * (3 * (6 + 3))  # per scenario: 48 + 24 trials
    assert sorted(s.key for g in groups for s in g) == sorted(s.key for s in specs)
    assert [{s.system for s in g} == {"gp"} for g in groups[:9]] == [False] * 6 + [True] * 3
    assert all(len({plan_group(s) for s in g}) == 1 for g in groups)
    first = {s.system for g in groups[:6] for s in g}
    assert first == {"pushr", "pushr-nmpc"} and len({plan_group(s) for g in groups[:6] for s in g}) == 1
