"""The rear-axle simple car, integrated exactly along arcs.

State ``[x, y, yaw]`` is the rear-axle centre in the world frame (m, m, rad,
CCW yaw in (-pi, pi]); control ``(v, steer)`` is the rear-axle speed (m/s,
negative = reverse) and the front-wheel steering angle (rad, positive = left):

    x' = v cos(yaw),  y' = v sin(yaw),  yaw' = v tan(steer) / L.

With constant control over a step the rear axle moves on a circular arc of
signed length ``s = v dt`` and curvature ``kappa = tan(steer) / L``.  The arc's
chord has length ``s * sinc(s kappa / 2)`` and direction ``yaw + s kappa / 2``;
that closed form is exact for every curvature including zero, so there is no
straight-line special case and no integration error.

Every function is vectorized: leading dimensions of states and controls
broadcast, so thousands of rollouts cost one numpy call per step.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushr.models.pose import wrap_angle


def _sinc(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """sin(x)/x with sinc(0) = 1 (numpy's sinc is normalized by pi)."""
    return np.sinc(x / math.pi)


def state_derivative(states: ArrayLike, v: ArrayLike, steer: ArrayLike, wheelbase: float) -> NDArray[np.float64]:
    """Continuous-time dynamics ``d[x, y, yaw]/dt`` for states ``(..., 3)``."""
    states = np.asarray(states, dtype=float)
    v = np.asarray(v, dtype=float)
    yaw = states[..., 2]
    return np.stack(
        np.broadcast_arrays(v * np.cos(yaw), v * np.sin(yaw), v * np.tan(steer) / wheelbase),
        axis=-1,
    )


def arc_step(states: ArrayLike, distance: ArrayLike, curvature: ArrayLike) -> NDArray[np.float64]:
    """Move states ``(..., 3)`` along arcs of signed length ``distance`` (m) and ``curvature`` (1/m).

    Negative ``distance`` drives in reverse along the same circle; positive
    curvature turns left when driving forward.  Exact for any arc, including
    full circles (``distance * curvature = 2 pi`` returns to the start).
    """
    states = np.asarray(states, dtype=float)
    s = np.asarray(distance, dtype=float)
    k = np.asarray(curvature, dtype=float)
    half_turn = 0.5 * s * k
    chord = s * _sinc(half_turn)
    direction = states[..., 2] + half_turn
    return np.stack(
        np.broadcast_arrays(
            states[..., 0] + chord * np.cos(direction),
            states[..., 1] + chord * np.sin(direction),
            wrap_angle(states[..., 2] + 2.0 * half_turn),
        ),
        axis=-1,
    )


def step(states: ArrayLike, v: ArrayLike, steer: ArrayLike, dt: float, wheelbase: float) -> NDArray[np.float64]:
    """Advance states ``(..., 3)`` by ``dt`` seconds under constant ``(v, steer)``."""
    v = np.asarray(v, dtype=float)
    return arc_step(states, v * dt, np.tan(steer) / wheelbase)


def rollout(
    states: ArrayLike, controls: ArrayLike, dt: float, wheelbase: float, wrap_yaw: bool = True
) -> NDArray[np.float64]:
    """Roll out control sequences from initial states.

    ``states`` is ``(..., 3)``; ``controls`` is ``(..., T, 2)`` with columns
    ``(v, steer)``, held constant over each step of ``dt`` seconds.  Returns
    ``(..., T + 1, 3)``: the initial state followed by the state after each step;
    with ``wrap_yaw=False`` the headings are continued from the initial one without wrapping (for optimizers).

    No loop over time: step ``t`` starts at heading ``yaw0 + sum of earlier
    turns``, so headings and chord displacements are cumulative sums.
    """
    states = np.asarray(states, dtype=float)
    controls = np.asarray(controls, dtype=float)
    distance = controls[..., 0] * dt
    turn = distance * np.tan(controls[..., 1]) / wheelbase  # heading change of each step
    lead = np.broadcast_shapes(states.shape[:-1], controls.shape[:-2])
    horizon = controls.shape[-2]
    out = np.empty(lead + (horizon + 1, 3))
    yaw = states[..., 2, None] + np.cumsum(turn, axis=-1)  # unwrapped heading after each step
    yaw_before = np.concatenate([np.broadcast_to(states[..., 2, None], yaw.shape[:-1] + (1,)), yaw[..., :-1]], -1)
    chord = distance * _sinc(0.5 * turn)
    direction = yaw_before + 0.5 * turn
    out[..., 0, :] = states
    out[..., 1:, 0] = states[..., 0, None] + np.cumsum(chord * np.cos(direction), axis=-1)
    out[..., 1:, 1] = states[..., 1, None] + np.cumsum(chord * np.sin(direction), axis=-1)
    out[..., 1:, 2] = wrap_angle(yaw) if wrap_yaw else yaw
    return out


def arc_samples(state: ArrayLike, distance: ArrayLike, curvature: ArrayLike, n: int) -> NDArray[np.float64]:
    """``n + 1`` evenly spaced states along each arc, start and end included.

    ``state`` is ``(..., 3)``; returns ``(..., n + 1, 3)``.  Used to check a
    motion between two states, not only its end points.
    """
    fractions = np.linspace(0.0, 1.0, n + 1)
    state = np.asarray(state, dtype=float)
    distance = np.asarray(distance, dtype=float)[..., None] * fractions
    curvature = np.asarray(curvature, dtype=float)[..., None]
    return arc_step(state[..., None, :], distance, curvature)
