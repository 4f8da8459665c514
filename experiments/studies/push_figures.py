"""The pushing figures of a whole trial (``study: push``, ``pushr mpc compare-push``), kept in the store's
``study_metrics``.

- ``slip_max_m``: the block slip along the bumper, the largest change of a block's lateral offset within one
  contact (m; a block that slid off reaches ~0.19 m) (:func:`bumper_slip`);
- ``blocks_lost``: blocks that slid or turned off a bumper;
- ``solve_ms_median``, ``solve_ms_p95``: the controller's solve time per call over every call of every robot
  (null when nothing ran), ``solve_ms_push_median`` the median of the calls made while that robot pushed a
  block (null without contact), and ``solve_ms``: :data:`SOLVE_SAMPLE` of the calls, evenly spaced, for the
  percentiles pooled over trials.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pushr.metrics.trial import finite_or_none
from pushr.sim.blocks import lateral_offsets
from pushr.sim.executor import TrialLog

SOLVE_SAMPLE = 400  # calls per trial kept for the pooled solve-time percentiles


def bumper_slip(log: TrialLog) -> float:
    """The largest slip of a block along a bumper within one contact (m): ``max |e(t) - e(t0)|`` over every
    contact episode (consecutive periods with the same pushing robot), ``e`` the block's lateral offset in the
    pushing car's frame.  0 for a trial without contact."""
    contact = log.all_block_contact
    poses, blocks = log.all_poses, log.all_block_poses
    worst = 0.0
    for j in range(contact.shape[1] if contact.ndim == 2 else 0):
        who = contact[:, j]
        k = np.flatnonzero(who >= 0)
        if not len(k):
            continue
        e = lateral_offsets(poses[k, who[k]], blocks[k, j])
        # a new episode where the pusher changes or the previous period had no contact
        new = np.ones(len(k), dtype=bool)
        new[1:] = (np.diff(k) > 1) | (who[k[1:]] != who[k[:-1]])
        episode = np.cumsum(new) - 1
        worst = max(worst, float(np.abs(e - e[new][episode]).max()))
    return worst


def _push_calls(log: TrialLog) -> NDArray[np.bool_]:
    """``(K, n)``: whether robot i was pushing a block during period k."""
    out = np.zeros(log.solve_ms.shape, dtype=bool)
    for j in range(log.block_contact.shape[1] if log.block_contact.ndim == 2 else 0):
        who = log.block_contact[:, j]
        k = np.flatnonzero(who >= 0)
        out[k, who[k]] = True
    return out


def figures(result: Any) -> dict[str, Any]:
    """The pushing figures (module docstring) of a :class:`pushr.trial.run.TrialResult`, JSON-ready."""
    log = result.log
    if log is not None and log.solve_ms.size:
        ms = log.solve_ms.ravel()
        push = log.solve_ms[_push_calls(log)]
        slip = bumper_slip(log)
        sample = ms[np.linspace(0, ms.size - 1, min(SOLVE_SAMPLE, ms.size)).astype(int)]
        med, p95 = float(np.median(ms)), float(np.percentile(ms, 95))
        push_med = float(np.median(push)) if push.size else None
    else:  # the trial did not run (planning failed)
        sample, slip, med, p95, push_med = np.zeros(0), 0.0, math.nan, math.nan, None
    return {
        "slip_max_m": float(slip),
        "blocks_lost": sum(1 for e in result.block_events if e.kind == "lost"),
        "solve_ms_median": finite_or_none(med),
        "solve_ms_p95": finite_or_none(p95),
        "solve_ms_push_median": push_med,
        "solve_ms": [float(x) for x in sample],
    }


__all__ = ["SOLVE_SAMPLE", "bumper_slip", "figures"]
