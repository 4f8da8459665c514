"""Experiment configs: subsets of a config's systems and scenarios (``experiment run --systems/--scenarios``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from experiments.config import ConfigError, load_config
from pushr.cli.main import main


def test_a_subset_keeps_the_configs_trials_and_hash() -> None:
    full = load_config("ablation-quick")
    part = full.subset(["pushr", "lc"], ["S4.a"])
    assert part.config_hash == full.config_hash
    assert part.systems == ("lc", "pushr")  # the config's order
    assert [s.key for s in part.trial_specs()] == [
        s.key for s in full.trial_specs() if s.system in ("lc", "pushr") and s.scenario == "S4.a"
    ]
    assert full.subset().trial_specs() == full.trial_specs()


def test_a_subset_names_what_is_not_in_the_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ConfigError, match=r"--scenarios: S9\.z not in config 'ablation'"):
        load_config("ablation").subset(scenarios=["S4.a", "S9.z"])
    db = tmp_path / "r.sqlite"
    assert main(["experiment", "run", "ablation-quick", "--systems", "pushr,nope", "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--systems: nope not in config" in err
    assert not db.exists()
