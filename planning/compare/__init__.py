"""The comparison of planners, in modules with one job each:

- :mod:`planning.compare.harness`: runs every planner on the same tasks through the same stages
  (plan, validate, raw check, shortcut, time, certify, dense re-check, measure), on workers (Ray or a process pool) or
  serially with the same records;
- :mod:`planning.compare.records`: the records (:class:`TrialRecord`, :class:`Comparison`);
- :mod:`planning.compare.writers`: their files (CSV, JSON, SQLite in OMPL's benchmark layout);
- :mod:`planning.compare.summary`: the table of one row per planner and the paired tests;
- :mod:`planning.compare.report`: the markdown report of a run over all segments;
- :mod:`planning.compare.backends`: where the trials run when not in this process (Ray actors, or a process pool);
- :mod:`planning.compare.session`: a run with its files (checks, lock, streaming, Ctrl-C, resume), as ``plan-compare`` does it.

The names most callers need are importable from here.
"""

from planning.compare.harness import (
    TIMINGS,
    ComparisonSettings,
    PlannerOutputError,
    SettingsError,
    TrialContext,
    compare_planners,
    goal_ik_time,
    load_planners,
    run_comparison,
    run_trial,
    select_tasks,
    trial_seed,
    validate_plan,
)
from planning.compare.records import Comparison, TrialRecord, replay_items
from planning.compare.summary import (
    REFERENCE_PLANNER,
    CommonMedians,
    PlannerSummary,
    common_task_medians,
    format_common_medians,
    format_table,
    summarize,
    wilson_interval,
)
from planning.compare.writers import RESULT_FILES, ResultWriter, existing_results, load_records, write_results

__all__ = [
    "RESULT_FILES",
    "REFERENCE_PLANNER",
    "TIMINGS",
    "CommonMedians",
    "Comparison",
    "PlannerOutputError",
    "PlannerSummary",
    "ResultWriter",
    "SettingsError",
    "TrialRecord",
    "ComparisonSettings",
    "TrialContext",
    "compare_planners",
    "common_task_medians",
    "existing_results",
    "format_common_medians",
    "format_table",
    "goal_ik_time",
    "load_planners",
    "load_records",
    "replay_items",
    "run_comparison",
    "run_trial",
    "select_tasks",
    "summarize",
    "trial_seed",
    "validate_plan",
    "wilson_interval",
    "write_results",
]
