"""The one scenario loader: built-in names, the project's YAML format, upstream files.

``load_scenario("S4.a")`` loads a built-in scenario (``experiments/scenarios/``);
``load_scenario("path/to/file.yaml")`` loads a file in the project's own
format or in any upstream PuSHR benchmark layout (:mod:`pushr.models.upstream_scenarios`).
Every scenario is validated (:func:`pushr.models.scenario.validate`) before it is
returned; every problem raises :class:`~pushr.util.errors.ScenarioError`.

The project's format (``pushr-scenario/1``, documented in docs/scenarios.md)::

    format: pushr-scenario/1        # optional
    name: S4.a                      # optional, default: the file name
    description: one line           # optional
    workspace:
      bounds: [0, 0, 4, 6]          # xmin, ymin, xmax, ymax (m), for reference points
      arena: [-0.5, -0.5, 4.5, 6.5] # optional, default: bounds grown by 0.5 m
      obstacles:                    # optional rectangles and discs
        - {id: pillar, center: [2, 3], size: [0.2, 0.2], yaw: 0.0}
        - {id: post, center: [1, 1], radius: 0.1}
    cell_size: 0.5                  # optional task-assignment grid (m)
    car: {wheelbase: 0.29, ...}     # optional: the car, where not MuSHR's (CarParams' fields, m, m/s, rad)
    robots:
      - {id: car1, start: [4, 0, 1.5708]}       # rear axle x, y (m), CCW yaw (rad)
      - {id: car2, start: [0, 0, 0], goal: [3, 5, 0]}  # optional goal pose: drive there (after any blocks)
    blocks:
      - {id: block1, start: [1.5, 3], goal: [4, 6], push_heading: 1.5708, goal_heading: 0, size: 0.1}
    assignment: {car1: [block1]}    # optional fixed assignment
    provenance: {...}               # optional, free-form
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import Any

from pushr.models.car import CarParams
from pushr.models.pose import Pose
from pushr.models.scenario import (
    CAR_KEYS,
    DEFAULT_BLOCK_SIZE,
    Block,
    Robot,
    Scenario,
    car_dict,
    obstacle_dict,
    robot_dict,
    validate,
)
from pushr.models.upstream_scenarios import looks_upstream, parse_upstream
from pushr.models.workspace import Obstacle, Rect, Workspace
from pushr.util import strict_yaml as sy
from pushr.util.errors import InputError, ScenarioError

FORMAT = "pushr-scenario/1"
E = ScenarioError

_TOP_KEYS = (
    "format",
    "name",
    "description",
    "workspace",
    "cell_size",
    "car",
    "robots",
    "blocks",
    "assignment",
    "provenance",
)


# ---- built-in scenarios ------------------------------------------------------------------
def _builtin_dir() -> Path:
    return Path(str(resources.files("experiments.scenarios")))


def _natural_key(name: str) -> tuple[Any, ...]:
    return tuple(int(p) if p.isdigit() else p for p in name.replace(".", " ").split())


def builtin_names() -> list[str]:
    """Names of the built-in scenarios (``S2.a`` ... ``S4.c``), in order."""
    return sorted((p.stem for p in _builtin_dir().glob("*.yaml")), key=_natural_key)


def _builtin_path(name: str) -> Path | None:
    lowered = name.lower()
    for candidate in builtin_names():
        if candidate.lower() == lowered:
            return _builtin_dir() / f"{candidate}.yaml"
    return None


# ---- loading ------------------------------------------------------------------------------
def load_scenario(source: str | os.PathLike[str], car: CarParams | None = None) -> Scenario:
    """Load and validate a scenario from a built-in name or a file path."""
    text_source = os.fspath(source)
    path = _builtin_path(text_source) if isinstance(source, str) else None
    if path is None:
        path = Path(text_source)
        if not path.exists():
            names = ", ".join(builtin_names())
            raise E("SCENARIO", f"no built-in scenario or file named '{text_source}' (built-ins: {names})")
    return parse_scenario(_read_file(path, "SCENARIO"), default_name=path.stem, car=car)


def _read_file(path: Path, field: str) -> bytes:
    if not path.exists():
        raise E(field, f"no such file '{path}'")
    if not path.is_file():
        raise E(field, f"'{path}' is not a file")
    try:
        return path.read_bytes()
    except OSError as exc:
        raise E(field, f"cannot read '{path}': {exc.strerror or exc}") from None


def parse_scenario(raw: bytes | str, default_name: str = "scenario", car: CarParams | None = None) -> Scenario:
    """Parse scenario text (own format or upstream) and validate it."""
    if isinstance(raw, bytes):
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise E("file", "not UTF-8 text") from None
    else:
        text = raw
    data = sy.load_yaml(text, E)
    if data is None:
        raise E("file", "empty document")
    data = sy.mapping(data, "file", E)
    if _looks_native(data):
        scenario = parse_native(data, default_name)
    elif looks_upstream(data):
        scenario = parse_upstream(data, default_name)
        digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
        scenario = replace(scenario, provenance={"source_sha256": digest, **scenario.provenance})
    else:
        raise E(
            "file",
            "not a scenario: expected workspace/robots/blocks keys, or an upstream PuSHR benchmark with carN entries",
        )
    return validate(scenario, car)


def _looks_native(data: Mapping[Any, Any]) -> bool:
    return any(k in data for k in ("format", "workspace", "robots", "blocks"))


def parse_native(data: Mapping[Any, Any], default_name: str = "scenario") -> Scenario:
    """Build an (unvalidated) :class:`Scenario` from a parsed ``pushr-scenario/1`` document."""
    sy.check_keys(data, "", required=("workspace", "robots"), optional=_TOP_KEYS, error=E)
    if "format" in data and data["format"] != FORMAT:
        raise E("format", f"unsupported format {sy.describe(data['format'])} (expected '{FORMAT}')")
    name = sy.text(data["name"], "name", E) if "name" in data else default_name
    if not name.strip():
        raise E("name", "must not be empty")
    description = sy.text(data["description"], "description", E) if data.get("description") is not None else ""

    ws = sy.mapping(data["workspace"], "workspace", E)
    sy.check_keys(ws, "workspace", required=("bounds",), optional=("arena", "obstacles"), error=E)
    bounds = _rect(ws["bounds"], "workspace.bounds")
    arena = _rect(ws["arena"], "workspace.arena") if ws.get("arena") is not None else None
    obstacles = tuple(
        _obstacle(o, f"workspace.obstacles[{i}]")
        for i, o in enumerate(sy.sequence(ws.get("obstacles") or [], "workspace.obstacles", E))
    )

    cell = sy.positive(data["cell_size"], "cell_size", E) if data.get("cell_size") is not None else None
    robots = tuple(_robot(r, f"robots[{i}]") for i, r in enumerate(sy.sequence(data["robots"], "robots", E)))
    raw_blocks = data.get("blocks") or []
    blocks = tuple(_block(b, f"blocks[{i}]") for i, b in enumerate(sy.sequence(raw_blocks, "blocks", E)))
    car = _car(data["car"]) if data.get("car") is not None else None
    assignment = _assignment(data["assignment"]) if data.get("assignment") is not None else None
    provenance = sy.plain_data(data.get("provenance") or {}, "provenance", E)
    if not isinstance(provenance, dict):
        raise E("provenance", f"expected a mapping, got {sy.describe(provenance)}")
    return Scenario(
        name=name,
        workspace=Workspace.from_bounds(bounds, arena, obstacles),
        robots=robots,
        blocks=blocks,
        assignment=assignment,
        cell_size=cell,
        description=description,
        provenance=provenance,
        car=car,
    )


def _car(value: Any) -> CarParams:
    c = sy.mapping(value, "car", E)
    sy.check_keys(c, "car", optional=CAR_KEYS, error=E)
    fields = {k: sy.number(c[k], f"car.{k}", E) for k in CAR_KEYS if c.get(k) is not None}
    try:
        return CarParams(**fields)
    except InputError as exc:
        raise E("car", str(exc)) from None


def _rect(value: Any, where: str) -> Rect:
    xmin, ymin, xmax, ymax = sy.vector(value, where, 4, "[xmin, ymin, xmax, ymax]", E)
    if not (xmax > xmin and ymax > ymin):
        raise E(where, f"needs xmax > xmin and ymax > ymin, got {[xmin, ymin, xmax, ymax]}")
    return Rect(xmin, ymin, xmax, ymax)


def _obstacle(value: Any, where: str) -> Obstacle:
    o = sy.mapping(value, where, E)
    if "radius" in o:
        sy.check_keys(o, where, required=("id", "center", "radius"), error=E)
        radius = sy.positive(o["radius"], f"{where}.radius", E)
        cx, cy = sy.vector(o["center"], f"{where}.center", 2, "[x, y]", E)
        return Obstacle.disc(sy.identifier(o["id"], f"{where}.id", E), (cx, cy), radius)
    sy.check_keys(o, where, required=("id", "center", "size"), optional=("yaw",), error=E)
    sx, sy_ = sy.vector(o["size"], f"{where}.size", 2, "[size x, size y]", E)
    if sx <= 0 or sy_ <= 0:
        raise E(f"{where}.size", f"sizes must be > 0, got {[sx, sy_]}")
    cx, cy = sy.vector(o["center"], f"{where}.center", 2, "[x, y]", E)
    yaw = sy.number(o["yaw"], f"{where}.yaw", E) if o.get("yaw") is not None else 0.0
    return Obstacle(sy.identifier(o["id"], f"{where}.id", E), (cx, cy), (sx, sy_), yaw)


def _robot(value: Any, where: str) -> Robot:
    r = sy.mapping(value, where, E)
    sy.check_keys(r, where, required=("id", "start"), optional=("goal",), error=E)
    x, y, yaw = sy.vector(r["start"], f"{where}.start", 3, "[x, y, yaw]", E)
    goal = None
    if r.get("goal") is not None:
        goal = Pose(*sy.vector(r["goal"], f"{where}.goal", 3, "[x, y, yaw]", E))
    return Robot(sy.identifier(r["id"], f"{where}.id", E), Pose(x, y, yaw), goal)


def _block(value: Any, where: str) -> Block:
    b = sy.mapping(value, where, E)
    sy.check_keys(
        b, where, required=("id", "start", "goal"), optional=("push_heading", "goal_heading", "size"), error=E
    )
    start = sy.vector(b["start"], f"{where}.start", 2, "[x, y]", E)
    goal = sy.vector(b["goal"], f"{where}.goal", 2, "[x, y]", E)
    size = sy.positive(b["size"], f"{where}.size", E) if b.get("size") is not None else DEFAULT_BLOCK_SIZE
    return Block(
        sy.identifier(b["id"], f"{where}.id", E),
        (start[0], start[1]),
        (goal[0], goal[1]),
        sy.optional_number(b.get("push_heading"), f"{where}.push_heading", E),
        sy.optional_number(b.get("goal_heading"), f"{where}.goal_heading", E),
        size,
    )


def _assignment(value: Any) -> dict[str, tuple[str, ...]]:
    a = sy.mapping(value, "assignment", E)
    out: dict[str, tuple[str, ...]] = {}
    for robot_id, blocks in a.items():
        where = f"assignment.{robot_id}"
        sy.identifier(robot_id, where, E)
        if isinstance(blocks, str):
            blocks = [blocks]
        out[robot_id] = tuple(sy.identifier(b, f"{where}[{i}]", E) for i, b in enumerate(sy.sequence(blocks, where, E)))
    return out


# ---- writing --------------------------------------------------------------------------------
def scenario_to_native(scenario: Scenario) -> dict[str, Any]:
    """The scenario as a ``pushr-scenario/1`` document (plain data, defaults left out)."""
    ws = scenario.workspace
    doc: dict[str, Any] = {"format": FORMAT, "name": scenario.name}
    if scenario.description:
        doc["description"] = scenario.description
    workspace: dict[str, Any] = {"bounds": ws.bounds.as_list(), "arena": ws.arena.as_list()}
    if ws.obstacles:
        workspace["obstacles"] = [obstacle_dict(o) for o in ws.obstacles]
    doc["workspace"] = workspace
    if scenario.cell_size is not None:
        doc["cell_size"] = scenario.cell_size
    if scenario.car is not None:
        doc["car"] = car_dict(scenario.car)
    doc["robots"] = [robot_dict(r) for r in scenario.robots]
    blocks = []
    for b in scenario.blocks:
        entry: dict[str, Any] = {"id": b.id, "start": list(b.start), "goal": list(b.goal)}
        if b.push_heading is not None:
            entry["push_heading"] = b.push_heading
        if b.goal_heading is not None:
            entry["goal_heading"] = b.goal_heading
        if b.size != DEFAULT_BLOCK_SIZE:
            entry["size"] = b.size
        blocks.append(entry)
    doc["blocks"] = blocks
    if scenario.assignment is not None:
        doc["assignment"] = {k: list(v) for k, v in scenario.assignment.items()}
    if scenario.provenance:
        doc["provenance"] = dict(scenario.provenance)
    return doc


def scenario_to_yaml(scenario: Scenario) -> str:
    """YAML text of the scenario in the project's own format."""
    return sy.dump_yaml(scenario_to_native(scenario))


def import_upstream(
    path: str | os.PathLike[str], name: str | None = None, provenance: Mapping[str, Any] | None = None
) -> tuple[Scenario, str]:
    """Read an upstream PuSHR benchmark file; return the scenario and its ``pushr-scenario/1`` YAML.

    The provenance records the upstream layout, the file's name and SHA-256,
    any cars or tasks left out by ``num_agent``/``num_task``, and ``provenance``.
    """
    if name is not None and not sy.text(name, "name", E).strip():
        raise E("name", "must not be empty")
    source = Path(path)
    scenario = parse_scenario(_read_file(source, "UPSTREAM"), default_name=source.stem)
    if not str(scenario.provenance.get("format", "")).startswith("upstream-"):
        raise E("UPSTREAM", f"'{source}' is already in the project's format; use 'pushr scenario export'")
    scenario = replace(
        scenario,
        name=name or scenario.name,
        provenance={"source": source.name, **scenario.provenance, **(provenance or {})},
    )
    return scenario, scenario_to_yaml(scenario)
