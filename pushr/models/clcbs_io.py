"""CL-CBS's instance and car-config YAML (Wen et al. 2022; github.com/APRIL-ZJU/CL-CBS, MIT): read into a pushr
navigation :class:`~pushr.models.scenario.Scenario` (robots with goal poses, no blocks, disc obstacles).

An instance::

    map: {dimensions: [W, H], obstacles: [[x, y], ...]}       # metres; obstacles are points
    agents: [{name: agent0, start: [x, y, yaw], goal: [x, y, yaw]}, ...]   # yaw CLOCKWISE (rad)

The car config (every key required but ``constraintWaitTime``)::

    r: 3                 # minimum turning radius (m)
    deltat: 0.706        # steering step: a motion primitive turns by deltat rad, so it is r * deltat m long
    penaltyTurning: 1.5  # costs are multiplied by these (CL-CBS's g) ...
    penaltyReversing: 2.0
    penaltyCOD: 2.0      # ... on a change of direction
    mapResolution: 2.0   # the search's xy cell (m)
    carWidth: 2.0        # m
    LF: 2.0              # rear axle to the front end (m)
    LB: 1.0              # rear axle to the back end (m)
    obsRadius: 0.8       # an obstacle point is a disc of this radius (m)
    constraintWaitTime: 2  # optional: steps a CBS constraint lasts

Conversion (docs/navigation.md): yaw is negated (pushr is CCW); a point obstacle ``k`` becomes the disc
``obs{k}`` of ``obsRadius``; the map ``[0, W] x [0, H]`` becomes the workspace bounds, for the rear axle
(CL-CBS bounds the reference point; its footprint may leave the map), and the arena is the map grown by the
car's reach, so it never binds.  The car: ``wheelbase`` LF with no bumper overhang (any wheelbase gives the same
footprint and radius), ``rear_overhang`` LB, ``width`` carWidth, ``steer_max`` atan(LF / r) (turning radius r),
``v_max`` r * deltat m/s: one primitive per second, so a plan's time step is CL-CBS's ``t``.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pushr.models.car import CarParams
from pushr.models.pose import Pose, wrap_scalar
from pushr.models.scenario import Robot, Scenario, validate
from pushr.models.workspace import Obstacle, Rect, Workspace
from pushr.util import strict_yaml as sy
from pushr.util.errors import ScenarioError

E = ScenarioError
CONFIG_KEYS = (
    "r",
    "deltat",
    "penaltyTurning",
    "penaltyReversing",
    "penaltyCOD",
    "mapResolution",
    "carWidth",
    "LF",
    "LB",
    "obsRadius",
)
DEFAULT_CONSTRAINT_WAIT = 2  # steps (CL-CBS's config.yaml)


@dataclass(frozen=True)
class ClcbsConfig:
    """CL-CBS's car config: lengths in m, ``deltat`` in rad, penalties as CL-CBS multiplies its costs by them."""

    r: float
    deltat: float
    penaltyTurning: float
    penaltyReversing: float
    penaltyCOD: float
    mapResolution: float
    carWidth: float
    LF: float
    LB: float
    obsRadius: float
    constraintWaitTime: int = DEFAULT_CONSTRAINT_WAIT

    @property
    def step(self) -> float:
        """Length (m) of one motion primitive, ``r * deltat``: CL-CBS's unit of cost and time."""
        return self.r * self.deltat

    def car(self) -> CarParams:
        """The car as :class:`CarParams` (module docstring): one primitive per second."""
        return CarParams(
            wheelbase=self.LF,
            bumper_offset=0.0,
            width=self.carWidth,
            rear_overhang=self.LB,
            v_max=self.step,
            steer_max=math.atan(self.LF / self.r),
            steer_push=math.atan(self.LF / self.r),
        )

    @property
    def reach(self) -> float:
        """The farthest any point of the car is from its rear axle (m)."""
        return math.hypot(max(self.LF, self.LB), 0.5 * self.carWidth)


def looks_clcbs_instance(data: Any) -> bool:
    """Whether a parsed YAML document is a CL-CBS instance (top-level ``map`` and ``agents``)."""
    return isinstance(data, Mapping) and "map" in data and "agents" in data


def parse_clcbs_config(text: str, where: str = "--clcbs-config") -> ClcbsConfig:
    """CL-CBS's car config from YAML text; a :class:`ScenarioError` naming the key on a problem."""
    data = sy.mapping(sy.load_yaml(text, E, where), where, E)
    sy.check_keys(data, where, required=CONFIG_KEYS, optional=("constraintWaitTime",), error=E)
    values = {k: sy.number(data[k], f"{where}.{k}", E) for k in CONFIG_KEYS}
    for key in ("r", "deltat", "mapResolution", "carWidth", "LF", "obsRadius"):
        if values[key] <= 0.0:
            raise E(f"{where}.{key}", f"must be > 0, got {values[key]:g}")
    if values["LB"] < 0.0:
        raise E(f"{where}.LB", f"must be >= 0, got {values['LB']:g}")
    for key in ("penaltyTurning", "penaltyReversing", "penaltyCOD"):
        if values[key] < 1.0:
            raise E(f"{where}.{key}", f"must be >= 1 (a cost multiplier), got {values[key]:g}")
    if values["deltat"] >= math.pi:
        raise E(f"{where}.deltat", f"must be < pi rad, got {values['deltat']:g}")
    wait = DEFAULT_CONSTRAINT_WAIT
    if data.get("constraintWaitTime") is not None:
        wait = sy.integer(data["constraintWaitTime"], f"{where}.constraintWaitTime", E, minimum=1)
    return ClcbsConfig(**values, constraintWaitTime=wait)


