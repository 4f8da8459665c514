"""When a run is over: the settle time after a robot's plan and the default time limit.

One definition for the three places that end runs: the simulated trial (:mod:`pushr.trial.run`), the lab
coordinator (:mod:`hardware_io.lab`) and each robot's node (:mod:`hardware_io.node`, which reports a robot
``finished``).  A property of executing a plan, so in the planning layer, below the simulator and the robots.
"""

from __future__ import annotations

FINISH_SETTLE_S = 2.0  # s a tracker keeps going after its plan ends before it counts as finished


def time_limit(makespan_s: float) -> float:
    """The default time limit (s) of a run whose plan takes ``makespan_s`` s: twice that plus 20 s."""
    return 2.0 * makespan_s + 20.0


__all__ = ["FINISH_SETTLE_S", "time_limit"]
