"""The independent plan checker (pushr.planning.check) on small synthetic plans.

The helper :func:`build_plan` integrates straight and circular-arc steps in
closed form and derives each block's start and goal from the plan's own
contact and delivery states, so every variant below is valid except for the
one defect a test injects.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pushr.planning.check import KINDS, MAX_PER_KIND, Violation, check_plan, summarize
from pushr.planning.plan import read_document
from pushr.util.errors import FieldError

DT = 0.5  # s
V_MAX = 0.4  # m/s
STEP = V_MAX * DT  # 0.2 m per step
WHEELBASE = 0.29
OFFSET = 0.41  # rear axle -> block centre while pushing: front 0.36 + half the 0.1 m cube
CAR = {"wheelbase": WHEELBASE, "width": 0.25, "front": 0.36, "rear": 0.08, "block_offset": OFFSET, "v_max": V_MAX}
PHASES = {
    "approach": {"steer_limit": 0.314, "reverse": False},
    "push": {"steer_limit": 0.17, "reverse": False},
    "backoff": {"steer_limit": 0.314, "reverse": True},
    "wait": {"steer_limit": 0.314, "reverse": False},
}
KAPPA = {name: math.tan(p["steer_limit"]) / WHEELBASE for name, p in PHASES.items()}  # max curvature, 1/m
BOUNDS = (0.0, 0.0, 4.0, 6.0)
ARENA = (-0.5, -0.5, 4.5, 6.5)
UP = math.pi / 2

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Seg:
    """``steps`` equal steps of ``length`` m (negative: reversing) at ``curvature`` 1/m, in ``phase``."""

    phase: str
    block: str | None
    steps: int
    length: float = STEP
    curvature: float = 0.0


@dataclass(frozen=True)
class Spec:
    """A robot: id, start pose, its segments, and the phase it stays in afterwards."""

    id: str
    start: Pose
    segments: tuple[Seg, ...]
    final: tuple[str, str | None] = ("wait", None)


def advance(pose: Pose, length: float, curvature: float) -> Pose:
    """The rear-axle pose after driving ``length`` m along an arc of ``curvature`` 1/m (closed form).

    The chord of an arc turning by ``theta`` is ``length * sinc(theta / 2)`` at heading ``yaw + theta / 2``.
    """
    x, y, yaw = pose
    half = 0.5 * curvature * length
    chord = length * (math.sin(half) / half if half != 0.0 else 1.0)
    mid = yaw + half
    return (x + chord * math.cos(mid), y + chord * math.sin(mid), math.remainder(yaw + 2.0 * half, 2.0 * math.pi))


def ahead(pose: Pose, distance: float = OFFSET) -> list[float]:
    return [pose[0] + distance * math.cos(pose[2]), pose[1] + distance * math.sin(pose[2])]


def states_of(spec: Spec, n_states: int) -> list[dict[str, Any]]:
    """The robot's states, padded to ``n_states`` with its final phase."""
    poses, tags = [spec.start], []
    for seg in spec.segments:
        for _ in range(seg.steps):
            poses.append(advance(poses[-1], seg.length, seg.curvature))
            tags.append((seg.phase, seg.block))
    tags += [spec.final] * (n_states - len(tags))
    poses += [poses[-1]] * (n_states - len(poses))
    return [
        {"t": k * DT, "x": p[0], "y": p[1], "yaw": p[2], "phase": tags[k][0], "block": tags[k][1]}
        for k, p in enumerate(poses)
    ]


