"""``pushr mechanics``: the stable-pushing steering limit for any friction, block or car.

derive    R_min and phi_push for one friction value, both models (--speed: also the speed-aware limit)
sweep     the same over a range of mu (and of --speed), to CSV and a plot
figure    the paper's five-panel pushing figure
validate  pybullet check: the empirical minimum stable radius beside the models, at one or several speeds
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from pushr.cli.common import add_json_flag, finite_float, flags_for, print_json
from pushr.models.car import CarParams
from pushr.util.errors import FieldError

CAR = CarParams()  # the MuSHR car: the defaults of the geometry flags
FLOOR_MU = 0.3  # pushing_mechanics.limits.FLOOR_MU (not imported: fast --help)
GRAVITY = 9.81  # pushing_mechanics.derivation.GRAVITY_M_S2

MODEL_CHOICES = ("ellipsoid", "stable", "both")


def parse_values(text: str, flag: str) -> list[float]:
    """``0.3`` or ``0.2,0.3,0.6`` or ``start:stop:step`` (stop included) -> a list of numbers; errors name ``flag``."""
    text = text.strip()
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if not (step > 0 and stop >= start):
                raise FieldError(flag, f"range {text!r} needs start <= stop and step > 0")
            count = int(math.floor((stop - start) / step + 1e-9)) + 1
            if count > 1_000_000:
                raise FieldError(flag, f"range {text!r} has {count} values (at most 1000000)")
            values = [start + i * step for i in range(count)]
        else:
            values = [float(p) for p in text.split(",")]
    except ValueError:
        raise FieldError(flag, f"expected a number, a list a,b,c or a range start:stop:step, got {text!r}") from None
    return values


def parse_mu_values(text: str) -> list[float]:
    """``0.3`` or ``0.2,0.3,0.6`` or ``start:stop:step`` (stop included) -> a list of mu values."""
    values = parse_values(text, "--mu")
    for v in values:
        if not (math.isfinite(v) and v > 0):
            raise FieldError("--mu", f"friction coefficient must be a finite number > 0, got {v:g}")
    return values


def parse_speed_values(text: str, moving: bool = False) -> list[float]:
    """``--speed`` as :func:`parse_mu_values`: push speeds in m/s, each >= 0 (> 0 if ``moving``)."""
    values = parse_values(text, "--speed")
    for v in values:
        if not (math.isfinite(v) and (v > 0 if moving else v >= 0)):
            bound = "> 0" if moving else ">= 0"
            raise FieldError("--speed", f"push speed must be a finite number {bound} m/s, got {v:g}")
    return values


# The geometry flags of every mechanics command: (flag, default, metavar, help); numbers are finite floats.
GEOMETRY_FLAGS: tuple[tuple[str, float, str, str], ...] = (
    ("--block-size", 0.1, "M", "cube side (default 0.1 m)"),
    ("--wheelbase", CAR.wheelbase, "M", "wheelbase L (default %(default)g m)"),
    ("--bumper-offset", CAR.bumper_offset, "M", "front axle to bumper face (default %(default)g m)"),
    (
        "--bumper-width",
        CAR.width,
        "M",
        "bumper width; a block whose face does not fit on it is refused (default %(default)g m, the car's width)",
    ),
    (
        "--steer-max",
        CAR.steer_max,
        "RAD",
        "the car's steering limit phi_max; the usable limit is min(phi_push, phi_max) (default %(default)g rad)",
    ),
    ("--offset", 0.0, "M", "block centre along the bumper, + left (default 0; at most half the block)"),
)


def _add_geometry(p: argparse.ArgumentParser) -> None:
    for flag, default, metavar, text in GEOMETRY_FLAGS:
        p.add_argument(flag, type=finite_float, default=default, metavar=metavar, help=text)
    p.add_argument(
        "--pressure",
        default="uniform-square",
        metavar="DIST",
        help="block-floor pressure: uniform-square (default), disc, corners, or c in metres",
    )


FLAGS = {
    "block_size": "--block-size",
    "wheelbase": "--wheelbase",
    "bumper_offset": "--bumper-offset",
    "offset": "--offset",
    "pressure": "--pressure",
    "bumper_width": "--bumper-width",
    "steer_max": "--steer-max",
    "mu": "--mu",
    "speed": "--speed",
    "floor_mu": "--floor-mu",
    "gravity": "--gravity",
}


def _add_speed(p: argparse.ArgumentParser, what: str) -> None:
    """--speed and the parameters of the speed-aware limit (given only with --speed)."""
    p.add_argument("--speed", metavar="M/S", help=what)
    p.add_argument(
        "--floor-mu",
        type=finite_float,
        metavar="MU",
        help=f"with --speed: block-floor friction (default {FLOOR_MU:g}, as in validate)",
    )
    p.add_argument(
        "--gravity", type=finite_float, metavar="M/S2", help=f"with --speed: gravity (default {GRAVITY:g} m/s^2)"
    )


def _geometry_arguments(args: argparse.Namespace) -> dict[str, Any]:
    """The geometry flags as the keyword arguments of :func:`pushr.api.derive_limit` and ``sweep_limits``."""
    return {
        "block_size": args.block_size,
        "wheelbase": args.wheelbase,
        "bumper_offset": args.bumper_offset,
        "bumper_width": args.bumper_width,
        "steer_max": args.steer_max,
        "offset": args.offset,
        "pressure": args.pressure,
    }


def _flag_lines(warnings: Any) -> list[str]:
    """Cautions (:class:`pushing_mechanics.limits.LimitWarning`) as ``--flag: problem`` lines."""
    return [f"{FLAGS.get(w.field, w.field)}: {w.problem}" for w in warnings]


def _geometry(args: argparse.Namespace) -> Any:
    """The pusher geometry from the flags; errors name the flag."""
    from pushr.api import pusher_geometry

    with flags_for(FLAGS):
        return pusher_geometry(**_geometry_arguments(args))


def _warnings(mu: Any, geometry: Any, models: tuple[str, ...]) -> list[str]:
    """The cautions of :func:`pushing_mechanics.limits.limit_warnings` as ``--flag: problem`` lines."""
    from pushing_mechanics.limits import limit_warnings

    return [f"{FLAGS.get(w.field, w.field)}: {w.problem}" for m in models for w in limit_warnings(mu, geometry, m)]


def _print_warnings(lines: list[str]) -> None:
    """One line each on stderr (also under --json, which carries them in its ``warnings``)."""
    for line in lines:
        print(f"pushr: warning: {line}", file=sys.stderr)


def register(groups: Any) -> None:
    group = groups.add_parser("mechanics", help="stable pushing: steering limits for any friction, block or car")
    commands = group.add_subparsers(title="commands", metavar="COMMAND", parser_class=type(group))
    commands.required = True

    p = commands.add_parser("derive", help="R_min and phi_push for one friction value")
    p.add_argument("--mu", required=True, help="bumper-block friction coefficient")
    _add_geometry(p)
    p.add_argument("--model", choices=MODEL_CHOICES, default="both", help="which model (default: both)")
    _add_speed(p, "push speed: also the speed-aware limit (ellipsoid model), beside the quasistatic one")
    add_json_flag(p)
    p.set_defaults(handler=cmd_derive)

    p = commands.add_parser("sweep", help="R_min and phi_push against mu for both models")
    p.add_argument("--mu", default="0.1:0.9:0.01", help="range start:stop:step or list a,b,c (default 0.1:0.9:0.01)")
    _add_geometry(p)
    p.add_argument("--csv", metavar="OUT.csv", help="write the table")
    p.add_argument("--png", metavar="OUT.png", help="write the plot")
    p.add_argument("--dpi", type=int, default=150, help="picture resolution (default 150)")
    _add_speed(p, "push speeds (one, a list or a range, as --mu): add the speed-aware limit; rows are mu x speed")
    add_json_flag(p)
    p.set_defaults(handler=cmd_sweep)

    p = commands.add_parser("figure", help="the paper's five-panel stable-pushing figure")
    p.add_argument("--mu", required=True, help="bumper-block friction coefficient")
    _add_geometry(p)
    p.add_argument("--png", required=True, metavar="OUT.png", help="picture to write (.png, .pdf, .svg)")
    p.add_argument("--dpi", type=int, default=150, help="picture resolution (default 150)")
    add_json_flag(p)
    p.set_defaults(handler=cmd_figure)

    p = commands.add_parser("validate", help="pybullet: the empirical minimum stable radius beside both models")
    p.add_argument("--mu", required=True, help="bumper-block friction: one value or a list a,b,c (a table)")
    _add_geometry(p)
    p.add_argument(
        "--speed", default="0.4", metavar="M/S", help="push speed: one value or a list a,b,c (a table; default 0.4)"
    )
    p.add_argument(
        "--floor-mu", type=finite_float, default=0.3, metavar="MU", help="block-floor friction (default 0.3)"
    )
    p.add_argument("--block-mass", type=finite_float, default=0.6, metavar="KG", help="block mass (default 0.6 kg)")
    p.add_argument("--distance", type=finite_float, default=2.0, metavar="M", help="travel per run (default 2 m)")
    p.add_argument(
        "--floor-friction",
        choices=("coulomb-grid", "pybullet"),
        default="coulomb-grid",
        help="floor friction applied by hand on a grid of support points (default) or pybullet's own",
    )
    p.add_argument("--turn", choices=("left", "right"), default="left", help="turning direction (default left)")
    p.add_argument(
        "--workers", type=int, default=0, metavar="N", help="parallel processes for several mu (default: cores)"
    )
    add_json_flag(p)
    p.set_defaults(handler=cmd_validate)


# ---- derive ----------------------------------------------------------------------------------
def _single_speed(args: argparse.Namespace) -> float | None:
    """derive's one --speed (m/s), or None."""
    if args.speed is None:
        return None
    values = parse_speed_values(args.speed)
    if len(values) != 1:
        raise FieldError("--speed", f"expected one value, got {len(values)} (sweep takes a list or a range)")
    return values[0]


