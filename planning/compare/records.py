"""The records of a comparison: one :class:`TrialRecord` per planner and task, and the
:class:`Comparison` that holds a run's records, settings, tasks and trajectories.

Plain data: times in s, lengths in rad (joint space) and m (TCP), clearance in m.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # for the annotations only: the records are read without loading TOPP-RA
    from planning.pipeline.timing import TimedPath
    from planning.tasks import Task


#: Record fields that measure the wall clock (s, or a cost over time), not what a planner did:
#: two runs of the same settings agree on every other field (PRM aside).
TIMING_FIELDS = frozenset(
    {
        "ik_time",
        "planning_time",
        "simplify_time",
        "timing_time",
        "total_time",
        "refinement_time",
        "certificate_time",
        "dense_check_time",
        "progress",
    }
)


@dataclass
class TrialRecord:
    """One planner on one task. Lengths in rad / m, times in s, clearance in m."""

    planner: str
    segment: int
    trial: int
    task_id: str
    seed: int
    success: bool
    failure: str = ""
    failure_kind: str = ""  # a planning.failures.FailureKind value; "" on success
    found_path: bool = False
    stopped_by: str = ""  # what ended the search: solution, budget or time
    ik_time: float = 0.0  # the goal IK's time, for planners that plan to the task's goal_q
    planning_time: float = float("nan")
    simplify_time: float = 0.0
    timing_time: float = float("nan")
    total_time: float = float("nan")  # IK + planning + shortcutting + timing + certificate: to a certified trajectory
    ik_calls: int = 0
    collision_checks: int = 0
    timing_refinements: int = 0  # re-fits of the timed path after its certificate failed
    refinement_time: float = 0.0  # s spent on those re-fits (timing and their certificates)
    certified: bool = False  # the final trajectory is proven collision-free (planning.pipeline.certificate)
    certified_clearance: float = float("nan")  # smallest distance (m) the certificate's queries met; on failure, the one that ended it
    certificate_queries: int = 0  # distance queries of the trial's certificates (refits included)
    certificate_time: float = float("nan")  # s spent certifying (refits included)
    dense_check_time: float = float("nan")  # s of the dense sampled cross-check (not in total_time)
    waypoints: int = 0
    raw_waypoints: int = 0
    raw_joint_length: float = float("nan")
    joint_path_length: float = float("nan")
    tcp_path_length: float = float("nan")
    duration: float = float("nan")
    timing: str = "toppra"  # which timing made the trajectory: toppra, or ruckig (jerk-limited smoothing of it)
    toppra_duration: float = float("nan")  # the TOPP-RA trajectory's duration (s), the time-optimal one
    min_clearance: float = float("nan")
    rms_jerk: float = float("nan")
    peak_jerk_ratio: float = float("nan")  # largest |jerk| / cell.yaml's jerk limit, sampled at 200 Hz (TOPP-RA's jumps: >> 1)
    path: list = field(default_factory=list)
    progress: list = field(default_factory=list)  # [time s, best cost rad] of an anytime planner
    cell_fingerprint: str = ""  # the fingerprint of the cell the trial ran in (planning.cell.fingerprint)
    fallback: bool | None = None  # whether a hybrid planner's fallback ran (None: the planner has none)
    extra: dict = field(default_factory=dict)  # the planner's own notes (PlanResult.extra)

    @classmethod
    def from_dict(cls, d: dict) -> TrialRecord:
        """A record from its JSON form (``null`` read back as NaN in the float fields)."""
        if not isinstance(d, dict):
            raise ValueError(f"a trial record is a JSON object, got {type(d).__name__}.")
        known = {f.name: f for f in fields(cls)}
        extra = d.get("extra")
        if "fallback" not in d and isinstance(extra, dict) and "fallback" in extra:  # written before records had the field
            d = d | {"fallback": bool(extra["fallback"]), "extra": {k: v for k, v in extra.items() if k != "fallback"}}
        values: dict[str, Any] = {}
        for k, v in d.items():
            if k in known:
                values[k] = float("nan") if v is None and known[k].type == "float" else v
        return cls(**values)


@dataclass
class Comparison:
    """All trial records of one run, the planners that could not run, and the trajectories."""

    segment: int
    seed: int
    time_limit: float
    simplify: bool
    records: list[TrialRecord]
    unavailable: dict[str, str]
    planner_settings: dict[str, str]  # each planner's describe(): its options, for the records
    tasks: list[Task]
    trajectories: dict[tuple[str, int], TimedPath]
    wall_time: float = 0.0
    timing: str = "toppra"
    interrupted: bool = False  # Ctrl-C stopped the run; ``records`` holds the finished trials
    models: str = ""  # the cell folder the run planned in
    cell_fingerprint: str = ""  # that cell's fingerprint (planning.cell.fingerprint): the records are evidence for it


@dataclass(frozen=True)
class WorkerLost:
    """The outcome of a trial whose worker died each time it ran it (what the backends yield
    instead of a record; the harness records it as ``worker_lost``)."""

    message: str


def replay_items(comparison: Comparison) -> list[tuple[str, Task, TimedPath]]:
    """``(planner, task, trajectory)`` for the trial most planners solved, one per planner that
    solved it (the earliest such trial on a tie): what a replay shows side by side."""
    # A resumed run's earlier trials keep their records, not their trajectories: only this run's can be shown.
    ok = [r for r in comparison.records if r.success and (r.planner, r.trial) in comparison.trajectories]
    if not ok:
        return []
    counts: dict[int, int] = {}
    for r in ok:
        counts[r.trial] = counts.get(r.trial, 0) + 1
    trial = min(counts, key=lambda k: (-counts[k], k))
    task = comparison.tasks[trial]
    return [(r.planner, task, comparison.trajectories[(r.planner, trial)]) for r in ok if r.trial == trial]
