"""Experiment overrides ``faults`` and ``recovery``, and configs with ``cases`` (experiments.config): the hashes of
the stores written before stay, each case is its own config hash and its trials are labelled by its name."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from experiments.config import ConfigError, Overrides, load_config, parse_config
from experiments.runner import run_experiments, trial_config
from experiments.settings import Selection, setting_of
from experiments.store import ResultsStore
from pushr.cli.main import main
from pushr.sim.faults import Fault

DOC: dict[str, Any] = {
    "format": "pushr-experiment/1", "name": "x", "systems": ["pushr"], "scenarios": ["S2.a"],
    "plant": "kinematic", "trials": 1,
}  # fmt: skip


def test_the_paper_configs_keep_their_hash_with_recovery_off_and_the_default_turns_it_on() -> None:
    for name in ("ablation", "ablation-quick"):
        config = load_config(name)
        assert config.config_hash == "42ee215548a9e0dc" and config.overrides.recovery is False
        assert "recovery" not in config.overrides.as_dict() and "faults" not in config.overrides.as_dict()
        assert trial_config(config.trial_specs(1)[0]).recovery is False
    default = parse_config(DOC)
    assert default.overrides.as_dict()["recovery"] is True and default.config_hash != "42ee215548a9e0dc"
    assert trial_config(default.trial_specs()[0]).recovery is True
    # a stored trial that did not record recovery ran without it: the paper's setting, "no overrides"
    row = {"plant": "kinematic", "overrides": load_config("ablation").overrides.as_dict()}
    assert setting_of(row).describe() == "kinematic plant, no overrides"
    on = {"plant": "kinematic", "overrides": default.overrides.as_dict()}
    assert setting_of(on).describe() == "kinematic plant, overrides recovery=True"
    assert Selection.from_flags(where=["recovery=false"]).keeps(row | {"config_hash": "h"})
    assert not Selection.from_flags(where=["recovery=false"]).keeps(on | {"config_hash": "h"})


def test_faults_overrides_are_checked_kept_canonical_and_reach_the_trial() -> None:
    config = parse_config(DOC | {"overrides": {"faults": ["stop:at=3,robot=car2", "delay"], "recovery": False}})
    assert config.overrides.faults == ("stop:robot=car2,at=3.0", "delay")
    assert config.overrides.as_dict()["faults"] == ["stop:robot=car2,at=3.0", "delay"]
    same = parse_config(DOC | {"overrides": {"faults": ["stop:robot=car2,at=3", "delay"], "recovery": False}})
    assert same.config_hash == config.config_hash
    trial = trial_config(config.trial_specs()[0])
    assert trial.faults == (Fault("stop", (("robot", "car2"), ("at", 3.0))), Fault("delay")) and not trial.recovery
    setting = setting_of({"plant": "kinematic", "overrides": config.overrides.as_dict()})
    assert setting.changes() == {"faults": '["stop:robot=car2,at=3.0", "delay"]'}
    for overrides, message in [
        ({"faults": ["wobble"]}, "overrides.faults[0]: unknown fault kind 'wobble'"),
        ({"faults": ["delay", "stop:duration=-1"]}, "overrides.faults[1]: stop.duration: must be > 0, got -1"),
        ({"faults": "stop"}, "overrides.faults: expected a list"),
        ({"recovery": "yes"}, "overrides.recovery: expected true or false, got 'yes'"),
    ]:
        with pytest.raises(ConfigError) as info:
            parse_config(DOC | {"overrides": overrides})
        assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_cases_are_configs_of_their_own_patched_over_the_overrides() -> None:
    doc = DOC | {
        "overrides": {"sim_mu": 0.2, "recovery": False},
        "trials": 2,
        "cases": [
            {"name": "plain"},
            {"name": "stop", "overrides": {"faults": ["stop"], "recovery": True}},
            {"name": "stop-open", "overrides": {"faults": ["stop"]}},
        ],
    }
    config = parse_config(doc)
    plain, stop, open_ = config.expand()
    assert [c.name for c in config.expand()] == ["x/plain", "x/stop", "x/stop-open"]
    assert (
        plain.overrides == Overrides(sim_mu=0.2, recovery=False)
        and plain.config_hash == parse_config(DOC | {"overrides": {"sim_mu": 0.2, "recovery": False}}).config_hash
    )  # a case is the config it patches to
    assert stop.overrides == Overrides(sim_mu=0.2, faults=("stop",), recovery=True)
    assert open_.overrides == Overrides(sim_mu=0.2, faults=("stop",), recovery=False)
    assert len(set(config.config_hashes)) == 3
    specs = config.trial_specs()
    assert [(s.seed, s.case) for s in specs] == [(0, "plain"), (0, "stop"), (0, "stop-open")] + [
        (1, "plain"),
        (1, "stop"),
        (1, "stop-open"),
    ]
    assert [s.config_hash for s in specs[:3]] == list(config.config_hashes)
    with pytest.raises(ValueError, match="one config hash per case"):
        _ = config.config_hash
    assert config.subset(["pushr"], ["S2.a"]).trial_specs() == specs
    assert parse_config(DOC).expand()[0].case == "" and parse_config(DOC).trial_specs()[0].case == ""


@pytest.mark.parametrize(
    ("cases", "message"),
    [
        ([], "cases: must not be empty"),
        ([{"name": "a"}, {"name": "a", "overrides": {"sim_mu": 0.1}}], "cases[1].name: 'a' is the name of another"),
        ([{"name": "a"}, {"name": "b", "overrides": {}}], "cases[1].overrides: the same settings as case 'a'"),
        ([{"name": "a/b"}], "cases[0].name: expected a name without '/'"),
        ([{"name": "a", "overrides": {"faults": ["nope"]}}], "cases[0].overrides.faults[0]: unknown fault kind"),
        ([{"name": "a", "overrides": {"sim_mu": -1}}], "cases[0].overrides.sim_mu: must be > 0"),
        ([{"name": "a", "extra": 1}], "cases[0]"),
        ([{"overrides": {}}], "cases[0]"),
    ],
)
def test_bad_cases_are_one_line_errors(cases: list[Any], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_config(DOC | {"cases": cases})
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_the_faults_config_runs_each_fault_with_recovery_on_and_off() -> None:
    config = load_config("faults")
    assert config.systems == ("pushr",) and len(config.scenarios) == 8 and config.trials == 20
    assert config.plant == "kinematic"
    cases = {c.case: c.overrides for c in config.expand()}
    faults = {"friction": "friction:mu=0.2", "nudge": "nudge", "stop": "stop", "dropout": "dropout"}
    faults["delay"] = "delay:steps=3"
    assert set(cases) == {n + tail for n in faults for tail in ("", "-no-recovery")}
    for name, fault in faults.items():
        assert cases[name] == Overrides(faults=(fault,), recovery=True)
        assert cases[name + "-no-recovery"] == Overrides(faults=(fault,), recovery=False)
    assert len(config.trial_specs()) == 10 * 8 * 20 and len(set(config.config_hashes)) == 10


def test_a_config_with_cases_stores_each_case_under_its_hash_and_tables_name_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Two real trials (S2.a, seed 0, the friction fault and none), one per case; the table's captions name them."""
    path = tmp_path / "c.yaml"
    doc = DOC | {
        "overrides": {"recovery": False},
        "cases": [{"name": "nominal"}, {"name": "slippery", "overrides": {"faults": ["friction:mu=0.15"]}}],
    }
    path.write_text(json.dumps(doc))  # JSON is YAML
    config = load_config(str(path))
    db = tmp_path / "r.sqlite"
    summary = run_experiments([config], str(db), workers=1, progress=False)
    assert (summary.total, summary.ran, summary.config) == (2, 2, "x")
    with ResultsStore(db) as store:
        rows = store.rows()
    assert sorted(r["config_hash"] for r in rows) == sorted(config.config_hashes)
    by_hash = {r["config_hash"]: r for r in rows}
    assert by_hash[config.config_hashes[1]]["overrides"]["faults"] == ["friction:mu=0.15"]
    assert "faults" not in by_hash[config.config_hashes[0]]["overrides"]
    assert main(["experiment", "tables", "--db", str(db), "--config", str(path), "--json"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert sorted(r["case"] for r in records) == ["nominal", "slippery"] and all(r["trials"] == 1 for r in records)
    assert main(["experiment", "tables", "--db", str(db), "--config", str(path)]) == 0
    text = capsys.readouterr().out
    assert "case nominal: kinematic plant, no overrides" in text
    assert 'case slippery: kinematic plant, overrides faults=["friction:mu=0.15"]' in text
    assert run_experiments([config], str(db), workers=1, progress=False).already_done == 2  # resumes


def test_the_studies_keep_their_hashes_with_recovery_off() -> None:
    """``pushr mpc compare-push`` and ``compare`` run as before (no supervisor): their stores keep resuming."""
    from experiments.studies import push_compare, tracking

    push = push_compare.Cell("sampling", 0.2, {}, None).config("S3.c", "kinematic", 2)
    assert push.config_hash == "09d9ff3244280ffd" and trial_config(push.trial_specs()[0]).recovery is False
    assert tracking.config("S2.a", "gp", 2, {"x": 1}).config_hash == "9f0a37facefb51d7"
