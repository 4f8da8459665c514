"""Exceptions with the exit codes the CLI maps them to.

Every error a user can cause by bad input derives from :class:`InputError`
(exit code 2); its message is a single line of the form ``field: problem``.
"""

from __future__ import annotations


class PushrError(Exception):
    """Base class of every error the project raises on purpose."""

    exit_code: int = 1


class InputError(PushrError):
    """Bad input from the user (a file, a flag, a value): exit code 2."""

    exit_code = 2


class FieldError(InputError):
    """Bad input located at a field of a file or a flag.

    The message is ``field: problem`` on one line, e.g.
    ``robots[1].start: expected [x, y, yaw], got a string``.  Domain code names its own fields (``sim``,
    ``video``, ``method``); the command line says which of its flags set each (:meth:`with_field`).
    """

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = " ".join(str(problem).split())  # always one line
        super().__init__(f"{field}: {self.problem}" if field else self.problem)

    def with_field(self, field: str) -> FieldError:
        """The same error (same class, same problem) located at ``field`` instead, e.g. the flag that set it."""
        moved = type(self).__new__(type(self))  # (copy.copy would call __init__ with the message alone)
        moved.__dict__.update(self.__dict__, field=field)
        Exception.__init__(moved, f"{field}: {self.problem}" if field else self.problem)
        return moved


class ScenarioError(FieldError):
    """A scenario file or object that cannot be loaded or is invalid."""
