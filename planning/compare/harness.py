"""The comparison harness: every planner on the same tasks, through the same stages, timed and
measured the same way.

Tasks come from the segment's frozen test set (chosen by ``seed``); each trial's planner seed
is derived from ``(seed, trial)``, so one seed fixes every random choice. Nothing a planner does
stops the run: a planner that cannot be loaded or prepared is listed as not run with the
reason; one that raises on a trial, returns something that is not a :class:`PlanResult`, or
returns a path that is not finite, of the wrong shape, outside the joint limits or not
starting at the task's start is recorded as a failed trial, and the run goes on. Every path is
validated before it is timed. Ctrl-C stops the run between trials and keeps the finished ones
(:attr:`Comparison.interrupted`); :class:`ResultWriter` writes each record as it finishes.
"""

from __future__ import annotations

import math
import time
import traceback
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planning.cell.ik import solve_ik
from planning.cell.model import Cell
from planning.compare.records import TrialRecord
from planning.compare.settings import MAX_SEED, TIMINGS, ComparisonSettings
from planning.failures import FailureKind, StopReason, parse_enum
from planning.pipeline.certificate import Certificate, certify_trajectory
from planning.pipeline.metrics import (
    TrajectoryCheck,
    check_trajectory,
    dense_samples,
    jerk_ratio,
    joint_path_length,
    motion_metrics,
    path_collision_free,
    within_position_limits,
)
from planning.pipeline.shortcut import Shortcut, polyline_free, shortcut_path
from planning.pipeline.timing import TimedPath, TimingError, densify, time_parameterize
from planning.planners.base import PathKind, Planner, PlannerUnavailable, PlanResult
from planning.planners.registry import load_planner, restore_registry
from planning.tasks import Task, load_test_set

#: Straight segments of linear paths are densified to this step (rad) before the spline fit.
DENSIFY_STEP = 0.1
#: Finer densifications tried, in order, when a valid path's timed trajectory collides or
#: breaks a limit: the spline then hugs the piecewise-linear path ever closer.
REFINE_STEPS = (0.03, 0.01)
#: Most knots a path may hand to timing (after densifying): bounds the memory and time of one
#: trial whatever a planner returns (a 1000-step rollout has 1001).
MAX_TIMED_KNOTS = 20_000


class PlannerOutputError(ValueError):
    """A planner returned something the harness cannot time: the message says what."""


def trial_seed(seed: int, trial: int) -> int:
    """The planner seed of trial ``trial`` in a run seeded with ``seed``."""
    return int(np.random.SeedSequence([int(seed), int(trial)]).generate_state(1)[0])


def select_tasks(segment: int, trials: int, seed: int, *, directory: Path | None = None, cell: Cell | None = None) -> list[Task]:
    """``trials`` distinct tasks of the frozen test set (in ``directory``, else ``cell``'s own,
    checked to be made for it; default the shipped ``models/test_sets``), chosen by ``seed``."""
    tasks = load_test_set(segment, directory=directory, cell=cell)
    if not 1 <= trials <= len(tasks):
        raise ValueError(f"trials must be between 1 and {len(tasks)} (the test set's size), got {trials}.")
    idx = np.random.default_rng(seed).choice(len(tasks), size=trials, replace=False)
    return [tasks[i] for i in idx]


