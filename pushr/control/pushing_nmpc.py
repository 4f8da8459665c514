"""A pushing-aware nonlinear MPC: while pushing, the car's motion is kept inside the block's motion cone.

The paper's MPCs hold the steering to a constant clip ``phi_push`` while pushing (0.17 rad).  This controller
(``pushing-nmpc``) is the NMPC of :mod:`pushr.control.nmpc` with, at every step ``k`` of the horizon whose plan
phase is ``push``:

- the steering bound lifted to the car's ``steer_max``;
- four constraints ``m_i(V_k) >= 0``, the margins of the block twist ``V_k`` to the facets of the motion cone:
  the *same* CasADi expressions the stable-pushing derivation builds
  (:func:`pushing_mechanics.derivation.motion_cone_expressions`, not re-typed formulas), for the assumed ``mu``,
  the pushed block's half side ``a``, the limit surface's ``c`` and the contact segment on the face (``a``, ``c``
  and ``D`` are parameters of each call: each block at its own size, ``RobotPlan.axle_to_block_for``); ``V_k`` is the
  bumper's twist at the block for the control ``U_k = (v, steer)``:
  ``omega = v tan(steer) / L``, ``V = (v - omega e, omega D, omega)`` (block frame, ``D`` rear axle to block
  centre, ``e`` the block's lateral offset along the bumper, positive left);
- a cost on the block's position: ``w_block |b_k - b_ref,k|^2`` with ``b = (x, y) + D h(yaw) + e n(yaw)`` and the
  reference block position on the plan's pose at that time (``e = 0``).

So the controller may turn exactly as tightly as the configured ``mu`` and the current offset allow (for a
centred block at ``mu`` = 0.25: R_min = D / mu = 1.64 m, 0.175 rad, against the clip's 0.17 rad; with an offset
``e`` the two sides differ: R_left = D / mu + e, R_right = D / mu - e, where the friction condition binds).

That is the quasistatic stable set (``stable_set="quasistatic"``, the default).  With
``stable_set="speed-aware"`` the four rows are instead the margins of the *speed-aware* stable set
(:func:`pushing_mechanics.derivation.speed_aware_expressions`: the bumper also supplies the block's centripetal
force, against block-floor friction ``floor_mu``): the motion cone's margins of the effective twist
``V + |V|_c / (floor_mu g) omega (-V_y, V_x, 0)`` with ``V`` as above.  The speed is the decision variable ``v``
of each step, so the constraint couples speed and steering: at 0.4 m/s and ``mu`` 0.25 a centred block allows
R >= 1.875 m (0.153 rad), at 0.1 m/s 1.655 m (0.173 rad); it is smooth (|V|_c is smoothed at V = 0, where a
push step may stand still and every margin is 0).

The offset ``e`` (m) is a parameter of each call: ``offset="observed"`` (the default) takes the observation's
``lateral_offset`` where the executor provides it (the simulators, from their contact state; the lab's onboard
loop, from motion capture of the plan's blocks) and else 0 (no block on the bumper); ``offset="centred"`` always
assumes 0.

Each call's push steps and pushed block follow from its time and along-track position alone
(:meth:`PushingNMPC.push_horizon`): nothing is carried from one method or call to the next.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from pushing_mechanics.derivation import GRAVITY_M_S2, motion_cone_expressions, speed_aware_expressions
from pushing_mechanics.geometry import pressure_c
from pushr.control.base import Observation
from pushr.control.nmpc import NonlinearMPC
from pushr.planning.plan import RobotPlan

STABLE_SETS = ("quasistatic", "speed-aware")


class PushingNMPC(NonlinearMPC):
    """See the module docstring; ``mu``: the bumper-block friction assumed; ``pressure``: the block's support
    pressure distribution (``pushing_mechanics.geometry.pressure_c``); ``block_weight``: the block position
    cost (per m^2); ``stable_set``: the push constraints' stable set, ``quasistatic`` (the motion cone) or
    ``speed-aware`` (the motion cone of the effective twist, with the block-floor friction ``floor_mu``); other
    arguments as :class:`NonlinearMPC`."""

    name = "pushing-nmpc"

    def __init__(
        self,
        plan: RobotPlan,
        mu: float = 0.25,
        pressure: str | float = "uniform-square",
        offset: Literal["centred", "observed"] = "observed",
        block_weight: float = 20.0,
        stable_set: Literal["quasistatic", "speed-aware"] = "quasistatic",
        floor_mu: float = 0.3,
        **kwargs: Any,
    ) -> None:
        if not (math.isfinite(mu) and mu > 0.0):
            raise ValueError(f"mu must be > 0, got {mu!r}")
        if offset not in ("centred", "observed"):
            raise ValueError(f"offset must be 'centred' or 'observed', got {offset!r}")
        if stable_set not in STABLE_SETS:
            raise ValueError(f"stable_set must be 'quasistatic' or 'speed-aware', got {stable_set!r}")
        if not (math.isfinite(floor_mu) and floor_mu > 0.0):
            raise ValueError(f"floor_mu must be > 0, got {floor_mu!r}")
        self.mu = float(mu)
        self.stable_set = stable_set
        self.floor_mu = float(floor_mu)
        # Per block id (None: a block the plan does not list): (a half side m, c m, D rear axle to centre m).
        self.geometry: dict[str | None, tuple[float, float, float]] = {}
        for block in (None, *plan.axle_to_block):
            size = plan.size_for(block)
            if size <= 0.0:
                raise ValueError(
                    f"the plan's block offset {plan.axle_to_block_for(block)} m puts the block inside the car"
                )
            self.geometry[block] = (0.5 * size, pressure_c(pressure, size), plan.axle_to_block_for(block))
        self.half_side, self.c, self.block_distance = self.geometry[None]  # a block the plan does not list
        self.offset_mode = offset
        self.block_weight = float(block_weight)
        self._step_push = np.array([phase == "push" for phase in plan.phases], dtype=bool)  # per plan step
        self._push_cache: tuple[tuple[float, float | None], NDArray[np.bool_], tuple[float, float, float]] | None
        self._push_cache = None  # the latest push_horizon's arguments and result
        super().__init__(plan, **kwargs)

    # ---- the NLP's extra parts ----
    def _extra_parameters(self) -> ca.SX:
        # per step: pushing (0/1); then the offset e (m), mu, and the pushed block's a, c and D (m)
        return ca.SX.sym("push", self.horizon + 5)

    def twist(self, v: Any, steer: Any, e: Any, d: Any = None) -> tuple[Any, Any, Any]:
        """The bumper's twist at the block (block frame) for the control (v m/s, steer rad), offset e (m) and
        rear axle to block centre ``d`` (m; default that of a block the plan does not list)."""
        omega = v * ca.tan(steer) / self.car.wheelbase
        return (v - omega * e, omega * (self.block_distance if d is None else d), omega)

    def _extra_terms(
        self, k: int, x_next: ca.SX, u: ca.SX, ref: ca.SX, params: ca.SX
    ) -> tuple[list[ca.SX], list[ca.SX]]:
        h = self.horizon
        pushing, e, mu = params[k], params[h], params[h + 1]
        a, c, d = params[h + 2], params[h + 3], params[h + 4]
        half_width = 0.5 * self.car.width
        y_lo, y_hi = ca.fmax(-a, -half_width - e), ca.fmin(a, half_width - e)  # the contact segment on the face
        twist = self.twist(u[0], u[1], e, d)
        if self.stable_set == "speed-aware":
            margins = speed_aware_expressions(twist, mu, a, c, self.floor_mu, GRAVITY_M_S2, y_lo, y_hi)
        else:
            margins = motion_cone_expressions(twist, mu, a, c, y_lo, y_hi)
        # A step that does not push has rows 1 >= 0, never active: rows 0 >= 0 (zero gradient, at their bound)
        # would make an active-set QP's working set singular.
        rows = [pushing * margins[key] + (1.0 - pushing) for key in sorted(margins)]
        bx = x_next[0] + d * ca.cos(x_next[2]) - e * ca.sin(x_next[2])
        by = x_next[1] + d * ca.sin(x_next[2]) + e * ca.cos(x_next[2])
        rx, ry = ref[0] + d * ca.cos(ref[2]), ref[1] + d * ca.sin(ref[2])
        root = pushing * math.sqrt(self.block_weight)  # pushing is 0 or 1: the cost pushing w |b - b_ref|^2
        return rows, [root * (bx - rx), root * (by - ry)]

    def push_horizon(
        self, t: float, s_now: float | None = None
    ) -> tuple[NDArray[np.bool_], tuple[float, float, float]]:
        """Per step of the horizon at time ``t`` (s): whether it pushes (the plan's phase then, and for step 0 also
        where the robot is, ``s_now`` m along its path); and the geometry (a, c, D in m) of the block pushed in this
        horizon (the first push step's; an unlisted block's when none is)."""
        key = (t, s_now)
        if self._push_cache is not None and self._push_cache[0] == key:  # _limits and the parameters ask alike
            return self._push_cache[1].copy(), self._push_cache[2]
        plan = self.plan
        times = t + self.dt * np.arange(self.horizon)
        steps = np.clip(np.floor(times / plan.dt + 1e-9).astype(int), 0, len(plan.phases) - 1)
        mask = self._step_push[steps]  # a new array (fancy indexing)
        mask[0] |= self.reference.pushing(t, s_now)
        block = plan.blocks[int(steps[np.argmax(mask)])] if mask.any() else None
        geometry = self.geometry.get(block, self.geometry[None])
        self._push_cache = (key, mask, geometry)
        return mask.copy(), geometry

    def _limits(self, t: float, s_now: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        steer, v_min = super()._limits(t, s_now)
        mask, _ = self.push_horizon(t, s_now)
        # Where the motion cone holds the motion, the steering may go to the car's limit.
        return np.where(mask, self.car.steer_max, steer), np.where(mask, 0.0, v_min)

    def _extra_parameter_values(self, obs: Observation, t: float, s_now: float | None = None) -> NDArray[np.float64]:
        mask, (half_side, c, distance) = self.push_horizon(t, s_now)
        e = obs.lateral_offset if self.offset_mode == "observed" and obs.lateral_offset is not None else 0.0
        return np.concatenate([mask.astype(float), [e, self.mu, half_side, c, distance]])
