"""The pushr CLI: groups, scenario commands, output files, error handling."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

from pushr.models.scenario_io import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_help_lists_the_groups(cli) -> None:
    result = cli("--help")
    assert result.code == 0
    assert "scenario" in result.out and "demo" in result.out
    sub = cli("scenario", "--help")
    for command in ("list", "validate", "show", "export", "import"):
        assert command in sub.out


def test_usage_errors_are_one_line_exit_2(cli) -> None:
    for args in [(), ("scenario",), ("scenario", "show", "S4.a"), ("nonsense",)]:
        result = cli(*args)
        assert result.code == 2, args
        assert len(result.err.strip().splitlines()) == 1, result.err


def test_list_json_counts(cli) -> None:
    result = cli("scenario", "list", "--json")
    rows = json.loads(result.out)
    counts = {r["name"]: (r["robots"], r["blocks"]) for r in rows}
    assert counts == {
        "S2.a": (2, 2),
        "S2.b": (2, 2),
        "S3.a": (3, 3),
        "S3.b": (3, 3),
        "S3.c": (3, 4),
        "S4.a": (4, 4),
        "S4.b": (4, 4),
        "S4.c": (4, 3),
    }
    text = cli("scenario", "list")
    assert text.code == 0 and "S3.c" in text.out


def test_validate_json_is_the_normalized_scenario(cli) -> None:
    data = json.loads(cli("scenario", "validate", "S4.c", "--json").out)
    assert data["name"] == "S4.c"
    assert data["bounds"] == [0.0, 0.0, 4.0, 6.0] and data["arena"] == [-0.5, -0.5, 4.5, 6.5]
    assert data["robots"][1] == {"id": "car2", "start": [2.0, 6.0, -1.5708]}
    assert data["blocks"][0]["id"] == "block1"
    assert {"id", "start", "goal", "push_heading"} <= set(data["blocks"][0])
    assert data["blocks"][0]["start"] == [1.5, 3.0] and data["blocks"][0]["push_heading"] == 1.5708
    assert data["assignment"] is None
    fixed = json.loads(cli("scenario", "validate", "S4.a", "--json").out)
    assert fixed["assignment"] == {"car1": ["block1"], "car2": ["block2"], "car3": ["block3"], "car4": ["block4"]}


def test_validate_accepts_upstream_paths(cli, upstream_dir: Path) -> None:
    result = cli("scenario", "validate", str(upstream_dir / "ex9.yaml"))
    assert result.code == 0 and "3 robots, 4 blocks" in result.out


def test_export_then_load_is_identical(cli, tmp_path: Path) -> None:
    out = tmp_path / "sub" / "S3.b.yaml"
    result = cli("scenario", "export", "S3.b", "-o", str(out))
    assert result.code == 0, result.err
    assert load_scenario(out) == load_scenario("S3.b")
    assert json.loads(cli("scenario", "validate", str(out), "--json").out) == json.loads(
        cli("scenario", "validate", "S3.b", "--json").out
    )


def test_import_writes_the_own_format(cli, tmp_path: Path, upstream_dir: Path) -> None:
    out = tmp_path / "ex6.yaml"
    result = cli("scenario", "import", str(upstream_dir / "ex6.yaml"), "-o", str(out), "--name", "S4.b", "--json")
    assert result.code == 0, result.err
    assert json.loads(result.out)["format"] == "upstream-tasks"
    assert out.read_text().startswith("format: pushr-scenario/1")
    s = load_scenario(out)
    builtin = load_scenario("S4.b")
    assert (s.name, s.robots, s.blocks) == (builtin.name, builtin.robots, builtin.blocks)


def test_failed_import_writes_nothing(cli, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("minx: 0\nminy: 0\nmaxx: 4\nmaxy: 6\ncar1: [0, 0, 0]\ntask1: [[1, 1, 0], [9, 9, 0]]\n")
    out = tmp_path / "out.yaml"
    result = cli("scenario", "import", str(bad), "-o", str(out))
    assert result.code == 2 and not out.exists()
    assert list(tmp_path.iterdir()) == [bad]


def test_show_writes_a_png(cli, tmp_path: Path) -> None:
    out = tmp_path / "s.png"
    result = cli("scenario", "show", "S4.b", "--png", str(out))
    assert result.code == 0, result.err
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 10_000
    assert [p.name for p in tmp_path.iterdir()] == ["s.png"]  # no temporary file left over


def test_show_rejects_unknown_picture_format(cli, tmp_path: Path) -> None:
    result = cli("scenario", "show", "S4.b", "--png", str(tmp_path / "s.xyz"))
    assert result.code == 2 and "--png: unsupported picture format '.xyz'" in result.err
    assert list(tmp_path.iterdir()) == []


def test_output_path_is_a_directory(cli, tmp_path: Path) -> None:
    result = cli("scenario", "export", "S2.a", "-o", str(tmp_path))
    assert result.code == 2 and "--output:" in result.err and "is a directory" in result.err


def test_console_script_error_has_no_traceback(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "pushr.cli.main", "scenario", "validate", str(tmp_path / "missing.yaml")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr


def _readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Set-up on a fresh machine\n(.*?)\n## ", text, re.S)
    assert block, "README.md needs a '## Set-up on a fresh machine' section"
    return re.findall(r"^```(?:sh|bash)\n(.+?)\n```$", block.group(1), re.M)


def test_readme_shows_two_commands_and_ci_runs_the_test_one() -> None:
    commands = _readme_commands()
    assert len(commands) == 2, commands
    demo, tests = commands
    assert "pushr demo" in demo and "pytest" in tests
    ci = (ROOT / ".ci" / "run").read_text()
    assert tests in ci, "the CI script must run the README's test command verbatim"
    shlex.split(tests)  # a well-formed shell command


def test_domain_errors_name_their_fields_and_the_command_line_names_its_flags(cli) -> None:
    """Domain code raises errors on its own field names (``method``); the CLI reports the flag that set it, which
    differs between commands (``pushr assign --method``, ``pushr plan --assignment``)."""
    from pushr.assignment.solve import AssignmentError

    exc = AssignmentError("method", "no such method")
    moved = exc.with_field("--method")
    assert type(moved) is AssignmentError and moved.exit_code == 2
    assert (str(moved), moved.field, moved.problem) == ("--method: no such method", "--method", "no such method")
    assert str(exc) == "method: no such method"  # the original is unchanged
    result = cli("assign", "S2.a", "--w", "0.9")
    assert result.code == 2
    assert result.err.strip() == "pushr: error: --w: suboptimality must be a number >= 1, got 0.9"
