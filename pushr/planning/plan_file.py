"""The planner's result as a :class:`~pushr.planning.plan.Plan` (``pushr-plan/1``, docs/plan-format.md) and as the
upstream CL-CBS schedule YAML."""

from __future__ import annotations

from typing import Any

import numpy as np

from pushr.models.pose import wrap_angle
from pushr.planning.clcbs import PlanResult
from pushr.planning.plan import Plan, PlanBlock, PlanCar, PlanObstacle, RobotPath
from pushr.util.strict_yaml import dump_yaml


def plan_from_result(result: PlanResult) -> Plan:
    """The plan of a planner's result, built directly (the same values a round trip through its JSON gives)."""
    cfg = result.config
    car = cfg.car
    scenario = result.scenario
    phases = cfg.phase_limits()
    if not any("goto" in t.phases for t in result.trajectories.values()):
        del phases["goto"]  # only navigation plans list it: the files of pushing plans stay as they were
    blocks = scenario.blocks
    xmin, ymin, xmax, ymax = scenario.workspace.arena.as_list()
    paths = {}
    for robot, traj in result.trajectories.items():
        paths[robot] = RobotPath(
            robot,
            np.array([round(k * cfg.dt, 9) for k in range(traj.length)], dtype=float),
            np.array([[float(v) for v in traj.poses[k]] for k in range(traj.length)], dtype=float).reshape(-1, 3),
            tuple(traj.phases[k] for k in range(traj.length)),
            tuple(blocks[b].id if b >= 0 else None for b in (traj.blocks[k] for k in range(traj.length))),
        )
    return Plan(
        scenario=scenario.to_dict(),
        arena=(xmin, ymin, xmax, ymax),
        obstacles=tuple(
            PlanObstacle(o.id, (o.center[0], o.center[1]), (o.size[0], o.size[1]), o.yaw)
            for o in scenario.workspace.obstacles
        ),
        blocks=tuple(
            PlanBlock(b.id, b.start, b.goal, b.size, b.push_heading, car.axle_to_block(b.size)) for b in blocks
        ),
        robot_ids=tuple(scenario.robot_ids),
        dt=cfg.dt,
        assignment={robot: tuple(ids) for robot, ids in result.assignment.items()},
        car=PlanCar(car.wheelbase, car.width, car.front, car.rear_overhang, car.v_max),
        phases=phases,
        paths=paths,
        statistics={
            "runtime_s": result.runtime_s,
            "makespan_s": result.makespan_s,
            "cost": result.cost,
            "high_level_expanded": result.high_level_expanded,
            "low_level_expanded": result.low_level_expanded,
            "staging": result.staging,
            "clearance_m": result.config.clearance,
        },
    )


def plan_to_dict(result: PlanResult) -> dict[str, Any]:
    """The plan as a ``pushr-plan/1`` document."""
    return plan_from_result(result).to_dict()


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
