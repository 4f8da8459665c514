"""An independent checker of CL-CBS schedules: is a plan in CL-CBS's output format really collision-free?

    python benchmarks/clcbs_check.py INSTANCE.yaml CONFIG.yaml OUTPUT.yaml [--json]

CL-CBS's formats (github.com/APRIL-ZJU/CL-CBS, MIT): an instance ``map: {dimensions: [W, H], obstacles: [[x, y],
...]}``, ``agents: [{name, start: [x, y, yaw], goal: [x, y, yaw]}]``; its car config ``r, deltat, carWidth, LF,
LB, obsRadius, mapResolution, ...``; its output ``statistics: {cost, makespan, flowtime, runtime}``,
``schedule: {agentN: [{x, y, yaw, t}]}`` with ``agentN`` the N-th agent of the instance.  Metres and radians, yaw
**clockwise** (the car heads ``(cos yaw, -sin yaw)``), the pose is the rear axle's.

The checks, on the car as CL-CBS defines it (a rectangle from ``LB`` behind the rear axle to ``LF`` ahead of it,
``carWidth`` wide) and the obstacles as discs of ``obsRadius``, with shapely's geometry and OMPL's Reeds-Shepp
paths (no pushr code, and none of CL-CBS's: its own conflict test compares the cars' centres only, and its batches
do not see the later batches' parked cars):

- ``format``: every agent has a schedule, its times are 0, 1, 2, ...;
- ``start`` / ``goal``: its first state is its start, its last its goal (1e-3 m, 1e-3 rad);
- ``map``: the rear axle inside ``[0, W) x [0, H)`` (as CL-CBS bounds it);
- ``kinematics``: the shortest Reeds-Shepp path between consecutive states at radius ``r`` is at most one
  primitive, ``r * deltat`` (+1e-3 m: CL-CBS prints 6 significant digits);
- ``obstacle``: no car closer than ``obsRadius`` (-1e-3 m) to an obstacle point; at the first or last state it is
  ``start_not_free`` / ``goal_not_free`` instead, a fault of the instance that no plan avoids;
- ``collision``: no two cars' rectangles overlapping by more than 1e-6 m^2 at any time step, or at 1/4, 1/2, 3/4
  of a step along each car's Reeds-Shepp path (a car that has arrived stays at its goal, as in CL-CBS).

Exit code 0 when the plan passes, 1 when it does not, 2 on unreadable input.  Used by
``benchmarks/clcbs_reference.py`` to tell the C++ planner's real successes from its plans with collisions.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from ompl import base as ob
from shapely import STRtree
from shapely.geometry import Point, Polygon

POSE_TOL = 1e-3  # m and rad: a start or a goal
INSTANCE_FAULTS = ("start_not_free", "goal_not_free")  # violations no plan can avoid
LENGTH_TOL = 1e-3  # m: CL-CBS prints 6 significant digits (1e-4 m at 100 m), which moves a step's length by ~2e-4 m;
# at 100 m and beyond a coordinate's last digit is 1e-3 m or more, and the tolerance grows with it (length_tol)
AREA_TOL = 1e-6  # m^2: overlap that counts as a collision (touching does not)
FRACTIONS = (0.25, 0.5, 0.75)
JITTER = 1e-9  # rad: OMPL's Reeds-Shepp length is wrong at some exact poses; the least over turned copies is not


@dataclass(frozen=True)
class Car:
    r: float
    deltat: float
    width: float
    front: float  # LF
    rear: float  # LB
    obs_radius: float

    @property
    def primitive(self) -> float:
        return self.r * self.deltat


def _load(path: Path) -> Any:
    with open(path) as f:
        return yaml.safe_load(f)


def read_car(path: Path) -> Car:
    c = _load(path)
    return Car(
        float(c["r"]), float(c["deltat"]), float(c["carWidth"]), float(c["LF"]), float(c["LB"]), float(c["obsRadius"])
    )


def rectangle(car: Car, x: float, y: float, yaw: float) -> Polygon:
    """The car's rectangle at rear-axle pose (x, y) and clockwise ``yaw``."""
    c, s = math.cos(yaw), -math.sin(yaw)  # heading (c, s)
    h = car.width / 2.0
    local = ((car.front, h), (car.front, -h), (-car.rear, -h), (-car.rear, h))
    return Polygon([(x + c * a - s * b, y + s * a + c * b) for a, b in local])


