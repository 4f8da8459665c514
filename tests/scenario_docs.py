"""A small valid scenario document for tests to mutate."""

from __future__ import annotations

import copy
from typing import Any

import yaml

BASE: dict[str, Any] = {
    "format": "pushr-scenario/1",
    "name": "small",
    "workspace": {"bounds": [0, 0, 4, 6]},
    "robots": [
        {"id": "car1", "start": [0.5, 0.5, 1.5708]},
        {"id": "car2", "start": [3.5, 0.5, 1.5708]},
    ],
    "blocks": [
        {"id": "b1", "start": [1.0, 3.0], "goal": [0.5, 5.5], "push_heading": 1.5708},
        {"id": "b2", "start": [3.0, 3.0], "goal": [3.5, 5.5]},
    ],
}


def base() -> dict[str, Any]:
    return copy.deepcopy(BASE)


def dump(doc: Any) -> str:
    return yaml.safe_dump(doc, sort_keys=False)
