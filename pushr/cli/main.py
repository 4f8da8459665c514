"""Entry point of the ``pushr`` console script.

Each command group lives in its own module with a ``register(subparsers)``
function; heavy libraries are imported inside the command handlers so that
``pushr --help`` and quick commands start fast.  Errors the user can cause
(:class:`~pushr.util.errors.PushrError`) print one line and exit with their code
(2 for bad input); a bug still shows its traceback.  Every command runs inside
:func:`pushr.util.interrupt.stop_on_signals`: Ctrl-C and SIGTERM stop it with exit
status 130 and 143 (long commands keep what finished and say how to resume).
Run as the program (``argv`` None), an interrupted command then ends the process
at once: the interpreter's teardown of CasADi's solvers and numba's kernels
alone can take seconds, and everything worth keeping is stored by then.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from pushing_mechanics.errors import MechanicsInputError
from pushr import __version__
from pushr.cli import (
    assign_cmd,
    demo_cmd,
    experiment_cmd,
    figures_cmd,
    lab_cmd,
    mechanics_cmd,
    mpc_cmd,
    plan_cmd,
    run_cmd,
    scenario_cmd,
)
from pushr.util import interrupt
from pushr.util.errors import FieldError, PushrError

Handler = Callable[[argparse.Namespace], int]

# Optional dependencies (import name -> the install that brings it).  A command that needs one of them and
# finds it missing ends with one line naming the extra, never a traceback; any other missing module is a
# broken install and still shows its traceback.
OPTIONAL_MODULES = {
    "ray": "the 'ray' extra: pip install '.[ray]' (in the pushr checkout)",
    "motioncapture": "the 'lab' extra: pip install '.[lab]' (in the pushr checkout)",
    "rosbags": "the 'lab' extra: pip install '.[lab]' (in the pushr checkout)",
}


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line and exit with code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> Parser:
    parser = Parser(
        prog="pushr",
        description="Multirobot nonprehensile rearrangement: car-like robots push blocks to their goals.",
    )
    parser.add_argument("--version", action="version", version=f"pushr {__version__}")
    groups = parser.add_subparsers(title="command groups", metavar="GROUP", parser_class=Parser)
    groups.required = True
    for module in (
        scenario_cmd,
        mechanics_cmd,
        assign_cmd,
        plan_cmd,
        mpc_cmd,
        run_cmd,
        experiment_cmd,
        figures_cmd,
        lab_cmd,
        demo_cmd,
    ):
        module.register(groups)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(plan_cmd.rewrite_argv(list(sys.argv[1:] if argv is None else argv)))
    with interrupt.stop_on_signals():
        code = _run(args.handler, args)
        interrupted = interrupt.received() is not None
    if interrupted and argv is None:  # the program: end now, not after seconds of teardown (all is stored)
        interrupt.exit_now(code)
    return code


# The flag that sets each field domain code names in its errors (a command may override: set_defaults(flags=...)).
FLAGS = {
    "sim": "--sim",
    "system": "--system",
    "controller": "--controller",
    "controllers": "--controllers",
    "video": "--video",
    "method": "--method",
    "cost": "--cost",
    "cell": "--cell",
    "w": "--w",
    "assignment": "--assignment",
    "name": "--name",
}


def _run(handler: Handler, args: argparse.Namespace) -> int:
    try:
        try:
            return handler(args)
        except FieldError as exc:
            flag = {**FLAGS, **getattr(args, "flags", {})}.get(exc.field)
            if flag is None:
                raise
            raise exc.with_field(flag) from None
    except (PushrError, MechanicsInputError) as exc:
        print(f"pushr: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except ModuleNotFoundError as exc:
        if exc.name not in OPTIONAL_MODULES:
            raise
        print(
            f"pushr: error: this command needs {exc.name}, which is not installed: {OPTIONAL_MODULES[exc.name]}",
            file=sys.stderr,
        )
        return 2
    except KeyboardInterrupt as exc:
        print("pushr: interrupted", file=sys.stderr)
        return interrupt.exit_code(exc)
    except BrokenPipeError:  # e.g. `pushr scenario list | head -1`
        sys.stderr.close()
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