def cmd_derive(args: argparse.Namespace) -> int:
    from pushr.api import derive_limit

    (mu,) = _single_mu(args.mu)
    speed = _single_speed(args)
    with flags_for(FLAGS):
        derived = derive_limit(
            mu,
            model=args.model,
            speed=speed,
            floor_mu=args.floor_mu,
            gravity=args.gravity,
            **_geometry_arguments(args),
        )
    geometry = derived.geometry
    rows = derived.rows()
    for r in rows:
        r["warnings"] = _flag_lines(derived.warnings[r["model"]])
    _print_warnings([w for r in rows for w in r["warnings"]])
    if args.json:
        print_json(rows)
        return 0
    print(
        f"mu {mu:g}, block {geometry.block_size:g} m, L {geometry.wheelbase:g} m, bumper offset "
        f"{geometry.bumper_offset:g} m, lateral offset {geometry.lateral_offset:g} m, D {geometry.axle_to_block:g} m, "
        f"c {geometry.c:.4g} m ({geometry.pressure}); car: phi_max {geometry.steer_max:g} rad, "
        f"bumper {geometry.bumper_width:g} m wide"
    )
    for r in rows:
        binds = " (the car's limit binds)" if r["car_limit_binds"] else ""
        print(
            f"  {r['model']:<9} R_min {r['r_min_m']:.3f} m  phi_push {r['steer_max_rad']:.3f} rad  "
            f"usable {r['usable_steer_rad']:.3f} rad / {r['usable_r_min_m']:.3f} m{binds}  "
            f"(left {r['r_min_left_m']:.3f} m, right {r['r_min_right_m']:.3f} m; binding: {r['binding']})"
        )
    for r in rows:
        if "speed_m_s" in r:
            binds = " (the car's limit binds)" if r["car_limit_binds_speed_aware"] else ""
            print(
                f"  at {r['speed_m_s']:g} m/s (speed-aware, ellipsoid; floor mu {r['floor_mu']:g}, g "
                f"{r['gravity_m_s2']:g} m/s^2): R_min {r['r_min_speed_aware_m']:.3f} m  phi_push "
                f"{r['steer_max_speed_aware_rad']:.3f} rad  usable {r['usable_steer_speed_aware_rad']:.3f} rad / "
                f"{r['usable_r_min_speed_aware_m']:.3f} m{binds}  (left {r['r_min_left_speed_aware_m']:.3f} m, right "
                f"{r['r_min_right_speed_aware_m']:.3f} m; binding: {r['binding_speed_aware']}; first-order estimate "
                f"(D + v^2/(mu_g g))/mu {r['speed_corrected_estimate_m']:.3f} m)"
            )
    return 0


