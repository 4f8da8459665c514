"""The ``pushr-plan/1`` JSON plan file (docs/plan-format.md) and the upstream CL-CBS schedule YAML."""

from __future__ import annotations

from typing import Any

from pushr.models.pose import wrap_angle
from pushr.planning.clcbs import PlanResult
from pushr.util.strict_yaml import dump_yaml

FORMAT = "pushr-plan/1"


def plan_to_dict(result: PlanResult) -> dict[str, Any]:
    """The plan as a ``pushr-plan/1`` document."""
    cfg = result.config
    car = cfg.car
    blocks = result.scenario.blocks
    first = blocks[0].size if blocks else 0.1  # car.block_offset: the first block's (files before block_offsets)
    profiles = cfg.profiles()
    phases = {name: {"steer_limit": p.steer_limit, "reverse": p.reverse} for name, p in profiles.items()}
    phases["wait"] = {"steer_limit": car.steer_max, "reverse": False}
    robots = {}
    for robot, traj in result.trajectories.items():
        states = []
        for k in range(traj.length):
            x, y, yaw = (float(v) for v in traj.poses[k])
            b = traj.blocks[k]
            states.append(
                {
                    "t": round(k * cfg.dt, 9),
                    "x": x,
                    "y": y,
                    "yaw": yaw,
                    "phase": traj.phases[k],
                    "block": blocks[b].id if b >= 0 else None,
                }
            )
        robots[robot] = {"states": states}
    return {
        "format": FORMAT,
        "scenario": result.scenario.to_dict(),
        "dt": cfg.dt,
        "assignment": result.assignment,
        "car": {
            "wheelbase": car.wheelbase,
            "width": car.width,
            "front": car.front,
            "rear": car.rear_overhang,
            "block_offset": car.block_offset(first),
            "v_max": car.v_max,
        },
        "block_offsets": {b.id: car.block_offset(b.size) for b in blocks},
        "phases": phases,
        "robots": robots,
        "statistics": {
            "runtime_s": result.runtime_s,
            "makespan_s": result.makespan_s,
            "cost": result.cost,
            "high_level_expanded": result.high_level_expanded,
            "low_level_expanded": result.low_level_expanded,
            "staging": result.staging,
            "clearance_m": result.config.clearance,
        },
    }


def schedule_yaml(result: PlanResult) -> str:
    """The upstream CL-CBS output format: time in steps and a clockwise yaw (CL-CBS's convention)."""
    schedule = {}
    for i, traj in enumerate(result.trajectories.values()):
        schedule[f"agent{i}"] = [
            {"x": float(p[0]), "y": float(p[1]), "yaw": float(wrap_angle(-p[2])), "t": k}
            for k, p in enumerate(traj.poses)
        ]
    doc = {
        "statistics": {
            "cost": result.cost,
            "makespan": result.makespan_steps,
            "runtime": result.runtime_s,
            "highLevelExpanded": result.high_level_expanded,
            "lowLevelExpanded": result.low_level_expanded,
        },
        "schedule": schedule,
    }
    header = (
        "# agents in robot order: " + ", ".join(f"agent{i} = {r}" for i, r in enumerate(result.trajectories)) + "\n"
    )
    return header + dump_yaml(doc)
