"""Physics-engine check of the quasistatic stable-pushing prediction (pybullet).

A car-like pusher with a flat front bumper drives a constant-curvature arc at constant speed with a cube sitting
flush on the bumper.  We measure how far the cube slips along the bumper and how much it turns relative to the
bumper over a fixed travelled distance, and find by bisection the smallest turning radius at which the push stays
stable.  The result is compared (by the caller) with the ellipsoidal-limit-surface prediction
``R_min = max(D/mu, D + c**2/a)``, its speed-aware form (``limits.speed_aware_limit``: the bumper also supplies the
cube's centripetal force) and that form's first-order estimate ``R_min ~ (D + v**2/(floor_mu*g))/mu``.

Units are SI throughout (m, s, kg, rad, N).  Frames:

* world frame: z up, the floor is the plane z = 0; at t = 0 the car's rear-axle centre is at the origin heading +x;
* car (pusher) frame: origin at the rear-axle centre, +x forward, +y left, z up.  The bumper face is the plane
  x = wheelbase + bumper_offset; the cube's flush position has its centre at x = D = wheelbase + bumper_offset +
  block_size/2, y = lateral_offset.

Choices (docs/pushing.md, "Checked in a physics engine"), all measured
with pybullet 3.2.7:

* Every run uses its own pybullet client in DIRECT mode (connect ... disconnect), so runs do not share state, can run
  in parallel processes, and the same inputs give the same numbers.
* The pusher is only its bumper: a thin, heavy, *dynamic* box whose base pose is reset every step to the exact arc
  pose and whose base velocity is set to the chord velocity to the next pose (and the arc's heading rate), so the
  contact solver sees the true relative motion.  A JOINT_FIXED constraint driven by changeConstraint was measured to
  add 1.5-2 mm of false slip; a mass-0 (static) body would present zero velocity to the solver.
* pybullet multiplies the two bodies' friction coefficients, so the bumper gets lateralFriction = mu and the cube
  1.0, giving a bumper-cube coefficient of mu.
* Floor friction (default ``"coulomb-grid"``): pybullet's own cone friction for multibodies solves two fixed world
  directions with different effective masses, so a cube turned relative to the world axes feels friction pointing
  the wrong way and is pushed sideways on the bumper (empirical R_min 1.1-1.8x the ellipsoid value).  We therefore
  make the floor frictionless and apply Coulomb friction by hand at a grid of support points, each opposing its own
  sliding velocity (measured 0.98-1.01x the ellipsoid value at 0.1 m/s).  ``"pybullet"`` keeps the engine's own floor
  friction for comparison; it is the mode the notes found unreliable (the cube is pushed sideways; 1.1-1.8x larger
  empirical R_min).

Two further choices were measured while writing this module: the floor is a large static box, not a GEOM_PLANE (see
``FLOOR_HALF_EXTENTS_M``), and the bumper's weight is cancelled by an external force every step, so that during the
contact solve the bumper has no vertical velocity (-g*dt) that friction would pass on to the cube.

Measured with the defaults (0.4 m/s, coulomb-grid, floor_mu 0.3): the empirical R_min is 1.11-1.23x the ellipsoid
value for mu = 0.2-0.8 and 0.98-1.09x the speed-corrected estimate; at 0.1 m/s it is 1.00-1.01x the ellipsoid
value (mu = 0.25, 0.3).  Against the speed-aware prediction it is 0.97-1.02x for mu = 0.2-0.8 at 0.1, 0.25 and
0.4 m/s.  One 2 m run takes about 0.1 s at 0.4 m/s (0.3-0.5 s at 0.1 m/s).
"""

from __future__ import annotations

import math
import numbers
import os
import time
from dataclasses import dataclass, fields
from importlib import import_module
from types import ModuleType

import numpy as np


def import_pybullet_quietly() -> ModuleType:
    """Import pybullet without its C-level "pybullet build time" banner on stderr (it would break one-line errors)."""
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            return import_module("pybullet")
    finally:
        os.dup2(saved, 2)
        os.close(saved)


_import_pybullet_quietly = import_pybullet_quietly  # the former private name

p = import_pybullet_quietly()