def blocks_of(states: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Blocks whose start is the contact point and whose goal is the delivery point of each push."""
    out = []
    for k, s in enumerate(states):
        starts = s["phase"] == "push" and (k == 0 or states[k - 1]["phase"] != "push")
        if not starts:
            continue
        end = k
        while end < len(states) and states[end]["phase"] == "push":
            end += 1
        last = states[min(end, len(states) - 1)]
        contact = (s["x"], s["y"], s["yaw"])
        out.append(
            {
                "id": s["block"],
                "start": ahead(contact),
                "goal": ahead((last["x"], last["y"], last["yaw"])),
                "push_heading": None,
                "goal_heading": None,
                "size": 0.1,
            }
        )
    return out


def build_plan(
    *specs: Spec,
    n_states: int = 15,
    extra_blocks: tuple[dict[str, Any], ...] = (),
    bounds: tuple[float, ...] = BOUNDS,
    arena: tuple[float, ...] = ARENA,
) -> dict[str, Any]:
    """A ``pushr-plan/1`` plan of the given robots, self-consistent by construction."""
    robots = {s.id: {"states": states_of(s, n_states)} for s in specs}
    blocks = [b for r in robots.values() for b in blocks_of(r["states"])]
    assignment = {rid: [b["id"] for b in blocks_of(r["states"])] for rid, r in robots.items()}
    scenario = {
        "name": "synthetic",
        "description": "",
        "bounds": list(bounds),
        "arena": list(arena),
        "obstacles": [],
        "cell_size": None,
        "robots": [{"id": s.id, "start": list(s.start)} for s in specs],
        "blocks": blocks + [dict(b) for b in extra_blocks],
        "assignment": None,
        "provenance": {},
    }
    return {
        "format": "pushr-plan/1",
        "scenario": scenario,
        "dt": DT,
        "assignment": assignment,
        "car": dict(CAR),
        "phases": copy.deepcopy(PHASES),
        "robots": robots,
        "statistics": {"runtime_s": 0.0, "makespan_s": 0.0, "cost": 0.0, "high_level_expanded": 0},
    }


def pusher(
    rid: str = "car1", x: float = 1.0, block: str = "block1", approach: tuple[Seg, ...] | None = None, **kw: Any
) -> Spec:
    """Drive up 1.2 m to a block, push it 1.0 m straight ahead, back off 0.2 m, wait."""
    segments = (
        *(approach or (Seg("approach", block, 6),)),
        *kw.pop("push", (Seg("push", block, 5),)),
        *kw.pop("backoff", (Seg("backoff", block, 1, -STEP),)),
    )
    return Spec(rid, (x, 0.5, UP), segments, **kw)


def one() -> dict[str, Any]:
    return build_plan(pusher())


def two() -> dict[str, Any]:
    return build_plan(pusher(), pusher("car2", 3.0, "block2"))


def kinds(violations: list[Violation]) -> set[str]:
    return {v.kind for v in violations}


def states(plan: dict[str, Any], robot: str = "car1") -> list[dict[str, Any]]:
    return plan["robots"][robot]["states"]


# ---- valid plans ----------------------------------------------------------------------
@pytest.mark.parametrize("plan", [one(), two()], ids=["one robot", "two robots"])
def test_valid_plans_pass(plan: dict[str, Any]) -> None:
    assert check_plan(plan) == []
    assert check_plan(json.loads(json.dumps(plan))) == []  # and after a JSON round trip


def test_valid_plan_with_turned_approach_and_rotated_blocks() -> None:
    """An approach starting with a 0.2 rad arc: the push heading and the resting blocks are rotated."""
    plan = build_plan(pusher(approach=(Seg("approach", "block1", 1, STEP, 1.0), Seg("approach", "block1", 5))))
    assert states(plan)[6]["yaw"] == pytest.approx(UP + 0.2)
    assert check_plan(plan) == []


# ---- kinematics -----------------------------------------------------------------------
def test_teleport_is_a_kinematics_violation() -> None:
    plan = one()
    states(plan)[3]["x"] += 1.0
    found = [v for v in check_plan(plan) if v.kind == "kinematics"]
    assert [(v.robot, v.t) for v in found] == [("car1", 1.0), ("car1", 1.5)]
    assert "v_max*dt = 0.2 m" in found[0].message


def test_push_turning_sharper_than_the_push_limit() -> None:
    """0.2 rad over 0.2 m needs R = 1.0 m; pushing allows R >= 1.69 m (0.118 rad), approaching R >= 0.90 m."""
    push = (Seg("push", "block1", 2), Seg("push", "block1", 1, STEP, 1.0), Seg("push", "block1", 2))
    plan = build_plan(pusher(push=push), arena=(-5.0, -5.0, 9.0, 11.0))  # room for the infeasible loop
    found = check_plan(plan)
    assert kinds(found) == {"kinematics"}
    assert [(v.robot, v.t) for v in found] == [("car1", 4.0)]
    plan["phases"]["push"]["steer_limit"] = 0.314  # the approach limit: the same step is feasible
    assert check_plan(plan) == []


def test_reversing_needs_a_reverse_phase() -> None:
    plan = one()
    assert states(plan)[11]["phase"] == "backoff"  # the valid plan reverses 0.2 m in backoff
    states(plan)[11]["phase"] = "approach"
    found = check_plan(plan)
    assert kinds(found) == {"kinematics"}
    assert found[0].t == 11 * DT and "Dubins" in found[0].message


def test_moving_while_waiting() -> None:
    plan = one()
    states(plan)[-1]["y"] += 0.05
    found = check_plan(plan)
    assert kinds(found) == {"wait"}
    assert found[0].t == 13 * DT


# ---- collisions and the arena ---------------------------------------------------------
def test_two_robots_overlapping_are_reported_once_per_run() -> None:
    """car2 is parked across car1's path; car1 drives through it during one contiguous interval."""
    plan = build_plan(pusher(), Spec("car2", (0.8, 1.2, 0.0), ()))
    found = check_plan(plan)
    assert kinds(found) == {"collision_robot"}
    assert len(found) == 1
    assert found[0].robot == "car1" and "car2" in found[0].message


def test_driving_into_the_delivered_block() -> None:
    plan = build_plan(pusher(backoff=(Seg("backoff", "block1", 1, STEP),)))  # forward instead of back
    found = check_plan(plan)
    assert kinds(found) == {"collision_block"}
    assert len(found) == 1 and "block1" in found[0].message


def test_driving_through_a_resting_block() -> None:
    extra = {"id": "block9", "start": [1.0, 1.2], "goal": [3.0, 4.0], "size": 0.1}
    plan = build_plan(pusher(), extra_blocks=(extra,))
    found = check_plan(plan)
    assert kinds(found) == {"collision_block", "assignment"}
    hit = next(v for v in found if v.kind == "collision_block")
    assert "block9" in hit.message and hit.robot == "car1"


def test_driving_through_an_obstacle() -> None:
    plan = one()
    plan["scenario"]["obstacles"] = [{"id": "wall", "center": [1.0, 4.0], "size": [1.0, 0.2], "yaw": 0.3}]
    assert check_plan(plan) == []  # beyond the delivery: never reached
    plan["scenario"]["obstacles"][0]["center"] = [1.3, 2.4]
    found = check_plan(plan)
    assert kinds(found) == {"collision_block"} and "obstacle wall" in found[0].message


def test_robot_and_pushed_block_must_stay_in_the_arena() -> None:
    plan = one()
    plan["scenario"]["arena"] = [-0.5, -0.5, 4.5, 3.1]  # the pushed block reaches y = 3.16
    found = check_plan(plan)
    assert kinds(found) == {"arena"} and "pushing block1" in found[0].message
    plan["scenario"]["arena"] = [0.9, -0.5, 4.5, 6.5]  # the car is 0.25 m wide at x = 1
    found = check_plan(plan)
    assert kinds(found) == {"arena"}
    assert len(found) == 1 and found[0].t == 0.0  # one run covering the whole plan


# ---- pushes: contact, delivery, assignment --------------------------------------------
def test_push_starting_off_the_contact_pose() -> None:
    plan = one()
    plan["scenario"]["blocks"][0]["start"][0] += 0.05
    found = check_plan(plan)
    assert kinds(found) == {"contact"}
    assert found[0].t == 6 * DT and "0.05 m" in found[0].message


def test_push_ending_away_from_the_goal() -> None:
    plan = one()
    plan["scenario"]["blocks"][0]["goal"][1] += 0.2
    found = check_plan(plan)
    assert kinds(found) == {"delivery"}
    assert found[0].t == 11 * DT and "0.2 m" in found[0].message


def test_push_still_running_at_the_last_state() -> None:
    plan = build_plan(pusher(backoff=()), n_states=12)
    assert check_plan(plan) == []
    states(plan)[-1].update(phase="push", block="block1")
    found = check_plan(plan)
    assert kinds(found) == {"delivery"} and "still running" in found[0].message


@pytest.mark.parametrize(
    "assignment",
    [{"car1": []}, {"car1": ["block2"], "car2": ["block1"]}, {"car1": ["block1", "block2"], "car2": ["block2"]}],
)
def test_assignment_mismatch(assignment: dict[str, list[str]]) -> None:
    plan = two()
    plan["assignment"] = assignment
    assert kinds(check_plan(plan)) == {"assignment"}


def test_a_scenario_fixed_assignment_does_not_bind_the_plan() -> None:
    """Upstream files fix an assignment; a plan made with ECBS-TA's assignment is still valid."""
    plan = two()
    plan["scenario"]["assignment"] = {"car1": ["block1"], "car2": ["block2"]}
    assert check_plan(plan) == []
    plan["scenario"]["assignment"] = {"car1": ["block2"], "car2": ["block1"]}
    assert check_plan(plan) == []


def test_block_offset_field_is_informational() -> None:
    """The checker places each block at car front + half its size, whatever ``car.block_offset`` says."""
    plan = two()
    plan["car"]["block_offset"] = 0.45
    assert check_plan(plan) == []


def test_block_pushed_twice() -> None:
    """car1 pushes block1 a second time after delivering it: reported, and the second contact is checked
    against the delivered position."""
    plan = build_plan(pusher(), n_states=15)
    states(plan)[13].update(phase="push", block="block1")  # a one-state push from the backed-off pose
    found = check_plan(plan)
    assert "assignment" in kinds(found) and "contact" in kinds(found)
    assert any("pushed 2 times" in v.message for v in found)


# ---- formats --------------------------------------------------------------------------
def _set(path: tuple[Any, ...], value: Any) -> Any:
    def mutate(plan: dict[str, Any]) -> dict[str, Any]:
        node = plan
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        return plan

    return mutate


def _delete(*path: Any) -> Any:
    def mutate(plan: dict[str, Any]) -> dict[str, Any]:
        node = plan
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
        return plan

    return mutate


CAR1 = ("robots", "car1", "states")
BROKEN = {
    "missing dt": (_delete("dt"), "format"),
    "dt zero": (_set(("dt",), 0), "format"),
    "missing car field": (_delete("car", "front"), "format"),
    "string wheelbase": (_set(("car", "wheelbase"), "0.29"), "format"),
    "NaN x": (_set((*CAR1, 2, "x"), math.nan), "format"),
    "infinite yaw": (_set((*CAR1, 2, "yaw"), math.inf), "format"),
    "huge int t": (_set((*CAR1, 2, "t"), 10**400), "format"),
    "bool y": (_set((*CAR1, 2, "y"), True), "format"),
    "wrong format": (_set(("format",), "pushr-plan/2"), "format"),
    "unknown phase": (_set((*CAR1, 0, "phase"), "dance"), "format"),
    "undefined phase": (_delete("phases", "backoff"), "format"),
    "unknown block": (_set((*CAR1, 0, "block"), "block7"), "format"),
    "push without block": (_set((*CAR1, 7, "block"), None), "format"),
    "reverse not bool": (_set(("phases", "push", "reverse"), "no"), "format"),
    "steer limit too big": (_set(("phases", "push", "steer_limit"), 2.0), "format"),
    "missing robot": (_delete("robots", "car2"), "format"),
    "extra robot": (_set(("robots", "car9"), {"states": []}), "format"),
    "empty states": (_set(("robots", "car2", "states"), []), "format"),
    "bad arena": (_set(("scenario", "arena"), [0, 0, 1]), "format"),
    "no blocks": (_set(("scenario", "blocks"), []), "format"),
    "assignment to unknown robot": (_set(("assignment", "car9"), []), "format"),
    "assignment of unknown block": (_set(("assignment", "car1"), ["block7"]), "format"),
    "unequal state counts": (lambda p: p["robots"]["car2"]["states"].pop() and p, "time_grid"),
    "time off the grid": (_set((*CAR1, 3, "t"), 1.6), "time_grid"),
}


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_broken_formats_are_reported_not_raised(name: str) -> None:
    mutate, kind = BROKEN[name]
    found = check_plan(mutate(two()))
    assert kinds(found) == {kind}
    assert all("\n" not in v.message for v in found)


@pytest.mark.parametrize("plan", [None, [], "plan", 3.0, {}])
def test_not_a_plan_object(plan: Any) -> None:
    assert kinds(check_plan(plan)) == {"format"}


def test_violations_are_capped_per_kind() -> None:
    plan = build_plan(pusher(), n_states=60)
    for k in range(13, 60, 2):
        states(plan)[k]["y"] -= 0.01  # 24 states off: 47 wait steps move back and forth
    found = [v for v in check_plan(plan) if v.kind == "wait"]
    assert len(found) == MAX_PER_KIND + 1
    assert found[-1].message == f"... and {47 - MAX_PER_KIND} more wait violations"


def test_summarize_gives_one_line_per_violation() -> None:
    plan = one()
    states(plan)[3]["x"] += 1.0
    plan["scenario"]["blocks"][0]["goal"][1] += 0.2
    found = check_plan(plan)
    text = summarize(found)
    assert len(text.splitlines()) == len(found)
    assert text.splitlines()[0].startswith("kinematics [car1] t=1 s: ")
    assert summarize([]) == ""


# ---- read_document ------------------------------------------------------------------------
def test_load_plan_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(two()))
    assert read_document(path) == two()
    assert check_plan(read_document(str(path))) == []


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (None, "cannot read"),
        ("{not json", "is not valid JSON"),
        ("[1, 2]", "expected a JSON object"),
        ('{"format": "pushr-plan/0"}', "expected 'pushr-plan/1'"),
        ("{}", "expected 'pushr-plan/1'"),
        (b"\xff\xfe\x00", "not UTF-8"),
    ],
)
def test_load_plan_errors_are_one_line(tmp_path: Path, content: str | bytes | None, expected: str) -> None:
    path = tmp_path / "plan.json"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    with pytest.raises(FieldError) as info:
        read_document(path)
    message = str(info.value)
    assert message.startswith("PLAN: ") and expected in message and "\n" not in message