class _ReedsShepp:
    """OMPL's Reeds-Shepp space at radius r, in CCW headings (CL-CBS's yaw negated)."""

    def __init__(self, r: float) -> None:
        self.space = ob.ReedsSheppStateSpace(r)
        self.a, self.b, self.out = self.space.allocState(), self.space.allocState(), self.space.allocState()
        self.r = r

    def _set(self, state: Any, pose: tuple[float, float, float]) -> None:
        state.setX(pose[0])
        state.setY(pose[1])
        state.setYaw(-pose[2])

    def length(self, p: tuple[float, float, float], q: tuple[float, float, float]) -> tuple[float, tuple, tuple]:
        """The least length over the exact poses and either turned by +-JITTER (OMPL is wrong at some exact
        poses; a turn of JITTER moves the true length by at most r * JITTER), and the poses it is found at."""
        best = None
        for dp, dq in ((0.0, 0.0), (JITTER, 0.0), (-JITTER, 0.0), (0.0, JITTER), (0.0, -JITTER)):
            pp, qq = (p[0], p[1], p[2] + dp), (q[0], q[1], q[2] + dq)
            self._set(self.a, pp)
            self._set(self.b, qq)
            d = self.space.distance(self.a, self.b)
            if best is None or d < best[0] - 10.0 * self.r * JITTER:
                best = (d, pp, qq)
        assert best is not None
        return best

    def between(self, p: tuple, q: tuple, fraction: float) -> tuple[float, float, float]:
        self._set(self.a, p)
        self._set(self.b, q)
        self.space.interpolate(self.a, self.b, fraction, self.out)
        return (self.out.getX(), self.out.getY(), -self.out.getYaw())


def length_tol(instance: dict[str, Any]) -> float:
    """The length tolerance (m) for an instance's map: 6 significant digits of its largest coordinate, three of
    them (two coordinates' roundings and the yaw's, through a step), at least LENGTH_TOL: 1e-3 m for maps up to
    100 m, 3e-3 m up to 1,000 m (a 300 m map's coordinates print to the millimetre)."""
    size = max(float(v) for v in instance["map"]["dimensions"])
    return max(LENGTH_TOL, 3.0 * 10.0 ** (math.ceil(math.log10(max(size, 1.0))) - 6))


def instance_faults(instance: dict[str, Any], car: Car) -> list[dict[str, Any]]:
    """The instance's own faults, with no plan: an agent's start or goal whose car is within ``obsRadius`` of an
    obstacle point (``start_not_free`` / ``goal_not_free``)."""
    tol = length_tol(instance)
    obstacles = [Point(float(o[0]), float(o[1])) for o in instance["map"].get("obstacles") or []]
    if not obstacles:
        return []
    tree = STRtree(obstacles)
    out = []
    for n, agent in enumerate(instance["agents"]):
        for key in ("start", "goal"):
            body = rectangle(car, *(float(v) for v in agent[key]))
            for k in tree.query(body, predicate="dwithin", distance=car.obs_radius - tol):
                o = obstacles[int(k)]
                message = f"its {key} is within {body.distance(o):.3f} m of obstacle ({o.x:g}, {o.y:g})"
                out.append({"kind": f"{key}_not_free", "agents": [f"agent{n}"], "t": None, "message": message})
    return out


