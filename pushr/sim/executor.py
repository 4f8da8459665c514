"""The executor: runs one controller per robot against a plant at a fixed rate and logs the trial.

Each period: the plant is measured; every robot's controller gets an :class:`~pushr.control.base.Observation`
with the time since the plan started, its own measured pose and speed, and the *other* robots' measured poses
and velocities (never their plans); the commands are applied together and the plant advances one period.
Logged per period: time, true poses, commands, solve times and solver statuses.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..control.base import Controller, Observation
from .plant import Plant


@dataclass
class TrialLog:
    """What happened, per control period k (``times[k]`` s after the plan started, before the step).

    ``poses[k]`` ``(n, 3)`` true poses at ``times[k]``; ``commands[k]`` ``(n, 2)`` what each controller
    returned from that period's measurement; ``solve_ms[k]`` ``(n,)``; ``statuses[i]`` counts robot i's
    solver statuses.  ``final_poses`` are the true poses after the last step.
    """

    robots: tuple[str, ...]
    times: NDArray[np.float64]
    poses: NDArray[np.float64]
    commands: NDArray[np.float64]
    solve_ms: NDArray[np.float64]
    final_poses: NDArray[np.float64]
    statuses: list[dict[str, int]] = field(default_factory=list)

    @property
    def all_poses(self) -> NDArray[np.float64]:
        """True poses at every period boundary, including after the last step: ``(K + 1, n, 3)``."""
        return np.concatenate([self.poses, self.final_poses[None]], axis=0)


def execute(
    robots: Sequence[str],
    controllers: Sequence[Controller],
    plant: Plant,
    duration: float,
    progress: Callable[[int], None] | None = None,
    hold_s: Sequence[float] | None = None,
) -> TrialLog:
    """Run ``controllers`` (one per robot, in the plant's robot order) for ``duration`` seconds.

    ``progress(k)`` is called every period (e.g. to advance a progress bar).  The rate is the plant's ``dt``.
    ``hold_s[i]`` (s) holds robot i's motors stopped until that time, a disturbance the controller is not told
    about (a robot that starts late): it is still called, its commands are logged, but stops are applied.
    """
    if len(robots) != len(controllers):
        raise ValueError(f"{len(robots)} robots but {len(controllers)} controllers")
    steps = int(round(duration / plant.dt))
    n = len(controllers)
    times = np.arange(steps, dtype=float) * plant.dt
    poses = np.empty((steps, n, 3))
    commands = np.empty((steps, n, 2))
    solve_ms = np.empty((steps, n))
    statuses: list[dict[str, int]] = [{} for _ in range(n)]
    index = np.arange(n)
    hold = np.zeros(n) if hold_s is None else np.asarray(hold_s, dtype=float)
    for k in range(steps):
        poses[k] = plant.true_poses
        m = plant.measure()
        for i, controller in enumerate(controllers):
            rest = index != i
            cmd = controller(
                Observation(float(times[k]), m.poses[i], float(m.speeds[i]), m.poses[rest], m.velocities[rest])
            )
            commands[k, i] = (cmd.v, cmd.steer)
            diag = controller.diagnostics
            solve_ms[k, i] = diag.solve_ms
            statuses[i][diag.status] = statuses[i].get(diag.status, 0) + 1
        plant.apply(np.where((times[k] < hold)[:, None], 0.0, commands[k]))
        if progress is not None:
            progress(k)
    return TrialLog(tuple(robots), times, poses, commands, solve_ms, plant.true_poses, statuses)
