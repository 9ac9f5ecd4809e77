"""The comparison of planners, in modules with one job each:

- :mod:`planning.compare.settings`: how a comparison runs (:class:`ComparisonSettings`, the timings, the backends);
- :mod:`planning.compare.harness`: one trial through the stages every planner shares (plan, validate, raw check,
  shortcut, time, certify, dense re-check, measure), and a worker's context;
- :mod:`planning.compare.comparison`: every planner on the same tasks, on workers (Ray or a process pool) or
  serially with the same records;
- :mod:`planning.compare.records`: the records (:class:`TrialRecord`, :class:`Comparison`);
- :mod:`planning.compare.writers`: their files (CSV, JSON, SQLite in OMPL's benchmark layout);
- :mod:`planning.compare.summary`: the table of one row per planner and the paired tests;
- :mod:`planning.compare.report`: the markdown report of a run over all segments;
- :mod:`planning.compare.backends`: where the trials run when not in this process (Ray actors, or a process pool);
- :mod:`planning.compare.session`: a run with its files (checks, lock, streaming, Ctrl-C, resume), as ``plan-compare`` does it.

The names most callers need are importable from here; each is imported from its module when
first asked for, so that importing one module (the records, say) does not load the others.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from planning.compare.comparison import compare_planners, run_comparison
    from planning.compare.harness import (
        PlannerOutputError,
        TrialContext,
        goal_ik_time,
        load_planners,
        run_trial,
        select_tasks,
        trial_seed,
        validate_plan,
    )
    from planning.compare.records import Comparison, TrialRecord, replay_items
    from planning.compare.settings import TIMINGS, ComparisonSettings, SettingsError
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

#: Where each name lives.
_MODULES = {
    "TIMINGS": "planning.compare.settings",
    "ComparisonSettings": "planning.compare.settings",
    "SettingsError": "planning.compare.settings",
    "PlannerOutputError": "planning.compare.harness",
    "TrialContext": "planning.compare.harness",
    "goal_ik_time": "planning.compare.harness",
    "load_planners": "planning.compare.harness",
    "run_trial": "planning.compare.harness",
    "select_tasks": "planning.compare.harness",
    "trial_seed": "planning.compare.harness",
    "validate_plan": "planning.compare.harness",
    "compare_planners": "planning.compare.comparison",
    "run_comparison": "planning.compare.comparison",
    "Comparison": "planning.compare.records",
    "TrialRecord": "planning.compare.records",
    "replay_items": "planning.compare.records",
    "REFERENCE_PLANNER": "planning.compare.summary",
    "CommonMedians": "planning.compare.summary",
    "PlannerSummary": "planning.compare.summary",
    "common_task_medians": "planning.compare.summary",
    "format_common_medians": "planning.compare.summary",
    "format_table": "planning.compare.summary",
    "summarize": "planning.compare.summary",
    "wilson_interval": "planning.compare.summary",
    "RESULT_FILES": "planning.compare.writers",
    "ResultWriter": "planning.compare.writers",
    "existing_results": "planning.compare.writers",
    "load_records": "planning.compare.writers",
    "write_results": "planning.compare.writers",
}

__all__ = [
    "CommonMedians",
    "Comparison",
    "ComparisonSettings",
    "PlannerOutputError",
    "PlannerSummary",
    "REFERENCE_PLANNER",
    "RESULT_FILES",
    "ResultWriter",
    "SettingsError",
    "TIMINGS",
    "TrialContext",
    "TrialRecord",
    "common_task_medians",
    "compare_planners",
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


def __getattr__(name: str) -> Any:
    """A name of :data:`__all__`, imported from its module on first use (PEP 562)."""
    module = _MODULES.get(name)
    if module is None:
        raise AttributeError(f"module 'planning.compare' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value