__all__ = [
    "BUMPER_HEIGHT_FRACTION",
    "BUMPER_MASS_KG",
    "BUMPER_THICKNESS_M",
    "FLOOR_FRICTION_MODES",
    "FLOOR_HALF_EXTENTS_M",
    "GRAVITY_M_S2",
    "INITIAL_GAP_M",
    "LOSS_GAP_M",
    "RAMP_TIME_S",
    "SLIP_THRESHOLD_M",
    "MinRadiusResult",
    "PushRun",
    "PushSetup",
    "apply_grid_friction",
    "empirical_min_radius",
    "import_pybullet_quietly",
    "push_arc",
    "set_contact_dynamics",
    "support_points",
]

SLIP_THRESHOLD_M = 0.01
"""A run is stable if the cube is never lost and its slip along the bumper stays below this (m).  1 cm is a tenth
of the cube's side.  Well above R_min the slip over 2 m is below 0.5 mm; within a few per cent above it the cube
creeps a few millimetres; below it the cube slides steadily toward the outside of the turn (centimetres per metre)
and at half R_min it leaves the bumper within a metre of arc."""

LOSS_GAP_M = 0.02
"""The cube counts as lost once its centre is more than this far (m) ahead of its flush position, car frame +x."""

INITIAL_GAP_M = 0.0005
"""Gap (m) between bumper face and cube at t = 0, so the bodies do not start interpenetrating."""

RAMP_TIME_S = 0.2
"""The rear-axle speed ramps linearly from 0 to the set speed over this time (s).  The path is the same arc of the
requested radius throughout; only the speed along it ramps, which avoids an impact at full speed at t = 0."""

BUMPER_THICKNESS_M = 0.02
"""Thickness (m, car x) of the bumper box; its front face is the bumper face."""

BUMPER_HEIGHT_FRACTION = 0.8
"""The bumper box spans block_size*(1 -/+ this)/2 in z: it covers the middle of the cube's side and its centre is at
the cube's centre height (so it applies no tipping moment), and it never touches the floor."""

BUMPER_MASS_KG = 1000.0
"""Bumper mass (kg): heavy compared with the cube so the contact barely perturbs it between pose resets."""

FLOOR_HALF_EXTENTS_M = (100.0, 100.0, 5.0)
"""The floor is a static box with its top face at z = 0 (as pybullet_data's plane.urdf).  Not a GEOM_PLANE: box-plane
contact adds one manifold point per step and a sliding cube keeps only 1-2 of them, so it sank ~1 mm, tilted and
slipped 4 cm along the bumper over 2 m at R = 3 m, mu = 0.3 (measured); box-box contact gives all four corners every
step (slip < 0.3 mm there)."""

GRAVITY_M_S2 = 9.81
"""Magnitude of gravity (m/s^2), acting along world -z."""

FLOOR_FRICTION_MODES = ("coulomb-grid", "pybullet")


@dataclass(frozen=True)
class PushSetup:
    """One pushing configuration: friction, cube, car geometry, motion and simulation settings (SI units).

    Lengths are in the car frame (origin rear-axle centre, +x forward, +y left).  ``mu`` is the bumper-cube friction
    coefficient, ``floor_mu`` the cube-floor one.  ``speed`` is the rear-axle speed along the arc and ``distance``
    the rear-axle arc length driven per run.  ``floor_friction`` selects how floor friction is modelled (see the
    module docstring); ``support_grid`` is n for the n x n support points of ``"coulomb-grid"``.
    """

    mu: float
    block_size: float = 0.1
    block_mass: float = 0.6
    floor_mu: float = 0.3
    wheelbase: float = 0.29
    bumper_offset: float = 0.07
    car_width: float = 0.25
    lateral_offset: float = 0.0
    speed: float = 0.4
    distance: float = 2.0
    dt: float = 1.0 / 240.0
    floor_friction: str = "coulomb-grid"
    support_grid: int = 5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("floor_friction", "support_grid"):
                continue
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(f"{f.name}: must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"{f.name}: must be finite, got {value!r}")
        positive = ("mu", "block_size", "block_mass", "wheelbase", "car_width", "speed", "distance", "dt")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)!r}")
        for name in ("floor_mu", "bumper_offset"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)!r}")
        if self.car_width < self.block_size:
            raise ValueError(f"car_width: the bumper ({self.car_width!r} m) must span the cube ({self.block_size!r} m)")
        if abs(self.lateral_offset) > self.block_size / 2:
            raise ValueError(
                f"lateral_offset: |{self.lateral_offset!r}| exceeds block_size/2 = {self.block_size / 2!r}"
            )
        if self.dt > 0.05:
            raise ValueError(f"dt: {self.dt!r} s is too coarse for contact dynamics (must be <= 0.05)")
        if self.floor_friction not in FLOOR_FRICTION_MODES:
            raise ValueError(f"floor_friction: {self.floor_friction!r} is not one of {FLOOR_FRICTION_MODES}")
        if isinstance(self.support_grid, bool) or not isinstance(self.support_grid, int) or self.support_grid < 1:
            raise ValueError(f"support_grid: must be an integer >= 1, got {self.support_grid!r}")

    @property
    def axle_to_block(self) -> float:
        """D (m): rear-axle centre to cube centre when flush, car frame +x."""
        return self.wheelbase + self.bumper_offset + self.block_size / 2