def parse_clcbs_instance(data: Any, config: ClcbsConfig, name: str, source_text: str | None = None) -> Scenario:
    """The navigation scenario of a parsed CL-CBS instance, validated: starts and goals in the map and free of
    the obstacles and of each other (:func:`~pushr.models.scenario.validate`; the error names the agent)."""
    data = sy.mapping(data, "file", E)
    sy.check_keys(data, "", required=("map", "agents"), error=E)
    m = sy.mapping(data["map"], "map", E)
    sy.check_keys(m, "map", required=("dimensions",), optional=("obstacles",), error=E)
    width, height = sy.vector(m["dimensions"], "map.dimensions", 2, "[W, H]", E)
    if not (width > 0 and height > 0):
        raise E("map.dimensions", f"must be > 0, got {[width, height]}")
    bounds = Rect(0.0, 0.0, width, height)
    obstacles = []
    for k, raw in enumerate(sy.sequence(m.get("obstacles") or [], "map.obstacles", E)):
        x, y = sy.vector(raw, f"map.obstacles[{k}]", 2, "[x, y]", E)
        obstacles.append(Obstacle.disc(f"obs{k}", (x, y), config.obsRadius))
    robots = []
    for i, raw in enumerate(sy.sequence(data["agents"], "agents", E)):
        where = f"agents[{i}]"
        a = sy.mapping(raw, where, E)
        sy.check_keys(a, where, required=("name", "start", "goal"), error=E)
        ident = sy.identifier(a["name"], f"{where}.name", E)
        poses = []
        for key in ("start", "goal"):
            x, y, yaw = sy.vector(a[key], f"{where}.{key}", 3, "[x, y, yaw]", E)
            if not bounds.contains_point(x, y):
                raise E(f"agents[{ident}].{key}", f"[{x:g}, {y:g}] is outside the map [0, {width:g}] x [0, {height:g}]")
            poses.append(Pose(x, y, wrap_scalar(-yaw)))  # CL-CBS's yaw is clockwise
        robots.append(Robot(ident, poses[0], poses[1]))
    if not robots:
        raise E("agents", "at least one agent is required")
    provenance: dict[str, Any] = {"format": "clcbs-instance", "config": _config_dict(config)}
    if source_text is not None:
        provenance["source_sha256"] = hashlib.sha256(source_text.encode("utf-8")).hexdigest()
    scenario = Scenario(
        name=name,
        workspace=Workspace(bounds, bounds.grown(config.reach + 0.01), tuple(obstacles)),
        robots=tuple(robots),
        blocks=(),
        description=f"CL-CBS instance: {len(robots)} agents, {len(obstacles)} obstacles, {width:g} m x {height:g} m",
        provenance=provenance,
        car=config.car(),
    )
    try:
        return validate(scenario)
    except ScenarioError as exc:  # name the agent as the instance does: robots[agentK] -> agents[agentK]
        raise E(exc.field.replace("robots[", "agents[", 1), exc.problem) from None


def _config_dict(config: ClcbsConfig) -> dict[str, float | int]:
    return {k: getattr(config, k) for k in (*CONFIG_KEYS, "constraintWaitTime")}


def read_clcbs_config(path: str, field: str = "--clcbs-config") -> ClcbsConfig:
    """CL-CBS's car config from a file (errors name ``field``)."""
    return parse_clcbs_config(_read_text(path, field), field)


def load_clcbs_instance(path: str, config: ClcbsConfig, field: str = "INSTANCE") -> Scenario:
    """A CL-CBS instance file as a navigation scenario (:func:`parse_clcbs_instance`)."""
    from pathlib import Path

    text = _read_text(path, field)
    data = sy.load_yaml(text, E)
    if not looks_clcbs_instance(data):
        raise E(field, f"'{path}' is not a CL-CBS instance (expected top-level 'map' and 'agents')")
    return parse_clcbs_instance(data, config, Path(path).stem, text)


def sniff_clcbs_instance(path: str) -> bool:
    """Whether ``path`` is a readable YAML file holding a CL-CBS instance (False for anything else: the caller's
    own loader then reports what is wrong with it)."""
    from pathlib import Path

    p = Path(path)
    if not p.is_file():
        return False
    try:
        data = sy.load_yaml(p.read_text(encoding="utf-8"), E)
    except (OSError, UnicodeDecodeError, ScenarioError):
        return False
    return looks_clcbs_instance(data)


def _read_text(path: str, field: str) -> str:
    from pathlib import Path

    p = Path(path)
    if not p.is_file():
        raise E(field, f"no such file '{path}'")
    try:
        return p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise E(field, f"cannot read '{path}': {exc}") from None
