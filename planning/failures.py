"""Why a trial failed: one enum, the same in every record, table and file.

Each value names the stage of the pipeline that failed (``planning.compare``):

- the task: ``invalid_start`` / ``invalid_goal``: the start or goal configuration is in
  collision in the task's query (contact, no margin), checked before any planner runs (the pair
  and its depth named): a problem no planner can solve, never blamed on one;
- planning: ``no_path`` (the planner found none), ``budget_exhausted`` (it stopped on its
  collision-check budget), ``time_limit`` (it stopped on the wall clock, the safety net),
  ``rollout_collision`` / ``rollout_stalled`` (a planner that executes its motion step by step,
  a policy or a local controller, learned or not, collided on the way, or ran out of steps short
  of the goal: the kind any such planner reports, not only ``rl``'s), ``planner_error`` (it raised), ``invalid_output`` (it returned something
  that is not a finite path of the right shape within the limits from the task's start);
- ``raw_path_invalid``: the planner's own path collides, checked with no margin at a
  fraction (``planning.pipeline.metrics.RAW_CHECK_FACTOR``) of the cell's edge step, finer than the step
  the planners check with (a planner bug, never blamed on the harness);
- ``timing_failed``: TOPP-RA found no parameterisation within the limits;
- ``timing_collision``: the path was valid but its timed trajectory still collides (at a dense
  sample, or at one of the certificate's queries between them) or leaves the position limits
  after the harness's bounded refinements;
- ``certificate_disagrees``: the certificate proved the timed trajectory collision-free and a
  dense sample found it in collision: a bug of the certificate or of the model's queries, never
  the planner's and never a success;
- ``uncertified``: the timed trajectory passes the dense sampled check, but the certificate
  (``planning.pipeline.certificate``) cannot prove it collision-free (a pair came closer than its floor,
  or it ran out of queries): never a success;
- ``goal_miss``: the timed trajectory ends outside the goal tolerances;
- ``worker_lost``: the worker process running the trial died (killed, out of memory, a crash)
  on its first run and on its retry on a fresh worker (``planning.compare.backends``).
"""

from __future__ import annotations

import enum


class FailureKind(str, enum.Enum):
    """Why a trial failed (the value is what the CSV, JSON and SQLite files hold)."""

    INVALID_START = "invalid_start"
    INVALID_GOAL = "invalid_goal"
    NO_PATH = "no_path"
    BUDGET_EXHAUSTED = "budget_exhausted"
    TIME_LIMIT = "time_limit"
    ROLLOUT_COLLISION = "rollout_collision"
    ROLLOUT_STALLED = "rollout_stalled"
    PLANNER_ERROR = "planner_error"
    INVALID_OUTPUT = "invalid_output"
    RAW_PATH_INVALID = "raw_path_invalid"
    TIMING_FAILED = "timing_failed"
    TIMING_COLLISION = "timing_collision"
    CERTIFICATE_DISAGREES = "certificate_disagrees"
    UNCERTIFIED = "uncertified"
    GOAL_MISS = "goal_miss"
    WORKER_LOST = "worker_lost"

    def __str__(self) -> str:
        return self.value


class StopReason(str, enum.Enum):
    """What ended a planner's search (the value is what the files hold)."""

    SOLUTION = "solution"  # it found a path, or proved it has none (an optimiser's verdict)
    BUDGET = "budget"  # its deterministic budget: collision checks, iterations, cascade stages
    TIME = "time"  # the wall clock, a safety net

    def __str__(self) -> str:
        return self.value


def parse_enum(kind: type[enum.Enum], value, what: str):
    """``value`` as a member of ``kind`` (a member, or its string value); None for None or "".

    Raises:
        ValueError: an unknown value, named, with the known ones.
    """
    if value is None or value == "":
        return None
    if isinstance(value, kind):
        return value
    try:
        return kind(value)
    except ValueError:
        known = ", ".join(m.value for m in kind)
        raise ValueError(f"unknown {what} {value!r}; known: {known}.") from None