@dataclass(frozen=True, kw_only=True)
class PushRun:
    """Outcome of one arc push (``push_arc``).

    Slip is the cube centre's car-frame y minus its value at the start (m, +left); rotation is the cube's yaw minus
    the car's yaw, wrapped to (-pi, pi] (rad).  ``travelled_m`` is the rear-axle arc length driven before the cube
    was lost (or the whole distance); ``steps`` the simulation steps taken; ``wall_s`` the wall-clock time (s).
    """

    radius_m: float
    turn: int
    max_slip_m: float
    final_slip_m: float
    max_rotation_rad: float
    lost: bool
    travelled_m: float
    steps: int
    wall_s: float

    @property
    def stable(self) -> bool:
        """Not lost and max |slip| below ``SLIP_THRESHOLD_M``."""
        return not self.lost and self.max_slip_m < SLIP_THRESHOLD_M


@dataclass(frozen=True)
class MinRadiusResult:
    """Outcome of ``empirical_min_radius``.

    ``bracket`` is (largest radius found unstable, smallest found stable) in m; ``r_min_m`` is its upper end.
    ``runs`` holds every run made, in order; ``wall_s`` is the total wall-clock time (s).
    """

    r_min_m: float
    bracket: tuple[float, float]
    runs: tuple[PushRun, ...]
    wall_s: float


def _arc_length(t: float, speed: float) -> float:
    """Rear-axle arc length (m) at time t (s): linear speed ramp over RAMP_TIME_S, then constant ``speed``."""
    if t < RAMP_TIME_S:
        return speed * t * t / (2.0 * RAMP_TIME_S)
    return speed * (t - RAMP_TIME_S / 2.0)


def _travel_time(distance: float, speed: float) -> float:
    """Time (s) for the rear axle to travel ``distance`` m under ``_arc_length`` (inverse of it)."""
    if distance <= speed * RAMP_TIME_S / 2.0:
        return math.sqrt(2.0 * distance * RAMP_TIME_S / speed)
    return distance / speed + RAMP_TIME_S / 2.0


def _car_pose(arc: float, radius: float, turn: int) -> tuple[float, float, float]:
    """World pose (x, y, yaw) of the rear-axle centre after ``arc`` m along the circle of ``radius`` m, turning
    ``turn`` (+1 left, -1 right), starting at the origin heading +x."""
    phi = arc / radius
    return radius * math.sin(phi), turn * radius * (1.0 - math.cos(phi)), turn * phi


def support_points(block_size: float, n: int) -> np.ndarray:
    """(n*n, 3) support points (m) on the bottom face of a cube of side ``block_size``, cube body frame: the centres of
    an n x n grid of equal cells, so each point stands for an equal share of a uniform pressure distribution."""
    s = block_size
    u = (np.arange(n) + 0.5) / n * s - s / 2
    gx, gy = np.meshgrid(u, u, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel(), np.full(n * n, -s / 2)])


def _support_points(setup: PushSetup) -> np.ndarray:
    """``support_points`` of ``setup``'s cube and grid."""
    return support_points(setup.block_size, setup.support_grid)