# ---- properties -----------------------------------------------------------------------
FAR = ({"id": "far", "start": [3.5, 5.5], "goal": [3.5, 5.9], "size": 0.1},)


def one_step(phase: str, length: float, curvature: float) -> list[Violation]:
    """Kinematics violations of a single step from (2, 3, 0.4) in ``phase``."""
    block = "block1" if phase == "push" else None  # a push names its block (the builder places it)
    spec = Spec("car1", (2.0, 3.0, 0.4), (Seg(phase, block, 1, length, curvature),))
    return [v for v in check_plan(build_plan(spec, n_states=2, extra_blocks=FAR)) if v.kind == "kinematics"]


PHASE = st.sampled_from(["approach", "push", "backoff"])
UNIT = st.floats(0.0, 1.0)


@settings(max_examples=60)
@given(PHASE, UNIT, st.floats(-0.999, 0.999), st.booleans())
def test_steps_within_the_limits_pass(phase: str, length: float, bend: float, backwards: bool) -> None:
    sign = -1.0 if backwards and phase == "backoff" else 1.0
    assert one_step(phase, sign * length * STEP, bend * KAPPA[phase]) == []


@settings(max_examples=60)
@given(PHASE, st.floats(1.05, 3.0), st.floats(-1.0, 1.0))
def test_steps_longer_than_v_max_dt_fail(phase: str, scale: float, bend: float) -> None:
    assert len(one_step(phase, scale * STEP, bend * KAPPA[phase])) == 1


