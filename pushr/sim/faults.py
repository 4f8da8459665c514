"""Faults injected into a simulated trial, reproducibly: what the plan and the controllers do not expect.

A fault is written ``KIND[:KEY=VALUE[,KEY=VALUE...]]`` (``pushr run --fault``, the experiment override
``faults``).  The kinds, their parameters and defaults (a range: drawn uniformly per trial, see below):

==========  ==========================================================================================  ============
kind        what happens                                                                                parameters
==========  ==========================================================================================  ============
friction    the simulator's bumper-block friction is ``mu`` (the planner and controllers keep theirs)   ``mu`` 0.2
nudge       block ``block`` is displaced ``distance`` m sideways (perpendicular to the pushing robot's  ``distance``
            heading, to a drawn side) ``after`` s into its push (from its contact with a bumper); its   [0.10, 0.20],
            contact is released (a ``lost`` block event, "nudged ...").  A block never pushed is never  ``block``
            nudged (recorded at the end).  The plant's contact rules then apply as ever: a bumper that  drawn,
            still covers the block picks it up again at its new offset.                                 ``after``
                                                                                                        [1.0, 3.0]
stop        robot ``robot`` gets zero commands for ``duration`` s from ``at`` s (the plant's delay      ``robot``
            still applies: it stops ``delay_steps`` periods later); its controller is still called      drawn, ``at``
            and is not told                                                                             [0.2, 0.5] x
                                                                                                        makespan,
                                                                                                        ``duration``
                                                                                                        [5, 10]
dropout     motion capture drops out for ``duration`` s from ``at`` s: :meth:`FaultyPlant.measure`      ``at`` [0.2,
            returns the last measurement taken before it (robots and blocks, stale)                     0.6] x
                                                                                                        makespan,
                                                                                                        ``duration``
                                                                                                        0.3
delay       the plant's actuation delay is ``steps`` periods (the controllers assume the nominal 1)     ``steps`` 3
==========  ==========================================================================================  ============

Times are seconds since the plan's publication (t = 0, :mod:`pushr.sim.executor`); "makespan" is the plan's.
Reproducibility: every drawn default comes from ``numpy.random.default_rng([seed, 4099])`` (the trial's seed; a
stream of its own: the plant's noise and the start perturbation keep theirs), and each fault draws all its
random parameters in a fixed order whether given or not, so giving one (``nudge:block=b2``) leaves the others'
draws unchanged.  ``friction`` and ``delay`` are plant settings (:func:`pushr.trial.run.make_plant` applies
them); :class:`FaultyPlant` applies the others around any plant and records everything it injected
(:attr:`FaultyPlant.injected`).  A dropout discards the fresh measurements it hides, so the plant's
measurement-noise stream stays the nominal run's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pushr.sim.blocks import BlockEvent, BlockPhysics
from pushr.sim.plant import Measurement, Plant
from pushr.util.errors import FieldError

FAULT_STREAM = 4099  # the faults' RNG stream: default_rng([seed, FAULT_STREAM])
FIELD = "fault"


@dataclass(frozen=True)
class _Param:
    """One parameter of a fault kind: its type (``float``, ``int`` or ``id``), lower bound, and default (a value,
    a range drawn uniformly, a range times the makespan, or None: drawn among the robots/blocks)."""

    kind: str
    minimum: float | None = None
    strict: bool = False  # the minimum itself is out of range
    default: float | None = None
    low_high: tuple[float, float] | None = None
    of_makespan: bool = False


KINDS: dict[str, dict[str, _Param]] = {
    "friction": {"mu": _Param("float", 0.0, True, default=0.2)},
    "nudge": {
        "distance": _Param("float", 0.0, True, low_high=(0.10, 0.20)),
        "block": _Param("id"),
        "after": _Param("float", 0.0, low_high=(1.0, 3.0)),
    },
    "stop": {
        "robot": _Param("id"),
        "at": _Param("float", 0.0, low_high=(0.2, 0.5), of_makespan=True),
        "duration": _Param("float", 0.0, True, low_high=(5.0, 10.0)),
    },
    "dropout": {
        "at": _Param("float", 0.0, low_high=(0.2, 0.6), of_makespan=True),
        "duration": _Param("float", 0.0, True, default=0.3),
    },
    "delay": {"steps": _Param("int", 0.0, default=3)},
}
PLANT_SETTINGS = ("friction", "delay")  # faults that are plant settings (make_plant), not events


@dataclass(frozen=True)
class Fault:
    """One fault as given: its ``kind`` (a key of :data:`KINDS`) and the parameters set, ``(key, value)`` pairs
    in the kind's order (numbers as float/int, robot and block ids as str); the others take their defaults."""

    kind: str
    params: tuple[tuple[str, float | int | str], ...] = ()

    def get(self, key: str, default: Any = None) -> Any:
        return dict(self.params).get(key, default)

    def __str__(self) -> str:
        if not self.params:
            return self.kind
        return self.kind + ":" + ",".join(f"{k}={v}" if isinstance(v, str) else f"{k}={v!r}" for k, v in self.params)