def _apply_grid_friction(cube: int, points: np.ndarray, setup: PushSetup, cid: int) -> None:
    """``apply_grid_friction`` with ``setup``'s cube mass, floor friction and time step."""
    apply_grid_friction(cube, points, setup.block_mass, setup.floor_mu, setup.dt, cid)


def apply_grid_friction(cube: int, points: np.ndarray, mass: float, floor_mu: float, dt: float, cid: int) -> None:
    """Apply hand-made Coulomb floor friction to the cube for the coming step of ``dt`` s (world frame, N).

    ``points`` are the cube's support points (``support_points``), ``mass`` its mass (kg), ``floor_mu`` the
    cube-floor friction coefficient, ``cid`` the pybullet client.  Each support point i carries normal force
    N_i = m*g/n^2 and gets the horizontal force
    -floor_mu*N_i*v_i/|v_i|, v_i the horizontal world velocity of that point from the cube's linear and angular
    velocity.  Near zero speed the magnitude is capped at m_i*|v_i|/dt (m_i = m/n^2), the force that would stop that
    point's share of the mass within one step: this regularizes Coulomb's law (scale floor_mu*g*dt, 12 mm/s at the
    defaults, far below the pushing speed) and keeps the explicit force from reversing the sliding direction, which
    would make a resting cube chatter.  pybullet clears external forces after every stepSimulation, so this is
    called before every step.
    """
    pos, orn = p.getBasePositionAndOrientation(cube, physicsClientId=cid)
    lin, ang = p.getBaseVelocity(cube, physicsClientId=cid)
    rot = np.asarray(p.getMatrixFromQuaternion(orn), dtype=float).reshape(3, 3)
    arms = points @ rot.T
    wx, wy, wz = ang
    # horizontal part of v + w x r for every support point
    vx = lin[0] + wy * arms[:, 2] - wz * arms[:, 1]
    vy = lin[1] + wz * arms[:, 0] - wx * arms[:, 2]
    speed = np.hypot(vx, vy)
    n_points = len(points)
    normal = mass * GRAVITY_M_S2 / n_points
    stop = mass / n_points / dt
    scale = np.minimum(floor_mu * normal, stop * speed) / np.maximum(speed, 1e-12)
    forces = np.column_stack([-vx * scale, -vy * scale, np.zeros(n_points)])
    where = arms + np.asarray(pos, dtype=float)
    for force, point in zip(forces.tolist(), where.tolist(), strict=True):
        p.applyExternalForce(cube, -1, force, point, flags=p.WORLD_FRAME, physicsClientId=cid)


def set_contact_dynamics(body: int, lateral: float, cid: int) -> None:
    """Coulomb friction ``lateral`` only: no spinning/rolling friction, no restitution, no velocity damping.

    The quasistatic model has only Coulomb friction and perfectly inelastic contact, and pybullet's default velocity
    damping (0.04) would act as an extra drag on the cube."""
    p.changeDynamics(
        body,
        -1,
        lateralFriction=lateral,
        spinningFriction=0.0,
        rollingFriction=0.0,
        restitution=0.0,
        linearDamping=0.0,
        angularDamping=0.0,
        physicsClientId=cid,
    )


_set_contact_dynamics = set_contact_dynamics  # the former private name


