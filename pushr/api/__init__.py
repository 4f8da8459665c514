"""pushr's public Python API: the command line's twin, one function per job (docs/api.md).

Everything here is also importable as ``pushr.NAME`` (``import pushr; pushr.run_trial("S2.a")``): the package
loads this module only when one of these names is first used, so ``import pushr`` stays fast.  The command line
(:mod:`pushr.cli`) is built on exactly these calls.

==========================  ======================================  ==============================================
job                         call                                    command line
==========================  ======================================  ==============================================
the built-in scenarios      :func:`list_scenarios`                  ``pushr scenario list``
load / check a scenario     :func:`load_scenario`,                  ``pushr scenario validate``
                            :func:`validate_scenario`
draw a scenario             :func:`draw_scenario`                   ``pushr scenario show``
task assignment             :func:`assign`                          ``pushr assign``
plan                        :func:`plan`                            ``pushr plan``
check a plan                :func:`check_plan` (:func:`load_plan`)  ``pushr plan check``
one trial                   :func:`run_trial`                       ``pushr run``
                            (:func:`trial_setup`: checked, not run)
an experiment into a store  :func:`run_experiment`                  ``pushr experiment run``
                            (:func:`load_config`)
read a store                :func:`read_results` (a DataFrame)      (none: the store's rows, a trial each)
the tables of a store       :func:`experiment_tables`               ``pushr experiment tables``
the steering limit          :func:`derive_limit`                    ``pushr mechanics derive``
the limit over mu (, speed) :func:`sweep_limits`                    ``pushr mechanics sweep``
the paper's figures         :func:`figures`                         ``pushr figures``
==========================  ======================================  ==============================================

Units are SI (m, s, rad) and every argument's unit is in its function's docstring.  Bad arguments raise
:class:`~pushr.util.errors.FieldError` (``InputError``, exit code 2 on the command line), one line naming the
argument at fault (``time_limit: must be > 0 s, got 0``) or, inside a file, the field (``robots[1].start: ...``);
a search that runs out of time raises ``AssignmentTimeout`` or ``PlanningFailed`` (exit code 3).  A failed
trial is a result, not an error.
"""

from pushr.api.mechanics import DerivedLimits, LimitSweep, derive_limit, pusher_geometry, sweep_limits
from pushr.api.pictures import FIGURE_NAMES, figures
from pushr.api.planning import PlanCheck, ScenarioPlan, assign, check_plan, load_plan, plan
from pushr.api.results import ExperimentTables, experiment_tables, load_config, read_results, run_experiment
from pushr.api.scenarios import (
    ScenarioInfo,
    ValidatedScenario,
    draw_scenario,
    list_scenarios,
    load_scenario,
    validate_scenario,
)
from pushr.api.trials import TrialRun, TrialSetup, run_trial, trial_setup
from pushr.util.errors import FieldError, InputError, PushrError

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
