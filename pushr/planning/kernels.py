"""Loading the planner's compiled kernels before the planning clock starts.

The low level's collision queries (:mod:`pushr.planning.collision_kernel`) and its Reeds-Shepp shots
(:mod:`pushr.models.reeds_shepp`) are numba functions cached on disk: a process loads them on their first call
(about 0.3 s, mostly starting LLVM; the first run after an install compiles them, a few seconds, and writes the
cache).  Like the imports, that is the program starting, not planning: ``pushr plan`` calls :func:`load_kernels`
first and reports its time on its own (``kernel_load_s``), so ``runtime_s`` is the planning alone, as the C++
CL-CBS's ``runtime`` is its search alone.
"""

from __future__ import annotations

import time

import numpy as np

from pushr.models.reeds_shepp import cusp_fractions, path_between, path_poses
from pushr.planning.collision_kernel import overlapping_rows, static_free, violated_rows


def load_kernels() -> float:
    """Call every planner kernel once on a tiny input of the types the planner passes; the seconds it took."""
    started = time.perf_counter()
    pose = np.zeros(3)
    path = path_between(pose, np.array([1.0, 1.0, 1.0]), 1.0)
    path_poses(pose, path, 1.0, np.linspace(0.0, 1.0, 3))
    cusp_fractions(path)
    footprints = np.array([[[0.0, 0.0, 1.0, 0.0, 0.2, 0.1]]])  # one footprint of one box
    boxes = np.array([[0.1, 0.0, 1.0, 0.0, 0.2, 0.1]])
    radii = np.hypot(boxes[:, 4], boxes[:, 5])
    rows = np.zeros(1, dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    free = np.empty(1, dtype=bool)
    static_free(footprints, pose[None], 0.3, np.array([-1.0, -1.0, 1.0, 1.0]), boxes, radii, np.zeros((0, 3)),
                np.zeros(0), free)  # fmt: skip
    violated_rows(footprints, rows, 0.3, boxes, radii, rows, rows, rows, rows, none, none, 1.0, 1, free)
    overlapping_rows(footprints, 0.3, boxes, radii, rows, rows, none, 1.0, 1)
    return time.perf_counter() - started