def push_arc(setup: PushSetup, radius: float, turn: int = 1) -> PushRun:
    """Push the cube along an arc of ``radius`` m (rear-axle path), turning left (``turn`` = +1) or right (-1).

    The car's rear axle follows the circle exactly; the speed ramps up over RAMP_TIME_S and then stays at
    ``setup.speed`` until the rear axle has travelled ``setup.distance`` m.  Each step the cube's pose is expressed
    in the car frame; the run stops early once the cube is lost (its centre more than LOSS_GAP_M ahead of the flush
    position, or |y| beyond car_width/2 + block_size/2 so it is off the bumper).
    """
    if isinstance(radius, bool) or not isinstance(radius, numbers.Real) or not math.isfinite(radius) or radius <= 0:
        raise ValueError(f"radius: must be a finite number > 0, got {radius!r}")
    if turn not in (1, -1):
        raise ValueError(f"turn: must be +1 (left) or -1 (right), got {turn!r}")
    radius = float(radius)
    start = time.perf_counter()
    s = setup.block_size
    d_block = setup.axle_to_block
    face = setup.wheelbase + setup.bumper_offset
    bumper_x = face - BUMPER_THICKNESS_M / 2  # bumper box centre, car frame
    z_mid = s / 2
    lost_y = setup.car_width / 2 + s / 2

    cid = p.connect(p.DIRECT)
    try:
        p.setGravity(0.0, 0.0, -GRAVITY_M_S2, physicsClientId=cid)
        p.setTimeStep(setup.dt, physicsClientId=cid)
        # sorted broadphase pairs: the contact order (hence the Gauss-Seidel solve) does not depend on memory layout
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=cid)

        floor_shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=FLOOR_HALF_EXTENTS_M, physicsClientId=cid)
        plane = p.createMultiBody(
            0.0, floor_shape, basePosition=[0.0, 0.0, -FLOOR_HALF_EXTENTS_M[2]], physicsClientId=cid
        )
        cube = p.createMultiBody(
            setup.block_mass,
            p.createCollisionShape(p.GEOM_BOX, halfExtents=[s / 2] * 3, physicsClientId=cid),
            basePosition=[d_block + INITIAL_GAP_M, setup.lateral_offset, s / 2],
            physicsClientId=cid,
        )
        bumper_half = [BUMPER_THICKNESS_M / 2, setup.car_width / 2, BUMPER_HEIGHT_FRACTION * s / 2]
        bumper = p.createMultiBody(
            BUMPER_MASS_KG,
            p.createCollisionShape(p.GEOM_BOX, halfExtents=bumper_half, physicsClientId=cid),
            basePosition=[bumper_x, 0.0, z_mid],
            physicsClientId=cid,
        )
        p.setCollisionFilterPair(plane, bumper, -1, -1, 0, physicsClientId=cid)  # they never touch; make sure
        grid = setup.floor_friction == "coulomb-grid"
        # Floor friction with the cube is plane * cube = 0 (hand-made Coulomb grid) or floor_mu (pybullet's own).
        _set_contact_dynamics(plane, 0.0 if grid else setup.floor_mu, cid)
        _set_contact_dynamics(cube, 1.0, cid)
        _set_contact_dynamics(bumper, setup.mu, cid)  # bumper * cube = mu
        points = _support_points(setup)
        # Cancels the bumper's weight: otherwise gravity adds -g*dt (4 cm/s at 1/240 s) to its vertical velocity
        # before the contact solve, and friction would drag the cube down with it.
        lift = [0.0, 0.0, BUMPER_MASS_KG * GRAVITY_M_S2]

        def bumper_pose(arc: float) -> tuple[float, float, float]:
            x, y, yaw = _car_pose(arc, radius, turn)
            return x + bumper_x * math.cos(yaw), y + bumper_x * math.sin(yaw), yaw

        n_steps = math.ceil(_travel_time(setup.distance, setup.speed) / setup.dt - 1e-9)
        y_start = setup.lateral_offset
        max_slip = 0.0
        final_slip = 0.0
        max_rot = 0.0
        lost = False
        travelled = 0.0
        steps = 0
        arc0 = 0.0
        for k in range(n_steps):
            arc1 = min(_arc_length((k + 1) * setup.dt, setup.speed), setup.distance)
            # Kinematic drive: put the bumper exactly on the arc at t_k and give it the chord velocity to its pose at
            # t_k+1 (and the matching yaw rate), so the solver sees the true bumper motion and the integrator carries
            # the bumper to the next arc pose.
            bx0, by0, yaw0 = bumper_pose(arc0)
            bx1, by1, yaw1 = bumper_pose(arc1)
            p.resetBasePositionAndOrientation(
                bumper, [bx0, by0, z_mid], p.getQuaternionFromEuler([0.0, 0.0, yaw0]), physicsClientId=cid
            )
            p.resetBaseVelocity(
                bumper,
                [(bx1 - bx0) / setup.dt, (by1 - by0) / setup.dt, 0.0],
                [0.0, 0.0, (yaw1 - yaw0) / setup.dt],
                physicsClientId=cid,
            )
            p.applyExternalForce(bumper, -1, lift, [bx0, by0, z_mid], flags=p.WORLD_FRAME, physicsClientId=cid)
            if grid:
                _apply_grid_friction(cube, points, setup, cid)
            p.stepSimulation(physicsClientId=cid)
            steps += 1
            travelled = arc1
            arc0 = arc1

            # cube pose in the car frame at the commanded pose for the end of this step
            cx, cy, cyaw = _car_pose(arc1, radius, turn)
            pos, orn = p.getBasePositionAndOrientation(cube, physicsClientId=cid)
            dx, dy = pos[0] - cx, pos[1] - cy
            x_rel = math.cos(cyaw) * dx + math.sin(cyaw) * dy
            y_rel = -math.sin(cyaw) * dx + math.cos(cyaw) * dy
            rel_yaw = p.getEulerFromQuaternion(orn)[2] - cyaw
            rel_yaw = math.atan2(math.sin(rel_yaw), math.cos(rel_yaw))
            final_slip = y_rel - y_start
            max_slip = max(max_slip, abs(final_slip))
            max_rot = max(max_rot, abs(rel_yaw))
            if x_rel - d_block > LOSS_GAP_M or abs(y_rel) > lost_y:
                lost = True
                break
    finally:
        p.disconnect(physicsClientId=cid)
    return PushRun(
        radius_m=radius,
        turn=turn,
        max_slip_m=max_slip,
        final_slip_m=final_slip,
        max_rotation_rad=max_rot,
        lost=lost,
        travelled_m=travelled,
        steps=steps,
        wall_s=time.perf_counter() - start,
    )


