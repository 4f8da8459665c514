"""The one exception of :mod:`pushing_mechanics` for bad input (it does not depend on pushr)."""

from __future__ import annotations


class MechanicsInputError(ValueError):
    """A bad parameter: the message is ``field: problem`` on one line; command lines exit with code 2."""

    exit_code = 2

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")