def _dpi(value: int) -> int:
    if not 10 <= value <= 1200:
        raise FieldError("--dpi", f"must be in [10, 1200], got {value}")
    return value


def _single_mu(text: str) -> list[float]:
    values = parse_mu_values(text)
    if len(values) != 1:
        raise FieldError("--mu", f"expected one value, got {len(values)}")
    return values


# ---- sweep -------------------------------------------------------------------------------------
SPEED_FIGURE_MAX_MU = 12  # a plot against speed draws one curve per mu


def cmd_sweep(args: argparse.Namespace) -> int:
    import numpy as np

    from pushr.api import sweep_limits

    mu_values = np.array(parse_mu_values(args.mu))
    speeds = None if args.speed is None else np.array(parse_speed_values(args.speed))
    with flags_for(FLAGS):
        swept = sweep_limits(
            mu_values, speed=speeds, floor_mu=args.floor_mu, gravity=args.gravity, **_geometry_arguments(args)
        )
    geometry = swept.geometry
    if speeds is not None and len(speeds) > 1 and args.png and len(mu_values) > SPEED_FIGURE_MAX_MU:
        raise FieldError(
            "--png",
            f"a plot against speed draws one curve per mu: give at most {SPEED_FIGURE_MAX_MU} values of --mu, "
            f"got {len(mu_values)}",
        )
    mu = np.asarray(swept.columns["mu"])  # rows: mu x speed, mu outer
    columns = swept.columns
    names = swept.names
    rows = swept.cells()
    warnings = _flag_lines(swept.warnings)
    _print_warnings(warnings)
    outputs: dict[str, str] = {}
    if args.csv:
        with flags_for({"path": "--csv"}):
            swept.write_csv(args.csv)
        outputs["csv"] = str(Path(args.csv))
    if args.png:
        from pushr.viz.scene import save_figure

        save_figure(swept.figure(steer_push=CAR.steer_push), args.png, dpi=_dpi(args.dpi))
        outputs["png"] = str(Path(args.png))
    if args.json:
        speed_range = {}
        if speeds is not None:
            speed_range = {
                "speed_min": float(speeds.min()),
                "speed_max": float(speeds.max()),
                "floor_mu": swept.floor_mu,
                "gravity_m_s2": swept.gravity,
            }
        print_json(
            {
                "points": len(rows),
                "mu_min": float(mu.min()),
                "mu_max": float(mu.max()),
                **speed_range,
                **outputs,
                "car_steer_max_rad": geometry.steer_max,
                "warnings": warnings,
                **columns,
            }
        )
    elif outputs:
        what = f"{len(rows)} values of mu from {mu.min():g} to {mu.max():g}"
        if speeds is not None and len(speeds) == 1:
            what += f" at {speeds[0]:g} m/s"
        elif speeds is not None:
            what = (
                f"{len(rows)} points: {len(mu_values)} values of mu from {mu.min():g} to {mu.max():g} x "
                f"{len(speeds)} speeds from {speeds.min():g} to {speeds.max():g} m/s"
            )
        print(f"{what}; wrote " + ", ".join(outputs.values()))
    else:
        widths = [max(len(c), 9) for c in names]
        print("  ".join(f"{c:>{w}}" for c, w in zip(names, widths, strict=True)))
        for r in rows:
            print("  ".join(f"{v:>{w}}" for v, w in zip(r, widths, strict=True)))
    return 0