def check(instance: dict[str, Any], car: Car, output: dict[str, Any]) -> list[dict[str, Any]]:
    """Every violation of the plan ``output`` for ``instance`` (kind, agent(s), time, message)."""
    out: list[dict[str, Any]] = []
    width, height = (float(v) for v in instance["map"]["dimensions"])
    tol = length_tol(instance)
    obstacles = [Point(float(o[0]), float(o[1])) for o in instance["map"].get("obstacles") or []]
    tree = STRtree(obstacles) if obstacles else None
    agents = instance["agents"]
    schedule = output.get("schedule") or {}
    rs = _ReedsShepp(car.r)
    paths: list[list[tuple[float, float, float]]] = []
    for n, agent in enumerate(agents):
        name = f"agent{n}"
        states = schedule.get(name)
        if not states:
            out.append({"kind": "format", "agents": [name], "t": None, "message": "no schedule"})
            paths.append([tuple(float(v) for v in agent["start"])])
            continue
        times = [int(s["t"]) for s in states]
        if times != list(range(len(states))):
            out.append(
                {"kind": "format", "agents": [name], "t": None, "message": f"times are not 0, 1, 2, ...: {times[:5]}"}
            )
        poses = [(float(s["x"]), float(s["y"]), float(s["yaw"])) for s in states]
        paths.append(poses)
        for key, pose in (("start", poses[0]), ("goal", poses[-1])):
            want = [float(v) for v in agent[key]]
            turn = abs(math.remainder(pose[2] - want[2], 2 * math.pi))
            if math.dist(pose[:2], want[:2]) > POSE_TOL or turn > POSE_TOL:
                out.append({"kind": key, "agents": [name], "t": None, "message": f"{pose} is not its {key} {want}"})
        for t, (x, y, yaw) in enumerate(poses):
            if not (0.0 <= x < width and 0.0 <= y < height):
                out.append({"kind": "map", "agents": [name], "t": t, "message": f"({x:.3f}, {y:.3f}) outside the map"})
            if tree is not None:
                body = rectangle(car, x, y, yaw)
                for k in tree.query(body, predicate="dwithin", distance=car.obs_radius - tol):
                    o = obstacles[int(k)]
                    kind = "start_not_free" if t == 0 else "goal_not_free" if t == len(poses) - 1 else "obstacle"
                    out.append(
                        {
                            "kind": kind,
                            "agents": [name],
                            "t": t,
                            "message": f"within {body.distance(o):.3f} m of obstacle ({o.x:g}, {o.y:g})",
                        }
                    )
        for t in range(len(poses) - 1):
            d, _, _ = rs.length(poses[t], poses[t + 1])
            if d > car.primitive + tol:
                out.append(
                    {
                        "kind": "kinematics",
                        "agents": [name],
                        "t": t,
                        "message": f"step {t}->{t + 1} needs {d:.4f} m > one primitive {car.primitive:.4f} m",
                    }
                )
    out += _collisions(car, paths, rs)
    return out


def _collisions(car: Car, paths: list[list[tuple[float, float, float]]], rs: _ReedsShepp) -> list[dict[str, Any]]:
    """Car-car overlaps at every time step and at FRACTIONS of every step (the first per pair)."""
    horizon = max(len(p) for p in paths)
    samples: list[list[tuple[float, float, float]]] = []  # per agent, per sample time (4 per step)
    for poses in paths:
        row = []
        for t in range(horizon):
            if t + 1 < len(poses):
                _, p, q = rs.length(poses[t], poses[t + 1])
                row += [poses[t]] + [rs.between(p, q, f) for f in FRACTIONS]
            else:
                row += [poses[-1]] * (1 + len(FRACTIONS))
        samples.append(row[: (horizon - 1) * (1 + len(FRACTIONS)) + 1])
    reach = math.hypot(max(car.front, car.rear), car.width / 2.0)
    out = []
    seen: set[tuple[int, int]] = set()
    for q in range(len(samples[0])):
        xy = np.array([s[q][:2] for s in samples])
        for i in range(len(paths)):
            near = np.flatnonzero(np.hypot(*(xy[i + 1 :] - xy[i]).T) < 2 * reach) + i + 1
            for j in near:
                if (i, int(j)) in seen:
                    continue
                a, b = rectangle(car, *samples[i][q]), rectangle(car, *samples[int(j)][q])
                area = a.intersection(b).area
                if area > AREA_TOL:
                    seen.add((i, int(j)))
                    t = q / (1 + len(FRACTIONS))
                    out.append(
                        {
                            "kind": "collision",
                            "agents": [f"agent{i}", f"agent{j}"],
                            "t": t,
                            "message": f"rectangles overlap by {area:.3f} m^2 at t = {t:g}",
                        }
                    )
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("instance", type=Path)
    parser.add_argument("config", type=Path)
    parser.add_argument("output", type=Path)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    try:
        instance, car, output = _load(args.instance), read_car(args.config), _load(args.output)
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        print(f"clcbs_check: cannot read the input: {exc}", file=sys.stderr)
        return 2
    found = check(instance, car, output or {})
    if args.json:
        print(json.dumps(found, indent=2))
    else:
        for v in found:
            print(f"{v['kind']}: {', '.join(v['agents'])} at t = {v['t']}: {v['message']}")
        print("passes" if not found else f"{len(found)} violation(s)")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
