"""Readers for the upstream PuSHR benchmark files (copies in ``tests/data/upstream_pushr/``; docs/scenarios.md).

Three upstream layouts exist, all with ``minx/miny/maxx/maxy`` bounds, a
``scale`` (task-assignment grid cells per metre) and CCW yaw in radians:

``upstream-waypoints`` (mushr_pixelart_mpc ex1-ex5, ex7; clcbs_ros)
    ``carN: {start: [x, y, yaw], waypoints: [[bx, by, push_heading], [gx, gy, goal_heading], ...]}``.
    Waypoints come in pairs (block, goal), so the file fixes the assignment.
``upstream-tasks`` (mushr_pixelart_mpc ex6, ex8, ex9)
    ``carN: [x, y, yaw]``, ``taskN: [[bx, by, push_heading], [gx, gy, goal_heading]]`` and ``num_task``.
``upstream-coordination`` (mushr_coordination benchmarks)
    ``carN: {x, y, t}``, ``taskN: {p1: {x, y, t}, p2: {x, y, t}}``.

``num_agent`` and ``num_task`` are honoured: when a file lists more cars or
tasks than they say, the lowest-numbered ones are used (ex9 lists a fourth car
with ``num_agent: 3``).  Robots keep their upstream names (``car1`` ...);
blocks are ``block1`` ... (``taskN`` becomes ``blockN``; waypoint pairs are
numbered in car order).  Only the conversion happens here; the result is
validated like any other scenario by :func:`pushr.models.scenario.validate`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from pushr.models.pose import Pose
from pushr.models.scenario import Block, Robot, Scenario
from pushr.models.workspace import Rect, Workspace
from pushr.util import strict_yaml as sy
from pushr.util.errors import ScenarioError

_CAR = re.compile(r"^car(\d+)$")
_TASK = re.compile(r"^task(\d+)$")
_HEADER = {"num_agent", "num_task", "num_waypoint", "scale", "minx", "miny", "maxx", "maxy", "randomness"}

E = ScenarioError


def looks_upstream(data: Mapping[Any, Any]) -> bool:
    """Whether a parsed document has the shape of an upstream benchmark file."""
    return any(isinstance(k, str) and (_CAR.match(k) or k in _HEADER) for k in data)


def _numbered(data: Mapping[Any, Any], pattern: re.Pattern[str]) -> list[tuple[int, str]]:
    found: dict[int, str] = {}
    for key in data:
        m = pattern.match(key) if isinstance(key, str) else None
        if m:
            n = int(m.group(1))
            if n in found:
                raise E(key, f"duplicate id: same number as '{found[n]}'")
            found[n] = key
    return sorted(found.items())


def _limit(
    items: list[tuple[int, str]], count_key: str, data: Mapping[Any, Any], noun: str
) -> tuple[list[tuple[int, str]], list[str]]:
    """Keep the first ``data[count_key]`` items; return (kept, ignored keys)."""
    if count_key not in data:
        return items, []
    wanted = sy.integer(data[count_key], count_key, E, minimum=1)
    if wanted > len(items):
        raise E(count_key, f"says {wanted} {noun}s but the file lists {len(items)}")
    return items[:wanted], [key for _, key in items[wanted:]]


def _xyt_mapping(value: Any, where: str) -> tuple[float, float, float]:
    m = sy.mapping(value, where, E)
    sy.check_keys(m, where, required=("x", "y", "t"), error=E)
    return (sy.number(m["x"], f"{where}.x", E), sy.number(m["y"], f"{where}.y", E), sy.number(m["t"], f"{where}.t", E))


def _xyt_list(value: Any, where: str) -> tuple[float, float, float]:
    x, y, t = sy.vector(value, where, 3, "[x, y, yaw]", E)
    return (x, y, t)


def _variant(data: Mapping[Any, Any], cars: list[tuple[int, str]]) -> str:
    if not cars:
        raise E("file", "an upstream benchmark needs at least one carN entry")
    first = data[cars[0][1]]
    if isinstance(first, (list, tuple)):
        return "upstream-tasks"
    if isinstance(first, Mapping) and ("start" in first or "waypoints" in first):
        return "upstream-waypoints"
    if isinstance(first, Mapping):
        return "upstream-coordination"
    raise E(cars[0][1], f"expected [x, y, yaw] or a mapping, got {sy.describe(first)}")


def parse_upstream(data: Mapping[Any, Any], name: str) -> Scenario:
    """Convert a parsed upstream benchmark document into an (unvalidated) :class:`Scenario`."""
    cars_all = _numbered(data, _CAR)
    tasks_all = _numbered(data, _TASK)
    variant = _variant(data, cars_all)
    known = _HEADER | {k for _, k in cars_all} | {k for _, k in tasks_all}
    for key in data:
        if key not in known:
            raise E(
                str(key),
                "unknown key in an upstream benchmark (expected carN, taskN, " + ", ".join(sorted(_HEADER)) + ")",
            )
    for key in ("minx", "miny", "maxx", "maxy"):
        if key not in data:
            raise E(key, "missing required key")
    xmin, ymin, xmax, ymax = (sy.number(data[k], k, E) for k in ("minx", "miny", "maxx", "maxy"))
    if not (xmax > xmin):
        raise E("maxx", f"must be greater than minx ({xmin:g}), got {xmax:g}")
    if not (ymax > ymin):
        raise E("maxy", f"must be greater than miny ({ymin:g}), got {ymax:g}")
    cell = 1.0 / sy.positive(data["scale"], "scale", E) if "scale" in data else None
    n_waypoints = sy.integer(data["num_waypoint"], "num_waypoint", E, minimum=2) if "num_waypoint" in data else None

    cars, ignored = _limit(cars_all, "num_agent", data, "agent")
    provenance: dict[str, Any] = {"format": variant}
    if "randomness" in data:
        provenance["randomness"] = list(sy.vector(data["randomness"], "randomness", 3, "[dx, dy, dyaw]", E))

    robots: list[Robot] = []
    blocks: list[Block] = []
    assignment: dict[str, tuple[str, ...]] | None = None

    if variant == "upstream-waypoints":
        if tasks_all:
            raise E(tasks_all[0][1], "taskN entries are not allowed when cars carry waypoints")
        if "num_task" in data:
            raise E("num_task", "not allowed when cars carry waypoints")
        assignment = {}
        for _, key in cars:
            car = sy.mapping(data[key], key, E)
            sy.check_keys(car, key, required=("start", "waypoints"), error=E)
            robots.append(Robot(key, Pose(*_xyt_list(car["start"], f"{key}.start"))))
            waypoints = sy.sequence(car["waypoints"], f"{key}.waypoints", E)
            if len(waypoints) == 0 or len(waypoints) % 2:
                raise E(
                    f"{key}.waypoints",
                    "expected pairs of [block x, y, push heading], [goal x, y, heading]; "
                    f"got {len(waypoints)} waypoints",
                )
            if n_waypoints is not None and len(waypoints) != n_waypoints:
                raise E(f"{key}.waypoints", f"num_waypoint says {n_waypoints}, got {len(waypoints)}")
            mine = []
            for j in range(0, len(waypoints), 2):
                bx, by, heading = _xyt_list(waypoints[j], f"{key}.waypoints[{j}]")
                gx, gy, goal_heading = _xyt_list(waypoints[j + 1], f"{key}.waypoints[{j + 1}]")
                block_id = f"block{len(blocks) + 1}"
                blocks.append(Block(block_id, (bx, by), (gx, gy), heading, goal_heading))
                mine.append(block_id)
            assignment[key] = tuple(mine)
    else:
        if n_waypoints is not None and n_waypoints != 2:
            raise E("num_waypoint", f"a task has exactly 2 waypoints (block, goal), got {n_waypoints}")
        read_pose = _xyt_list if variant == "upstream-tasks" else _xyt_mapping
        for _, key in cars:
            robots.append(Robot(key, Pose(*read_pose(data[key], key))))
        tasks, ignored_tasks = _limit(tasks_all, "num_task", data, "task")
        ignored += ignored_tasks
        for n, key in tasks:
            if variant == "upstream-tasks":
                pair = sy.sequence(data[key], key, E)
                if len(pair) != 2:
                    raise E(
                        key, f"expected [[block x, y, push heading], [goal x, y, heading]], got {len(pair)} waypoints"
                    )
                (bx, by, heading), (gx, gy, goal_heading) = (
                    _xyt_list(pair[0], f"{key}[0]"),
                    _xyt_list(pair[1], f"{key}[1]"),
                )
            else:
                task = sy.mapping(data[key], key, E)
                sy.check_keys(task, key, required=("p1", "p2"), error=E)
                (bx, by, heading), (gx, gy, goal_heading) = (
                    _xyt_mapping(task["p1"], f"{key}.p1"),
                    _xyt_mapping(task["p2"], f"{key}.p2"),
                )
            blocks.append(Block(f"block{n}", (bx, by), (gx, gy), heading, goal_heading))

    if ignored:
        provenance["ignored"] = ignored
    bounds = Rect(xmin, ymin, xmax, ymax)
    return Scenario(
        name=name,
        workspace=Workspace.from_bounds(bounds),
        robots=tuple(robots),
        blocks=tuple(blocks),
        assignment=assignment,
        cell_size=cell,
        provenance=provenance,
    )