# ---- figure ------------------------------------------------------------------------------------
def cmd_figure(args: argparse.Namespace) -> int:
    (mu,) = _single_mu(args.mu)
    geometry = _geometry(args)
    from pushing_mechanics.figures import pushing_figure
    from pushr.viz.scene import save_figure

    warnings = _warnings(mu, geometry, ("ellipsoid", "stable"))
    _print_warnings(warnings)
    save_figure(pushing_figure(mu, geometry), args.png, dpi=_dpi(args.dpi))
    if args.json:
        print_json({"mu": mu, "png": str(Path(args.png)), "warnings": warnings})
    else:
        print(f"wrote {args.png}")
    return 0


# ---- validate ----------------------------------------------------------------------------------
def _validate_one(job: tuple[float, dict[str, Any], int]) -> dict[str, Any]:
    """One mu: bisection for the empirical R_min, plus the 1.5x / 0.5x checks (runs in a worker process)."""
    from pushing_mechanics.geometry import PusherGeometry
    from pushing_mechanics.limits import speed_aware_limit, steering_limit
    from pushing_mechanics.pybullet_validation import GRAVITY_M_S2, PushSetup, empirical_min_radius, push_arc

    mu, params, turn = job
    geometry = PusherGeometry(
        params["wheelbase"],
        params["bumper_offset"],
        params["block_size"],
        params["lateral_offset"],
        params["pressure"],
        bumper_width=params["bumper_width"],
        steer_max=params["steer_max"],
    )
    ellipsoid = steering_limit(mu, geometry)
    stable = steering_limit(mu, geometry, "stable")
    predicted = ellipsoid.r_min_left_m if turn == 1 else ellipsoid.r_min_right_m
    fast = speed_aware_limit(mu, params["speed"], geometry, params["floor_mu"], GRAVITY_M_S2)
    speed_aware = fast.r_min_left_m if turn == 1 else fast.r_min_right_m
    setup = PushSetup(
        mu=mu,
        block_size=params["block_size"],
        block_mass=params["block_mass"],
        floor_mu=params["floor_mu"],
        wheelbase=params["wheelbase"],
        bumper_offset=params["bumper_offset"],
        car_width=params["bumper_width"],
        lateral_offset=params["lateral_offset"],
        speed=params["speed"],
        distance=params["distance"],
        floor_friction=params["floor_friction"],
    )
    found = empirical_min_radius(setup, guess=predicted, turn=turn)
    wide, tight = push_arc(setup, 1.5 * predicted, turn), push_arc(setup, 0.5 * predicted, turn)
    return {
        "mu": mu,
        "turn": "left" if turn == 1 else "right",
        "empirical_r_min_m": found.r_min_m,
        "bracket_m": list(found.bracket),
        "ellipsoid_r_min_m": predicted,
        "stable_r_min_m": stable.r_min_left_m if turn == 1 else stable.r_min_right_m,
        "speed_corrected_estimate_m": fast.speed_corrected_estimate_m,
        "ratio_to_ellipsoid": found.r_min_m / predicted,
        "speed_m_s": params["speed"],
        "speed_aware_r_min_m": speed_aware,
        "ratio_to_speed_aware": found.r_min_m / speed_aware,
        "slip_at_1.5x_m": wide.max_slip_m,
        "slip_at_0.5x_m": tight.max_slip_m,
        "rotation_at_1.5x_rad": wide.max_rotation_rad,
        "rotation_at_0.5x_rad": tight.max_rotation_rad,
        "lost_at_0.5x": tight.lost,
        "runs": len(found.runs) + 2,
        "wall_s": found.wall_s + wide.wall_s + tight.wall_s,
    }