def parse_fault(text: str, field: str = FIELD) -> Fault:
    """A fault from ``KIND[:KEY=VALUE[,KEY=VALUE...]]``; bad input is a one-line :class:`FieldError` at ``field``."""
    if not isinstance(text, str):
        raise FieldError(field, f"expected KIND[:KEY=VALUE,...], got {text!r}")
    kind, _, rest = text.strip().partition(":")
    kind = kind.strip()
    if kind not in KINDS:
        raise FieldError(field, f"unknown fault kind {kind!r} in {text!r}; choose from {', '.join(KINDS)}")
    spec = KINDS[kind]
    given: dict[str, float | int | str] = {}
    for item in rest.split(",") if rest.strip() else ():
        key, sep, value = (s.strip() for s in item.partition("="))
        if not sep or not key or not value:
            raise FieldError(field, f"{kind}: expected KEY=VALUE, got {item.strip()!r}")
        if key not in spec:
            raise FieldError(field, f"{kind}: unknown key {key!r}; choose from {', '.join(spec)}")
        if key in given:
            raise FieldError(field, f"{kind}: {key} given twice")
        given[key] = _value(kind, key, value, spec[key], field)
    return Fault(kind, tuple((k, given[k]) for k in spec if k in given))


def _value(kind: str, key: str, text: str, param: _Param, field: str) -> float | int | str:
    if param.kind == "id":
        return text
    try:
        value: float | int = int(text) if param.kind == "int" else float(text)
    except ValueError:
        expected = "an integer" if param.kind == "int" else "a number"
        raise FieldError(field, f"{kind}.{key}: expected {expected}, got {text!r}") from None
    if not math.isfinite(value):
        raise FieldError(field, f"{kind}.{key}: expected a finite number, got {text!r}")
    if param.minimum is not None and (value < param.minimum or (param.strict and value == param.minimum)):
        raise FieldError(field, f"{kind}.{key}: must be {'>' if param.strict else '>='} {param.minimum:g}, got {text}")
    return value


def check_faults(
    faults: Sequence[Fault], robot_ids: Sequence[str], block_ids: Sequence[str], field: str = FIELD
) -> None:
    """The robot and block ids the faults name exist (one-line :class:`FieldError` at ``field`` otherwise)."""
    for fault in faults:
        for key, ids, what in (("robot", robot_ids, "robot"), ("block", block_ids, "block")):
            wanted = fault.get(key)
            if wanted is not None and wanted not in ids:
                known = ", ".join(ids) or "none"
                raise FieldError(field, f"{fault.kind}.{key}: no {what} {wanted!r} in the scenario (it has {known})")
        if fault.kind == "nudge" and not block_ids:
            raise FieldError(field, "nudge: the scenario has no blocks")


@dataclass(frozen=True)
class Resolved:
    """A fault with every parameter fixed for one trial: ``values`` (numbers; ``robot``/``block`` as indices),
    ``side`` (+1 left of the pushing robot, -1 right: a nudge's)."""

    kind: str
    values: dict[str, float]
    side: float = 1.0

    def __getitem__(self, key: str) -> float:
        return self.values[key]


