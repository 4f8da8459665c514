"""The trial animation (``pushr run --gif``, issue 17 item 9): a legible default size and ``--gif-size WxH``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from PIL import Image

from pushr.models.scenario_io import load_scenario
from pushr.trial.run import TrialResult
from pushr.util.errors import FieldError
from pushr.viz.trial import DEFAULT_GIF_HEIGHT, parse_gif_size, trial_animation


def never_ran(name: str = "S2.a") -> TrialResult:
    """A trial that never ran (planning failed): one frame of the scenario."""
    scenario = load_scenario(name)
    return TrialResult(
        scenario=name,
        system="pushr",
        sim="kinematic",
        seed=0,
        success=False,
        failure_reason="planning_failed",
        failure_detail="no plan",
        makespan_s=None,
        min_distance_m=None,
        block_errors_m={},
        tracking_error_m={},
        planning_s=0.1,
        wall_s=0.1,
        perturbed=scenario,
        assignment={},
    )


def test_the_default_gif_is_640_px_tall_and_as_wide_as_the_arena_needs(tmp_path: Path) -> None:
    """S2.a's arena is 5 m x 7 m; the figure adds 0.6 in for the axis labels: (6.4 * 5/7 + 0.6) in at 100 dpi."""
    path = trial_animation(never_ran(), tmp_path / "a.gif")
    with Image.open(path) as gif:
        assert gif.size == (round(100 * (6.4 * 5 / 7 + 0.6)), DEFAULT_GIF_HEIGHT) == (517, 640)


@pytest.mark.parametrize("size", [(320, 240), (1280, 960), (333, 777)])
def test_a_gif_of_the_size_asked_for(tmp_path: Path, size: tuple[int, int]) -> None:
    path = trial_animation(never_ran(), tmp_path / "a.gif", size=size)
    with Image.open(path) as gif:
        assert gif.size == size


def test_gif_sizes_are_parsed_or_refused_with_one_line() -> None:
    assert parse_gif_size("960x720") == (960, 720) and parse_gif_size("640X480") == (640, 480)
    for bad, problem in (
        ("960", "expected WIDTHxHEIGHT"),
        ("axb", "expected WIDTHxHEIGHT"),
        ("-5x100", "expected WIDTHxHEIGHT"),
        ("99x500", "width must be 100..4000 px, got 99"),
        ("500x4001", "height must be 100..4000 px, got 4001"),
    ):
        with pytest.raises(FieldError, match=problem) as err:
            parse_gif_size(bad)
        assert str(err.value).startswith("--gif-size: ") and "\n" not in str(err.value)


def test_pushr_run_writes_the_gif_at_the_size_asked_for(cli, tmp_path: Path) -> None:
    gif = tmp_path / "t.gif"
    result = cli("run", "S2.b", "--time-limit", "1", "--gif", str(gif), "--gif-size", "480x360", "--json")
    assert result.code == 0, result.err
    assert json.loads(result.out)["outputs"] == {"gif": str(gif)}
    with Image.open(gif) as image:
        assert image.size == (480, 360) and image.n_frames == 11  # t = 0, 0.1, ... 1.0 s


@pytest.mark.parametrize(
    "args, message",
    [
        (("--gif", "{tmp}/t.gif", "--gif-size", "480"), "--gif-size: expected WIDTHxHEIGHT in pixels"),
        (("--gif-size", "480x360"), "--gif-size: sizes the animation: give --gif OUT.gif too"),
    ],
)
def test_bad_gif_sizes_exit_2_before_the_trial(cli, tmp_path: Path, args: tuple[str, ...], message: str) -> None:
    result = cli("run", "S2.b", *(a.replace("{tmp}", str(tmp_path)) for a in args))
    assert result.code == 2 and result.out == ""
    lines = result.err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.err
    assert list(tmp_path.iterdir()) == []