def cmd_validate(args: argparse.Namespace) -> int:
    import os

    mus = parse_mu_values(args.mu)
    speeds = parse_speed_values(args.speed, moving=True)
    if not args.floor_mu > 0:  # the models' predictions need floor friction (quasistatically it balances the push)
        raise FieldError("--floor-mu", f"must be > 0 for the models' predictions, got {args.floor_mu:g}")
    geometry = _geometry(args)  # validates the shared geometry flags up front
    params = {
        "wheelbase": geometry.wheelbase,
        "bumper_offset": geometry.bumper_offset,
        "block_size": geometry.block_size,
        "lateral_offset": geometry.lateral_offset,
        "pressure": geometry.pressure,
        "bumper_width": geometry.bumper_width,
        "steer_max": geometry.steer_max,
        "block_mass": args.block_mass,
        "floor_mu": args.floor_mu,
        "distance": args.distance,
        "floor_friction": args.floor_friction,
    }
    from pushing_mechanics.pybullet_validation import PushSetup

    try:  # check the physics parameters before starting any worker
        PushSetup(
            mu=mus[0],
            block_size=geometry.block_size,
            car_width=geometry.bumper_width,
            block_mass=args.block_mass,
            floor_mu=args.floor_mu,
            speed=speeds[0],
            distance=args.distance,
            floor_friction=args.floor_friction,
        )
    except ValueError as exc:  # "field: problem" from PushSetup; name the flag instead
        field, _, problem = str(exc).partition(": ")
        raise FieldError("--" + field.replace("_", "-"), problem) from None
    turn = 1 if args.turn == "left" else -1
    jobs = [(mu, params | {"speed": v}, turn) for mu in mus for v in speeds]  # mu outer, as sweep's rows
    workers = args.workers if args.workers > 0 else min(len(jobs), os.cpu_count() or 1)
    from pushr.util.pool import worker_pool
    from pushr.util.progress import Progress

    results: list[dict[str, Any]] = []
    # Progress lines also off a terminal; the pool's workers stop with this process however it ends.
    with Progress(len(jobs), "point", "mechanics validate", enabled=len(jobs) > 1) as progress:
        if workers <= 1 or len(jobs) == 1:
            for job in jobs:
                results.append(_validate_one(job))
                progress.update()
        else:
            with worker_pool(workers) as pool:
                for row in pool.map(_validate_one, jobs):
                    results.append(row)
                    progress.update()
    if args.json:
        print_json(results if len(results) > 1 else results[0])
        return 0
    print(
        f"pybullet, {', '.join(f'{v:g}' for v in speeds)} m/s, floor mu {args.floor_mu:g} ({args.floor_friction}), "
        f"{args.distance:g} m per run, {args.turn} turns; stable = slip < 1 cm over the run"
    )
    print(
        f"{'mu':>5} {'m/s':>5} {'empirical':>10} {'ellipsoid':>10} {'ratio':>6} {'STABLE':>8} {'speed-corr.':>11} "
        f"{'speed-aware':>11} {'ratio':>6} {'slip@1.5x':>10} {'slip@0.5x':>10} {'runs':>5} {'s':>6}"
    )
    for r in results:
        print(
            f"{r['mu']:>5g} {r['speed_m_s']:>5g} {r['empirical_r_min_m']:>9.3f}m {r['ellipsoid_r_min_m']:>9.3f}m "
            f"{r['ratio_to_ellipsoid']:>6.2f} {r['stable_r_min_m']:>7.3f}m {r['speed_corrected_estimate_m']:>10.3f}m "
            f"{r['speed_aware_r_min_m']:>10.3f}m {r['ratio_to_speed_aware']:>6.2f} "
            f"{100 * r['slip_at_1.5x_m']:>8.2f}cm {100 * r['slip_at_0.5x_m']:>8.2f}cm "
            f"{r['runs']:>5} {r['wall_s']:>6.1f}"
        )
    return 0