def resolve(
    faults: Sequence[Fault],
    robot_ids: Sequence[str],
    block_ids: Sequence[str],
    seed: int,
    makespan: float | None = None,
) -> list[Resolved]:
    """Each fault's parameters for the trial of ``seed`` (see the module docstring); ``makespan`` (s) is needed
    for the defaults that scale with it."""
    check_faults(faults, robot_ids, block_ids)
    rng = np.random.default_rng([seed, FAULT_STREAM])
    out = []
    for fault in faults:
        values: dict[str, float] = {}
        side = 1.0
        for key, param in KINDS[fault.kind].items():
            ids = robot_ids if key == "robot" else block_ids
            if param.kind == "id":
                drawn: float = float(rng.integers(len(ids))) if ids else 0.0
                given = fault.get(key)
                values[key] = float(list(ids).index(given)) if given is not None else drawn
                continue
            drawn = float(rng.uniform(*param.low_high)) if param.low_high is not None else float(param.default or 0)
            given = fault.get(key)
            if given is not None:
                values[key] = float(given)
            elif param.of_makespan:
                if makespan is None:
                    raise ValueError(f"{fault.kind}.{key}: its default scales with the plan's makespan: pass it")
                values[key] = drawn * makespan
            else:
                values[key] = drawn
        if fault.kind == "nudge":
            side = 1.0 if rng.uniform() < 0.5 else -1.0
        out.append(Resolved(fault.kind, values, side))
    return out


@dataclass(frozen=True)
class Injection:
    """What a :class:`FaultyPlant` did: at ``t`` s, the fault ``kind`` to ``robot`` and/or ``block`` (ids, or
    None), ``detail`` in words (a fault that never took effect says why)."""

    t: float
    kind: str
    robot: str | None
    block: str | None
    detail: str

    def as_dict(self) -> dict[str, Any]:
        t = round(self.t, 6)
        return {"t": t, "kind": self.kind, "robot": self.robot, "block": self.block, "detail": self.detail}