def empirical_min_radius(
    setup: PushSetup,
    guess: float,
    turn: int = 1,
    rel_tol: float = 0.01,
    slip_threshold: float = SLIP_THRESHOLD_M,
    max_runs: int = 24,
) -> MinRadiusResult:
    """Smallest turning radius (m) at which the push is stable, found by geometric bisection.

    A run is stable if the cube is not lost and its max |slip| is below ``slip_threshold`` (m).  The bracket starts
    at [guess/2, 2*guess] and grows geometrically (x2 per run) until its lower end is unstable and its upper end
    stable; then it is bisected at sqrt(lo*hi) until hi/lo - 1 < ``rel_tol``.  ``r_min_m`` is the upper end (the
    smallest radius seen stable).  Raises ValueError if ``max_runs`` push runs do not suffice.
    """
    if not math.isfinite(guess) or guess <= 0:
        raise ValueError(f"guess: must be a finite radius > 0, got {guess!r}")
    if turn not in (1, -1):
        raise ValueError(f"turn: must be +1 (left) or -1 (right), got {turn!r}")
    if not math.isfinite(rel_tol) or rel_tol <= 0:
        raise ValueError(f"rel_tol: must be > 0, got {rel_tol!r}")
    if not math.isfinite(slip_threshold) or slip_threshold <= 0:
        raise ValueError(f"slip_threshold: must be > 0, got {slip_threshold!r}")
    if max_runs < 2:
        raise ValueError(f"max_runs: must be >= 2, got {max_runs!r}")
    start = time.perf_counter()
    runs: list[PushRun] = []

    def stable_at(radius: float) -> bool:
        if len(runs) >= max_runs:
            raise ValueError(
                f"max_runs: {max_runs} runs did not suffice (runs at {', '.join(f'{r.radius_m:.4g}' for r in runs)} m)"
            )
        run = push_arc(setup, radius, turn)
        runs.append(run)
        return not run.lost and run.max_slip_m < slip_threshold

    lo, hi = 0.5 * guess, 2.0 * guess
    if stable_at(lo):
        # too optimistic a guess: halve until a radius is unstable; the previous one is the stable upper end
        hi = lo
        while stable_at(lo := lo / 2):
            hi = lo
    else:
        # lo is unstable: double hi until it is stable
        while not stable_at(hi):
            lo, hi = hi, 2 * hi
    while hi / lo - 1 >= rel_tol:
        mid = math.sqrt(lo * hi)
        if stable_at(mid):
            hi = mid
        else:
            lo = mid
    return MinRadiusResult(r_min_m=hi, bracket=(lo, hi), runs=tuple(runs), wall_s=time.perf_counter() - start)