def _joint_array(cell: Cell, value, name: str) -> np.ndarray:
    """``value`` as an (n >= 2, joints) array of finite joint angles within the limits (rad)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PlannerOutputError(f"{name} is not an array of joint angles ({exc}).") from None
    joints = cell.num_joints
    if arr.ndim != 2 or arr.shape[1] != joints:
        raise PlannerOutputError(f"{name} must have shape (n, {joints}) (joint angles in rad), got {arr.shape}.")
    if len(arr) < 2:
        raise PlannerOutputError(f"{name} has {len(arr)} waypoint(s); a path needs at least two (start and goal).")
    finite = np.all(np.isfinite(arr), axis=1)
    if not finite.all():
        raise PlannerOutputError(f"{name} waypoint {int(np.flatnonzero(~finite)[0])} is not finite.")
    outside = (arr < cell.lower_limits - 1e-9) | (arr > cell.upper_limits + 1e-9)
    if outside.any():
        i, j = (int(x[0]) for x in np.nonzero(outside))
        raise PlannerOutputError(
            f"{name} waypoint {i}: joint {j} = {arr[i, j]:.4f} rad is outside its limits "
            f"[{cell.lower_limits[j]:.4f}, {cell.upper_limits[j]:.4f}]."
        )
    return arr


def _duration(value, name: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise PlannerOutputError(f"{name} must be a number of seconds, got {value!r}.") from None
    if not (math.isfinite(x) and x >= 0):
        raise PlannerOutputError(f"{name} must be a finite, non-negative number of seconds, got {value!r}.")
    return x


def _count(value, name: str) -> int:
    try:
        n = int(value)
    except (TypeError, ValueError, OverflowError):
        raise PlannerOutputError(f"{name} must be a whole number, got {value!r}.") from None
    if not 0 <= n <= MAX_SEED:
        raise PlannerOutputError(f"{name} must be a whole number from 0 to {MAX_SEED} (it is stored in SQLite), got {n}.")
    return n


def validate_plan(cell: Cell, task: Task, res: object) -> tuple[np.ndarray, np.ndarray, PathKind] | None:
    """Check a planner's answer before anything is done with it.

    Returns ``(path, raw_path, path_kind)``, the paths as arrays (rad), when a path was found,
    None when not.

    Raises:
        PlannerOutputError: ``res`` is not a :class:`PlanResult`; its times are negative or not
            finite; its path (or raw path) is not an (n >= 2, joints) array of finite angles
            within the joint limits, does not start at the task's start, has an unknown
            ``path_kind``, or would need more than :data:`MAX_TIMED_KNOTS` knots to time.
    """
    if not isinstance(res, PlanResult):
        raise PlannerOutputError(f"plan() returned {type(res).__name__}, expected a PlanResult.")
    _duration(res.planning_time, "planning_time")
    _duration(res.simplify_time, "simplify_time")
    _count(res.ik_calls, "ik_calls")
    _count(res.collision_checks, "collision_checks")
    if not res.found:
        return None
    try:
        path_kind = PathKind(res.path_kind)
    except ValueError:
        raise PlannerOutputError(f"path_kind must be one of {', '.join(k.value for k in PathKind)}, got {res.path_kind!r}.") from None
    path = _joint_array(cell, res.path, "path")
    raw = path if res.raw_path is None else _joint_array(cell, res.raw_path, "raw_path")
    if np.linalg.norm(path[0] - task.start_q) > 1e-6:
        raise PlannerOutputError("path does not start at the task's start configuration.")
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    knots = 1 + (int(np.maximum(1, np.ceil(steps / DENSIFY_STEP)).sum()) if path_kind is PathKind.LINEAR else len(steps))
    if knots > MAX_TIMED_KNOTS:
        raise PlannerOutputError(f"path would need {knots} knots to time (at most {MAX_TIMED_KNOTS}); return fewer waypoints.")
    return path, raw, path_kind


def _where(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    return f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""


def goal_ik_time(cell: Cell, task: Task) -> float:
    """Seconds the cell's IK (:func:`planning.cell.ik.solve_ik`, the closed form for a UR5) takes to
    solve ``task``'s goal pose on this machine now, in the task's query; 0 when the goal
    is a joint configuration (``goal_ik_calls`` 0: segment 3's home A). The test set stores the
    goal configuration that IK found when the set was made; this re-solve (seeded by the task,
    its answer unused) puts an IK's cost into the totals of the planners that plan to it."""
    if task.goal_ik_calls <= 0:
        return 0.0
    query = task.query(cell)
    t0 = time.perf_counter()
    solve_ik(cell, task.goal_pose, query, rng=zlib.crc32(task.task_id.encode()))
    return time.perf_counter() - t0


def run_trial(
    cell: Cell, planner: Planner, task: Task, trial: int, settings: ComparisonSettings, *, ik_time: float = 0.0
) -> tuple[TrialRecord, TimedPath | None]:
    """Trial number ``trial`` of a comparison run with ``settings``: ``task`` through the
    pipeline every planner shares, the planner seeded with ``trial_seed(settings.seed, trial)``
    and stopped at ``settings.time_limit`` (s) at the latest, stage by stage:

    0. the start and goal are free (:func:`_ends_stage`: ``invalid_start``/``invalid_goal``);
    1. plan, and validate the answer (:func:`validate_plan`);
    2. check the raw path as the planner meant it (:func:`planning.pipeline.metrics.path_collision_free`);
    3. with ``settings.simplify``, shortcut it (:func:`planning.pipeline.shortcut.shortcut_path`; a spline's
       knots too, kept as a polyline only if that polyline is collision-free);
    4. time it (TOPP-RA) and certify it collision-free
       (:func:`planning.pipeline.certificate.certify_trajectory`); if a valid linear path's trajectory
       is not proven, fit it closer (:data:`REFINE_STEPS`) and time again; with
       ``settings.timing == "ruckig"``, smooth the trajectory with jerk limits
       (:func:`planning.pipeline.jerk_timing.smooth_with_ruckig`) and certify that one; then re-check
       the final trajectory densely (:func:`planning.pipeline.metrics.check_trajectory`: limits, jerk
       with Ruckig, collisions at samples, the goal), the certificate's cross-check;
    5. measure.

    A success is certified: a trajectory the samples pass and the certificate cannot prove is
    ``uncertified``. ``ik_time`` (s, :func:`goal_ik_time`) is charged to a planner that plans
    to the task's goal configuration (:attr:`Planner.uses_task_goal`); ``total_time`` adds it
    to the planning, shortcutting, timing and certificate times (not the dense cross-check's,
    ``dense_check_time``).

    Never raises for a planner's failure: it is recorded with its :class:`FailureKind`.
    Ctrl-C (KeyboardInterrupt) passes.
    """
    seed, timing = trial_seed(settings.seed, trial), settings.timing
    rec = TrialRecord(
        planner.name, int(task.segment), trial, task.task_id, seed, success=False, timing=timing, cell_fingerprint=cell.fingerprint
    )
    if getattr(planner, "uses_task_goal", True):
        rec.ik_time = float(ik_time)
    try:
        _ends_stage(cell, task)
        path, kind = _plan_stage(cell, planner, task, rec, seed=seed, time_limit=settings.time_limit, simplify=settings.simplify)
        _raw_check_stage(cell, task, path, kind, rec)
        if settings.simplify:
            path, kind = _shortcut_stage(cell, task, path, kind, rec)
        rec.waypoints = len(path)
        rec.path = path.tolist()
        traj, check = _timing_stage(cell, task, path, kind, rec, timing)
        _measure_stage(cell, task, traj, check, rec)
    except _TrialFailed as failed:
        rec.failure_kind, rec.failure = failed.kind.value, failed.message
        _total(rec)
        return rec, failed.trajectory
    rec.success = True
    _total(rec)
    return rec, traj


class _TrialFailed(Exception):
    """A stage of :func:`run_trial` failed: the record's failure kind and message, and the
    trajectory when there is one to replay."""

    def __init__(self, kind: FailureKind, message: str, trajectory: TimedPath | None = None) -> None:
        super().__init__(message)
        self.kind, self.message, self.trajectory = kind, message, trajectory


def _reraise_interrupt(exc: BaseException) -> None:
    """Raise KeyboardInterrupt if ``exc`` stands for one: Ctrl-C inside compiled code (a numba
    planner's search) comes back as a SystemError caused by it ("returned a result with an
    exception set"). An interrupted trial is not the planner's failure: it must not be recorded."""
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            raise KeyboardInterrupt from exc
        seen = seen.__cause__ or seen.__context__


def _ends_stage(cell: Cell, task: Task) -> None:
    """Stage 0: the task's start and goal configurations are free in its query (contact, no
    margin); else no planner can solve it, and it fails as ``invalid_start``/``invalid_goal``
    naming the deepest pair, before any planner is asked."""
    query = task.query(cell)
    for q, kind, which in ((task.start_q, FailureKind.INVALID_START, "start"), (task.goal_q, FailureKind.INVALID_GOAL, "goal")):
        if cell.in_collision(q, query):
            pairs = cell.colliding_pairs(q, query)
            depth = cell.clearance(q, query).distance
            named = f"{pairs[0][0]} with {pairs[0][1]}" if pairs else "a pair"
            raise _TrialFailed(kind, f"the task's {which} configuration is in collision: {named} ({1e3 * depth:.1f} mm)")


def _plan_stage(
    cell: Cell, planner: Planner, task: Task, rec: TrialRecord, *, seed: int, time_limit: float, simplify: bool
) -> tuple[np.ndarray, PathKind]:
    """Stage 1: plan and validate the answer; the planner's counts and notes go to ``rec``.
    Returns the path to time (rad) and its kind."""
    try:
        # The planner gets a copy: whatever it does to it, the harness judges on its own task.
        res = planner.plan(task.copy(), seed=seed, time_limit=time_limit, simplify=simplify)
    except (Exception, SystemExit) as exc:  # a planner's bug must not stop the comparison
        _reraise_interrupt(exc)
        raise _TrialFailed(FailureKind.PLANNER_ERROR, f"planner raised {type(exc).__name__}: {exc}{_where(exc)}") from None
    try:
        checked = validate_plan(cell, task, res)
        # Set after construction, a field may hold anything: an unknown value is refused by name.
        failure_kind = parse_enum(FailureKind, res.failure_kind, "failure kind")
        stopped_by = parse_enum(StopReason, res.stopped_by, "stop reason")
    except (PlannerOutputError, ValueError) as exc:
        raise _TrialFailed(FailureKind.INVALID_OUTPUT, f"invalid planner output: {exc}") from None
    rec.planning_time, rec.simplify_time = float(res.planning_time), float(res.simplify_time)
    rec.ik_calls, rec.collision_checks = int(res.ik_calls), int(res.collision_checks)
    rec.stopped_by = stopped_by.value if stopped_by is not None else ""
    rec.progress = [[float(t), float(c)] for t, c in (res.progress or [])]
    notes = {str(k): v for k, v in (res.extra or {}).items() if isinstance(v, (bool, int, float, str))}
    rec.fallback = bool(res.fallback) if res.fallback is not None else None
    rec.extra = notes
    if checked is None:
        raise _TrialFailed(failure_kind or FailureKind.NO_PATH, res.message or "no path found")
    path, raw, kind = checked
    rec.found_path = True
    rec.raw_waypoints = len(raw)
    rec.raw_joint_length = joint_path_length(raw)
    return path, kind


def _raw_check_stage(cell: Cell, task: Task, path: np.ndarray, kind: PathKind, rec: TrialRecord) -> None:
    """Stage 2: the raw path, as the planner meant it, is collision-free in the task's query."""
    ok, where = path_collision_free(cell, path, kind, task)
    if not ok:
        rec.waypoints, rec.path = len(path), path.tolist()
        raise _TrialFailed(FailureKind.RAW_PATH_INVALID, f"the planner's path collides: {where}")


def _shortcut_stage(cell: Cell, task: Task, path: np.ndarray, kind: PathKind, rec: TrialRecord) -> tuple[np.ndarray, PathKind]:
    """Stage 3: the one shortcutter; a spline's knots become a polyline only if it is free."""
    t0 = time.perf_counter()
    query = task.query(cell)
    short: Shortcut | None = shortcut_path(cell, path, query)
    if kind is PathKind.SPLINE and short is not None and not polyline_free(cell, short.path, query):
        short = None  # the knots' polyline is not free: the spline stays as it is
    if short is not None:
        path, kind = short.path, PathKind.LINEAR
    rec.simplify_time += time.perf_counter() - t0
    return path, kind


def _timing_stage(
    cell: Cell, task: Task, path: np.ndarray, kind: PathKind, rec: TrialRecord, timing: str
) -> tuple[TimedPath, TrajectoryCheck]:
    """Stage 4: TOPP-RA and the certificate (:func:`planning.pipeline.certificate.certify_trajectory`),
    refitting a linear path closer while its trajectory is not proven collision-free or leaves
    the joint position limits (at the dense check's sample times); with
    ``timing="ruckig"`` the jerk-limited smoothing, certified again. Then the dense sampled
    check, a cross-check of the certificate that also checks the limits and the goal. Fails on
    the first of: limits (``timing_failed``), a collision the samples or the certificate's
    queries found (``timing_collision``), no proof (``uncertified``), the goal
    (``goal_miss``)."""
    # A spline's knots are timed as they are; so is one straight edge, which a denser fit
    # would not change (it is timed in closed form, planning.pipeline.timing.straight_line_trajectory).
    steps = (DENSIFY_STEP, *REFINE_STEPS) if kind is PathKind.LINEAR and len(path) > 2 else (None,)
    query = task.query(cell)
    rec.timing_time = rec.certificate_time = 0.0
    t_first = time.perf_counter()
    for attempt, step in enumerate(steps):
        if attempt == 1:
            t_first = time.perf_counter()
        knots = densify(path, step) if step is not None else path
        t0 = time.perf_counter()
        try:
            traj: TimedPath = time_parameterize(knots, cell.velocity_limits, cell.acceleration_limits)
        except TimingError as exc:
            rec.timing_time += time.perf_counter() - t0
            raise _TrialFailed(FailureKind.TIMING_FAILED, f"timing: {exc}") from None
        rec.timing_time += time.perf_counter() - t0
        cert = _certify(cell, traj, query, rec)
        rec.timing_refinements = attempt
        if cert.proven and within_position_limits(cell, dense_samples(cell, traj)[1]):
            break
    if rec.timing_refinements:
        rec.refinement_time = time.perf_counter() - t_first
    rec.duration = rec.toppra_duration = traj.duration
    smooth = TIMINGS[timing].smooth
    if smooth is not None and cert.proven:
        t0 = time.perf_counter()
        try:
            traj = smooth(traj, cell)
        except TimingError as exc:
            rec.timing_time += time.perf_counter() - t0
            raise _TrialFailed(FailureKind.TIMING_FAILED, f"jerk-limited timing: {exc}") from None
        rec.timing_time += time.perf_counter() - t0
        cert = _certify(cell, traj, query, rec)
        rec.duration = traj.duration
    t0 = time.perf_counter()
    check = check_trajectory(cell, traj, task, jerk_limits=cell.jerk_limits if smooth is not None else None)
    rec.dense_check_time = time.perf_counter() - t0
    rec.certified, rec.certified_clearance = cert.proven, cert.clearance
    if check.exceeds_limits:
        raise _TrialFailed(FailureKind.TIMING_FAILED, f"trajectory {check.reason}", traj)
    if check.collides:
        if cert.proven and not check.outside_limits:  # the certificate proved what a sample refutes: a bug, never a success
            raise _TrialFailed(
                FailureKind.CERTIFICATE_DISAGREES, f"certified collision-free, but the dense check says it {check.reason}", traj
            )
        raise _TrialFailed(FailureKind.TIMING_COLLISION, f"trajectory {check.reason}", traj)
    if cert.collides:
        raise _TrialFailed(FailureKind.TIMING_COLLISION, f"trajectory collides between the dense check's samples: {cert.reason}", traj)
    if not cert.proven:
        raise _TrialFailed(FailureKind.UNCERTIFIED, f"the sampled check passes but no certificate: {cert.reason}", traj)
    if check.misses_goal:
        raise _TrialFailed(FailureKind.GOAL_MISS, f"trajectory {check.reason}", traj)
    return traj, check


def _certify(cell: Cell, traj: TimedPath, query, rec: TrialRecord) -> Certificate:
    """The certificate of ``traj`` in ``query``; its time and queries added to ``rec``."""
    t0 = time.perf_counter()
    cert = certify_trajectory(cell, traj, query)
    rec.certificate_time += time.perf_counter() - t0
    rec.certificate_queries += cert.queries
    return cert


def _measure_stage(cell: Cell, task: Task, traj: TimedPath, check: TrajectoryCheck, rec: TrialRecord) -> None:
    """Stage 5: the motion metrics of the checked trajectory."""
    m = motion_metrics(cell, traj, check, task)
    rec.joint_path_length, rec.tcp_path_length = m.joint_path_length, m.tcp_path_length
    rec.min_clearance, rec.rms_jerk = m.min_clearance, m.rms_jerk
    rec.peak_jerk_ratio = jerk_ratio(traj, cell.jerk_limits)


def _total(rec: TrialRecord) -> None:
    parts = [
        rec.ik_time,
        rec.planning_time,
        rec.simplify_time,
        *(0.0 if np.isnan(x) else x for x in (rec.timing_time, rec.certificate_time)),
    ]
    rec.total_time = float(sum(parts)) if np.isfinite(rec.planning_time) else float("nan")


def load_planners(
    cell: Cell, names: list[str], segment: int, options: dict[str, dict] | None = None
) -> tuple[list[Planner], dict[str, str]]:
    """Load and prepare the named planners, each with its ``options`` (by name, over its
    registered ones). One that cannot (its module does not import, its constructor, its options
    or ``prepare`` raise, it is no :class:`Planner`) is returned in the second value with the
    reason, and the others still load."""
    planners: list[Planner] = []
    unavailable: dict[str, str] = {}
    for name in names:
        try:
            planner = load_planner(name, cell, **(options or {}).get(name, {}))
            if not callable(getattr(planner, "plan", None)):
                raise TypeError(f"{type(planner).__name__} has no plan() method; subclass planning.planners.Planner")
            planner.prepare(int(segment))
            planners.append(planner)
        except PlannerUnavailable as exc:
            unavailable[name] = str(exc)
        except (Exception, SystemExit) as exc:  # a plug-in's failure is that planner's only
            unavailable[name] = f"could not be loaded: {type(exc).__name__}: {exc}{_where(exc)}"
    return planners, unavailable


def failed_record(name: str, task: Task, k: int, seed: int, fingerprint: str, kind: FailureKind, message: str) -> TrialRecord:
    """The record of trial ``k`` of planner ``name`` that failed before the pipeline ran
    (``seed`` the run's; ``fingerprint`` the cell's)."""
    return TrialRecord(
        name,
        int(task.segment),
        k,
        task.task_id,
        trial_seed(seed, k),
        success=False,
        failure_kind=kind.value,
        failure=message,
        cell_fingerprint=fingerprint,
    )


@dataclass
class TrialContext:
    """What the trials of one comparison share, in this process or in a worker: the cell, its
    loaded planners by name, the tasks, the settings, and each task's goal-IK time (measured
    once per task, :func:`goal_ik_time`)."""

    cell: Cell
    planners: dict[str, Planner]
    tasks: list[Task]
    settings: ComparisonSettings
    ik_times: dict[int, float] = field(default_factory=dict)

    def run(self, name: str, k: int) -> tuple[TrialRecord, TimedPath | None]:
        """Trial ``k`` of planner ``name`` (:func:`run_trial`); a planner that did not load
        here is a ``planner_error`` record."""
        task, s = self.tasks[k], self.settings
        planner = self.planners.get(name)
        if planner is None:  # it loaded in the parent but not in this worker
            message = "the planner could not be loaded in a worker process"
            return failed_record(name, task, k, s.seed, self.cell.fingerprint, FailureKind.PLANNER_ERROR, message), None
        if k not in self.ik_times:
            self.ik_times[k] = goal_ik_time(self.cell, task)
        return run_trial(self.cell, planner, task, k, s, ik_time=self.ik_times[k])


#: The worker process's trial context (set by :func:`_worker_init`; one per process).
_worker_context: TrialContext | None = None


def _worker_init(model_dir: str, entries: dict, names: list[str], segment: int, settings: ComparisonSettings) -> None:
    """A worker process of the pool: its trial context; Ctrl-C is the parent's to handle."""
    import signal

    global _worker_context
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _worker_context = worker_context(model_dir, entries, names, segment, settings)


def worker_context(model_dir: str, entries: dict, names: list[str], segment: int, settings: ComparisonSettings) -> TrialContext:
    """A worker's :class:`TrialContext`: its own cell from ``model_dir``, the parent's planner
    registry ``entries``, the same planners and tasks."""
    restore_registry(entries)
    cell = Cell(model_dir)
    planners, _ = load_planners(cell, names, segment, settings.planner_options)
    tasks = select_tasks(segment, settings.trials, settings.seed, cell=cell)
    return TrialContext(cell, {p.name: p for p in planners}, tasks, settings)


def _worker_trial(job: tuple[str, int]) -> tuple[TrialRecord, TimedPath | None]:
    assert _worker_context is not None, "the pool's initializer sets the worker's context"
    return _worker_context.run(*job)