class FaultyPlant:
    """Any :class:`~pushr.sim.plant.Plant` with faults: stops, dropouts and nudges applied here, ``friction`` and
    ``delay`` recorded (the plant was built with them: :func:`pushr.trial.run.make_plant`).

    ``robot_ids``/``block_ids`` name the plant's robots and blocks in its order; ``seed`` and ``makespan`` (s)
    fix the drawn parameters (:func:`resolve`).  A nudge needs the inner plant's ``move_block(index, pose)``.
    :attr:`injected` lists every :class:`Injection`; after :meth:`close`, also the faults that never fired.
    """

    def __init__(
        self,
        inner: Plant,
        faults: Sequence[Fault],
        robot_ids: Sequence[str],
        block_ids: Sequence[str],
        seed: int,
        makespan: float | None = None,
    ) -> None:
        self.inner = inner
        self.dt = inner.dt
        self.robot_ids, self.block_ids = tuple(robot_ids), tuple(block_ids)
        self.faults = resolve(faults, robot_ids, block_ids, seed, makespan)
        if any(f.kind == "nudge" for f in self.faults) and not hasattr(inner, "move_block"):
            raise FieldError(FIELD, f"nudge: the {type(inner).__name__} cannot move a block")
        self.injected: list[Injection] = []
        self.k = 0  # control periods applied: the time is k * dt
        self._fired = [False] * len(self.faults)
        self._push_start: dict[int, float | None] = {}  # nudge index -> when its block's current push began
        self._stale: Measurement | None = None  # the last measurement before a dropout
        self._last: Measurement | None = None
        self._closed = False
        for n, f in enumerate(self.faults):
            if f.kind == "friction":
                self._record(n, 0.0, None, None, f"the simulator's bumper-block friction is mu = {f['mu']:g}")
            elif f.kind == "delay":
                self._record(n, 0.0, None, None, f"actuation delay of {int(f['steps'])} control periods")

    @property
    def t(self) -> float:
        return self.k * self.dt

    def _record(self, n: int, t: float, robot: str | None, block: str | None, detail: str) -> None:
        self._fired[n] = True
        self.injected.append(Injection(t, self.faults[n].kind, robot, block, detail))

    # ---- the Plant protocol -----------------------------------------------------------------------------
    @property
    def true_poses(self) -> NDArray[np.float64]:
        return self.inner.true_poses

    @property
    def block_poses(self) -> NDArray[np.float64]:
        return self.inner.block_poses

    @property
    def block_contact(self) -> NDArray[np.int64]:
        return self.inner.block_contact

    @property
    def block_events(self) -> list[BlockEvent]:
        return self.inner.block_events

    def measure(self) -> Measurement:
        fresh = self.inner.measure()  # always taken: the plant's noise stream stays the nominal run's
        t = self.t
        for n, f in enumerate(self.faults):
            if f.kind == "dropout" and _within(t, f["at"], f["duration"]):
                if not self._fired[n]:
                    self._stale = self._last if self._last is not None else fresh
                    self._record(n, t, None, None, f"motion capture dropout for {f['duration']:.2f} s: stale poses")
                assert self._stale is not None
                return self._stale
        self._last = fresh
        return fresh

    def apply(self, commands: ArrayLike) -> None:
        cmds = np.array(commands, dtype=float).reshape(-1, 2)
        t = self.t
        for n, f in enumerate(self.faults):
            if f.kind == "stop" and _within(t, f["at"], f["duration"]):
                i = int(f["robot"])
                cmds[i] = 0.0
                if not self._fired[n]:
                    self._record(n, t, self.robot_ids[i], None, f"zero commands for {f['duration']:.2f} s")
        self.inner.apply(cmds)
        self.k += 1
        self._nudge()

    def _nudge(self) -> None:
        t = self.t
        contact = None
        for n, f in enumerate(self.faults):
            if f.kind != "nudge" or self._fired[n]:
                continue
            contact = self.inner.block_contact if contact is None else contact
            j = int(f["block"])
            i = int(contact[j])
            if i < 0:
                self._push_start[n] = None
                continue
            start = self._push_start.get(n)
            if start is None:
                start = self._push_start[n] = t  # the contact began in the period just applied (its event's time)
            if t - start + 1e-9 < f["after"]:
                continue
            heading = float(self.inner.true_poses[i, 2])
            d = f["distance"] * f.side
            pose = self.inner.block_poses[j].copy()
            pose[0] -= d * math.sin(heading)
            pose[1] += d * math.cos(heading)
            side = "left" if f.side > 0 else "right"
            into = t - start
            detail = f"nudged {f['distance']:.3f} m to the {side} of {self.robot_ids[i]}, {into:.2f} s into its push"
            self.inner.move_block(j, pose, detail)  # type: ignore[attr-defined]
            self._record(n, t, self.robot_ids[i], self.block_ids[j], detail)

    def close(self) -> None:
        """Close the inner plant; record the faults that never took effect (the run ended first)."""
        if self._closed:
            return
        self._closed = True
        try:
            self.inner.close()
        finally:
            for n, f in enumerate(self.faults):
                if self._fired[n]:
                    continue
                robot = self.robot_ids[int(f["robot"])] if "robot" in f.values else None
                block = self.block_ids[int(f["block"])] if "block" in f.values else None
                why = "the block was never pushed" if f.kind == "nudge" else f"the run ended first (at {f['at']:.2f} s)"
                self.injected.append(Injection(self.t, f.kind, robot, block, f"not applied: {why}"))


def _within(t: float, at: float, duration: float) -> bool:
    return at <= t + 1e-9 and t + 1e-9 < at + duration


def fault_records(plant: Plant) -> list[dict[str, Any]]:
    """The injected faults of a plant as JSON-ready records (``[]`` for a plant without faults)."""
    return [r.as_dict() for r in plant.injected] if isinstance(plant, FaultyPlant) else []


def with_friction(physics: BlockPhysics, faults: Sequence[Fault]) -> BlockPhysics:
    """``physics`` (a :class:`~pushr.sim.blocks.BlockPhysics`) with the last ``friction`` fault's mu, if any."""
    mus = [float(f.get("mu", KINDS["friction"]["mu"].default)) for f in faults if f.kind == "friction"]
    return replace(physics, mu=mus[-1]) if mus else physics


def delay_steps(nominal: int, faults: Sequence[Fault]) -> int:
    """The plant's actuation delay (periods): the last ``delay`` fault's, else ``nominal``."""
    steps = [int(f.get("steps", KINDS["delay"]["steps"].default)) for f in faults if f.kind == "delay"]
    return steps[-1] if steps else nominal


__all__ = [
    "FAULT_STREAM",
    "KINDS",
    "Fault",
    "FaultyPlant",
    "Injection",
    "Resolved",
    "check_faults",
    "delay_steps",
    "fault_records",
    "parse_fault",
    "resolve",
    "with_friction",
]
