"""An independent checker for grid multi-agent plans (shares nothing with pushr.assignment but the inputs).

Cells are (i, j) tuples; a plan is one list of cells per agent, index = time step.
"""

from __future__ import annotations

from collections.abc import Sequence

Cell = tuple[int, int]


def check_plan(
    dims: tuple[int, int],
    obstacles: set[Cell],
    starts: Sequence[Cell],
    waypoints: Sequence[Sequence[Cell]],  # per agent; [] for an agent without a task
    reserved: Sequence[bool],  # per agent: is its first waypoint a block until it gets there?
    paths: Sequence[Sequence[Cell]],
    standing: set[Cell] = frozenset(),  # block cells nobody may enter
) -> list[str]:
    """Every violation found (an empty list: the plan is valid)."""
    errors: list[str] = []
    nx, ny = dims
    horizon = max(len(p) for p in paths)

    def at(k: int, t: int) -> Cell:
        p = paths[k]
        return tuple(p[min(t, len(p) - 1)])  # type: ignore[return-value]

    arrival: dict[int, int] = {}
    for k, path in enumerate(paths):
        if tuple(path[0]) != tuple(starts[k]):
            errors.append(f"agent {k} starts at {path[0]}, not {starts[k]}")
        for t in range(1, len(path)):
            (a, b), (c, d) = path[t - 1], path[t]
            if abs(a - c) + abs(b - d) > 1:
                errors.append(f"agent {k} jumps {path[t - 1]} -> {path[t]} at t={t}")
            if not (0 <= c < nx and 0 <= d < ny) or (c, d) in obstacles or (c, d) in standing:
                errors.append(f"agent {k} enters blocked cell {(c, d)} at t={t}")
        # visits its waypoints in order and ends on the last
        visit, wps = 0, [tuple(w) for w in waypoints[k]]
        for t, cell in enumerate(path):
            if visit < len(wps) and tuple(cell) == wps[visit]:
                if visit == 0:
                    arrival[k] = t
                visit += 1
        if visit < len(wps):
            errors.append(f"agent {k} visits only {visit} of its {len(wps)} waypoints")
        if wps and tuple(path[-1]) != wps[-1]:
            errors.append(f"agent {k} ends at {path[-1]}, not {wps[-1]}")
    for t in range(horizon):
        for i in range(len(paths)):
            for j in range(i + 1, len(paths)):
                if at(i, t) == at(j, t):
                    errors.append(f"agents {i}, {j} both at {at(i, t)} at t={t}")
                if (
                    t + 1 < horizon
                    and at(i, t) == at(j, t + 1)
                    and at(j, t) == at(i, t + 1)
                    and at(i, t) != at(i, t + 1)
                ):
                    errors.append(f"agents {i}, {j} swap {at(i, t)} <-> {at(j, t)} at t={t}")
        for owner, wps in enumerate(waypoints):
            if wps and reserved[owner] and t < arrival.get(owner, horizon):
                for j in range(len(paths)):
                    if j != owner and at(j, t) == tuple(wps[0]):
                        errors.append(f"agent {j} in agent {owner}'s block cell {wps[0]} at t={t} before pickup")
    return errors


def plan_cost(paths: Sequence[Sequence[Cell]], waypoints: Sequence[Sequence[Cell]]) -> int:
    """Sum of costs: every step costs 1 until the agent has visited all waypoints and stays on the last forever
    (an agent without a task: until its last move)."""
    total = 0
    for path, wps in zip(paths, waypoints, strict=True):
        cells = [tuple(c) for c in path]
        last = len(cells) - 1
        while last > 0 and cells[last - 1] == cells[-1]:
            last -= 1
        if wps:
            # the agent must still have completed its waypoints by the time it settles
            total += last
        else:
            total += sum(1 for t in range(1, len(cells)) if cells[t] != cells[t - 1])
    return total
