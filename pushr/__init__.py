"""pushr: multirobot nonprehensile rearrangement with car-like robots.

``import pushr`` gives the public API (:mod:`pushr.api`, docs/api.md): ``pushr.load_scenario``, ``pushr.plan``,
``pushr.run_trial``, ``pushr.run_experiment``, ``pushr.read_results``, ``pushr.derive_limit``, ``pushr.figures``
and the rest of ``pushr.api.__all__``.  The names are loaded on first use (PEP 562), so importing the package
costs nothing: the command line, which imports it first, starts as fast as before.

The package is layered, each layer importing only those below it (docs/architecture.md):
:mod:`pushr.util` (plumbing) and :mod:`pushr.models` (the domain model) at the bottom, then
:mod:`pushr.search`, :mod:`pushr.assignment` and :mod:`pushr.planning`, :mod:`pushr.control`, :mod:`pushr.sim`,
:mod:`pushr.trial` and :mod:`pushr.metrics`, the top-level packages ``experiments`` and ``paper_figures``,
:mod:`pushr.viz`, the API :mod:`pushr.api`, and :mod:`pushr.cli`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:  # what type checkers see; at run time __getattr__ loads them
    from pushr.api import (
        FIGURE_NAMES,
        DerivedLimits,
        ExperimentTables,
        FieldError,
        InputError,
        LimitSweep,
        PlanCheck,
        PushrError,
        ScenarioInfo,
        ScenarioPlan,
        TrialRun,
        TrialSetup,
        ValidatedScenario,
        assign,
        check_plan,
        derive_limit,
        draw_scenario,
        experiment_tables,
        figures,
        list_scenarios,
        load_config,
        load_plan,
        load_scenario,
        plan,
        pusher_geometry,
        read_results,
        run_experiment,
        run_trial,
        sweep_limits,
        trial_setup,
        validate_scenario,
    )

__all__ = [
    "FIGURE_NAMES",
    "DerivedLimits",
    "ExperimentTables",
    "FieldError",
    "InputError",
    "LimitSweep",
    "PlanCheck",
    "PushrError",
    "ScenarioInfo",
    "ScenarioPlan",
    "TrialRun",
    "TrialSetup",
    "ValidatedScenario",
    "__version__",
    "assign",
    "check_plan",
    "derive_limit",
    "draw_scenario",
    "experiment_tables",
    "figures",
    "list_scenarios",
    "load_config",
    "load_plan",
    "load_scenario",
    "plan",
    "pusher_geometry",
    "read_results",
    "run_experiment",
    "run_trial",
    "sweep_limits",
    "trial_setup",
    "validate_scenario",
]


def __getattr__(name: str) -> Any:
    """``pushr.NAME`` for a name of the public API: loads :mod:`pushr.api` on first use (PEP 562)."""
    if name == "__version__" or name not in __all__:
        raise AttributeError(f"module 'pushr' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module("pushr.api"), name)
    globals()[name] = value  # later look-ups find it without coming here
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