@settings(max_examples=60)
@given(PHASE, st.floats(0.5, 1.0), st.floats(1.05, 3.0), st.sampled_from([-1.0, 1.0]))
def test_steps_sharper_than_the_limit_fail(phase: str, length: float, scale: float, side: float) -> None:
    """Turning by theta needs a path of at least R * theta; here R * theta = scale * v_max * dt."""
    assert len(one_step(phase, length * STEP, side * scale * KAPPA[phase] / length)) == 1


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path into a JSON value."""
    if isinstance(node, dict):
        items = list(node.items())
    elif isinstance(node, list):
        items = list(enumerate(node))
    else:
        return []
    out = []
    for key, child in items:
        out.append((*prefix, key))
        out += _paths(child, (*prefix, key))
    return out


PATHS = _paths(two())
JSON_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**400), 10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.lists(st.floats(-10, 10), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


@settings(max_examples=150)
@given(st.sampled_from(PATHS), JSON_VALUES, st.booleans())
def test_any_corruption_is_reported_not_raised(path: tuple[Any, ...], value: Any, delete: bool) -> None:
    plan = two()
    node = plan
    for key in path[:-1]:
        node = node[key]
    if delete and isinstance(node, dict):
        del node[path[-1]]
    else:
        node[path[-1]] = value
    found = check_plan(plan)
    assert all(v.kind in KINDS and "\n" not in v.message for v in found)


# ---- a larger plan ----------------------------------------------------------------------
def test_four_robots_by_150_states_check_clean() -> None:
    """Every robot moves at every step: 4 x 149 curve lengths, 4 x 149 x 3 interpolated poses.  (The checker's
    speed is a benchmark, not a test: benchmarks/bench_plan_check.py, BENCHMARKS.md.)"""
    specs = [
        Spec(
            f"car{i}",
            (1.0 + 2.0 * i, 0.5, UP),
            (
                Seg("approach", f"block{i}", 80, STEP, 0.0),
                Seg("push", f"block{i}", 60),
                Seg("backoff", f"block{i}", 9, -STEP),
            ),
        )
        for i in range(4)
    ]
    plan = build_plan(*specs, n_states=150, bounds=(0.0, 0.0, 8.0, 30.0), arena=(-0.5, -0.5, 8.5, 30.5))
    assert check_plan(plan) == []


def test_a_step_where_ompls_reeds_shepp_length_is_wrong_passes() -> None:
    """OMPL's Reeds-Shepp distance for this straight 0.0969 m reverse step at turning radius 3 m is 0.234 m at
    the exact poses (more than v_max * dt = 0.2 m); the checker's length, robust to that, is the true 0.0969 m."""
    phases = copy.deepcopy(PHASES)
    phases["backoff"]["steer_limit"] = 0.0964  # radius 0.29 / tan(0.0964) = 3.0 m, as CL-CBS's car
    stepper = Spec("car2", (1.52, 5.121, 0.27989303000908095), (Seg("backoff", None, 1, -0.0969),))
    plan = build_plan(pusher(), stepper)
    plan["phases"] = phases
    assert check_plan(plan) == []


@given(
    st.floats(0.0, 4.0),
    st.floats(0.0, 6.0),
    st.floats(-math.pi, math.pi),
    st.floats(-0.2, 0.2),
    st.floats(-0.2, 0.2),
    st.floats(1.0, 5.0),
)
def test_the_checkers_path_length_is_the_closed_form_on_straights_and_arcs(
    x: float, y: float, yaw: float, length: float, turn: float, radius: float
) -> None:
    """A straight move of ``length`` is ``|length|`` long; an arc of ``turn`` rad at ``radius`` is
    ``radius * |turn|`` (no shorter path turns that much at that radius).  Tolerance 1e-6 m: OMPL's own round-off
    on top of ``radius * JITTER``."""
    from pushr.models.curves import robust_curve

    start = (x, y, yaw)
    straight = advance(start, length, 0.0)
    assert robust_curve(start, straight, radius, True)[0] == pytest.approx(abs(length), abs=1e-6)
    arc = advance(start, radius * turn, 1.0 / radius)
    assert robust_curve(start, arc, radius, True)[0] == pytest.approx(radius * abs(turn), abs=1e-6)
