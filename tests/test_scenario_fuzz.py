"""The loader never fails with anything but ScenarioError, whatever YAML it is fed."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml
from hypothesis import example, given, settings
from hypothesis import strategies as st

from pushr.models.scenario import Scenario
from pushr.models.scenario_io import load_scenario, parse_scenario, scenario_to_native
from pushr.util.errors import ScenarioError

from .conftest import UPSTREAM
from .scenario_docs import base, dump

SEEDS_TEXT = (
    [dump(base())]
    + [(UPSTREAM / f"ex{i}.yaml").read_text() for i in (1, 4, 6, 9)]
    + [(UPSTREAM / "mushr_coordination_benchmark_ex8.yaml").read_text()]
)
SEED_DOCS: list[Any] = [base(), scenario_to_native(load_scenario("S4.b"))] + [
    yaml.safe_load((UPSTREAM / f"ex{i}.yaml").read_text()) for i in (3, 8)
]

KEYS = [
    "id",
    "start",
    "goal",
    "robots",
    "blocks",
    "workspace",
    "bounds",
    "arena",
    "obstacles",
    "assignment",
    "push_heading",
    "size",
    "car1",
    "task1",
    "minx",
    "maxy",
    "num_agent",
    "num_task",
    "waypoints",
    "p1",
    "x",
    "t",
]
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.sampled_from([10**400, -(10**400), 1e308, 0, 1]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.sampled_from(KEYS),
)
# Values that have broken loaders before: huge integers, non-finite floats, wrong types.
nasty = st.sampled_from(
    [10**400, -(10**400), float("nan"), float("inf"), True, None, "", "x", [], {}, [1, 2], -1, 0, 1e-300]
).map(copy.deepcopy)  # fresh objects: the test mutates what it draws
values = st.recursive(
    scalars,
    lambda children: st.one_of(
        st.lists(children, max_size=5),
        st.dictionaries(st.one_of(st.sampled_from(KEYS), st.text(max_size=6), st.integers(0, 5)), children, max_size=5),
    ),
    max_leaves=30,
)


def loads_or_scenario_error(text: str | bytes) -> None:
    try:
        result = parse_scenario(text)
    except ScenarioError as exc:
        assert "\n" not in str(exc)
        return
    assert isinstance(result, Scenario)


@given(values)
@example({"robots": None, "\n": None})  # found by hypothesis: a key with a newline broke the one-line error
def test_random_documents(doc: Any) -> None:
    loads_or_scenario_error(yaml.safe_dump(doc))


@given(st.dictionaries(st.sampled_from(KEYS), values, max_size=8))
def test_random_mappings_with_scenario_keys(doc: dict[str, Any]) -> None:
    loads_or_scenario_error(yaml.safe_dump(doc))


@given(
    st.sampled_from(SEEDS_TEXT),
    st.lists(
        st.tuples(st.integers(0, 10**6), st.integers(0, 3), st.sampled_from(list("[]{}:,-. 0123456789\n#'\"!&*xyz\t"))),
        min_size=1,
        max_size=8,
    ),
)
def test_mutated_texts(text: str, edits: list[tuple[int, int, str]]) -> None:
    chars = list(text)
    for position, kind, char in edits:
        i = position % (len(chars) + 1)
        if kind == 0 and chars:
            del chars[min(i, len(chars) - 1)]
        elif kind == 1:
            chars.insert(i, char)
        elif chars:
            chars[min(i, len(chars) - 1)] = char
    loads_or_scenario_error("".join(chars))


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, prefix + (i,))
    return out


@settings(max_examples=300)
@given(st.sampled_from(range(len(SEED_DOCS))), st.data())
def test_structural_mutations(index: int, data: st.DataObject) -> None:
    doc = copy.deepcopy(SEED_DOCS[index])
    for _ in range(data.draw(st.integers(1, 3))):
        paths = [p for p in _paths(doc) if p]
        if not paths:
            break
        path = data.draw(st.sampled_from(paths))
        parent: Any = doc
        for key in path[:-1]:
            parent = parent[key]
        if data.draw(st.booleans()):
            parent[path[-1]] = data.draw(st.one_of(nasty, values))
        elif isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent.pop(path[-1])
    loads_or_scenario_error(yaml.safe_dump(doc))


@given(st.binary(max_size=200))
def test_random_bytes(raw: bytes) -> None:
    loads_or_scenario_error(raw)


def test_deep_nesting(tmp_path: Path) -> None:
    loads_or_scenario_error("robots: " + "[" * 5000 + "]" * 5000)
