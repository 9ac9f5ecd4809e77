"""The comparison harness: every planner on the same tasks, timed and measured the same way.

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

import csv
import json
import math
import os
import platform
import sqlite3
import time
import traceback
import zlib
from dataclasses import asdict, dataclass, field, fields
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

import numpy as np

from planning.cell import TextileCell
from planning.failures import FailureKind
from planning.files import to_strict_json, write_atomic
from planning.ik import solve_ik
from planning.jerk_timing import smooth_with_ruckig
from planning.paths import check_trajectory, jerk_ratio, joint_path_length, motion_metrics, path_collision_free
from planning.planners.base import Planner, PlannerUnavailable, PlanResult
from planning.planners.registry import load_planner, planner_entry, registry_snapshot, restore_registry
from planning.shortcut import polyline_free, shortcut_path
from planning.tasks import Segment, Task, load_test_set
from planning.timing import TimingError, Trajectory, densify, time_parameterize

#: Straight segments of linear paths are densified to this step (rad) before the spline fit.
DENSIFY_STEP = 0.1
#: Finer densifications tried, in order, when a valid path's timed trajectory collides or
#: breaks a limit: the spline then hugs the piecewise-linear path ever closer.
REFINE_STEPS = (0.03, 0.01)
#: Most knots a path may hand to timing (after densifying): bounds the memory and time of one
#: trial whatever a planner returns (a 1000-step rollout has 1001).
MAX_TIMED_KNOTS = 20_000
#: Seeds must fit SQLite's signed 64-bit INTEGER (the benchmark database stores them).
MAX_SEED = 2**63 - 1
#: How ``PlanResult.path_kind`` may read.
PATH_KINDS = ("linear", "spline")


class PlannerOutputError(ValueError):
    """A planner returned something the harness cannot time: the message says what."""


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
    total_time: float = float("nan")  # IK + planning + shortcutting + timing: to a timed trajectory
    ik_calls: int = 0
    collision_checks: int = 0
    timing_refinements: int = 0  # re-fits of the timed path after a dense-check failure
    refinement_time: float = 0.0  # s spent on those re-fits (part of timing_time)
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
    extra: dict = field(default_factory=dict)  # the planner's own notes (PlanResult.extra), e.g. {"fallback": true}

    @classmethod
    def from_dict(cls, d: dict) -> "TrialRecord":
        """A record from its JSON form (``null`` read back as NaN in the float fields)."""
        known = {f.name: f for f in fields(cls)}
        values = {}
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
    settings: dict[str, str]
    tasks: list[Task]
    trajectories: dict[tuple[str, int], Trajectory]
    wall_time: float = 0.0
    timing: str = "toppra"
    interrupted: bool = False  # Ctrl-C stopped the run; ``records`` holds the finished trials


def trial_seed(seed: int, trial: int) -> int:
    """The planner seed of trial ``trial`` in a run seeded with ``seed``."""
    return int(np.random.SeedSequence([int(seed), int(trial)]).generate_state(1)[0])


def check_seed(seed: int) -> int:
    """``seed`` as an int in [0, 2^63 - 1]. Raises ValueError otherwise."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) <= MAX_SEED:
        raise ValueError(f"seed must be an integer from 0 to {MAX_SEED} (it is stored in SQLite), got {seed!r}.")
    return int(seed)


def select_tasks(segment: int | Segment, trials: int, seed: int, *, directory: Path | None = None) -> list[Task]:
    """``trials`` distinct tasks of the frozen test set (in ``directory``, default the shipped
    ``models/test_sets``), chosen by ``seed``."""
    tasks = load_test_set(segment, directory=directory)
    if not 1 <= trials <= len(tasks):
        raise ValueError(f"trials must be between 1 and {len(tasks)} (the test set's size), got {trials}.")
    idx = np.random.default_rng(seed).choice(len(tasks), size=trials, replace=False)
    return [tasks[i] for i in idx]


def _joint_array(cell: TextileCell, value, name: str) -> np.ndarray:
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
        raise PlannerOutputError(f"{name} waypoint {i}: joint {j} = {arr[i, j]:.4f} rad is outside its limits "
                                 f"[{cell.lower_limits[j]:.4f}, {cell.upper_limits[j]:.4f}].")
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
    if n < 0:
        raise PlannerOutputError(f"{name} must not be negative, got {n}.")
    return n


def validate_plan(cell: TextileCell, task: Task, res: object) -> tuple[np.ndarray, np.ndarray] | None:
    """Check a planner's answer before anything is done with it.

    Returns ``(path, raw_path)`` as arrays (rad) when a path was found, None when not.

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
    if res.path_kind not in PATH_KINDS:
        raise PlannerOutputError(f"path_kind must be one of {', '.join(PATH_KINDS)}, got {res.path_kind!r}.")
    path = _joint_array(cell, res.path, "path")
    raw = path if res.raw_path is None else _joint_array(cell, res.raw_path, "raw_path")
    if np.linalg.norm(path[0] - task.start_q) > 1e-6:
        raise PlannerOutputError("path does not start at the task's start configuration.")
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    knots = 1 + (int(np.maximum(1, np.ceil(steps / DENSIFY_STEP)).sum()) if res.path_kind == "linear" else len(steps))
    if knots > MAX_TIMED_KNOTS:
        raise PlannerOutputError(f"path would need {knots} knots to time (at most {MAX_TIMED_KNOTS}); "
                                 f"return fewer waypoints.")
    return path, raw


def _where(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    return f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""


def goal_ik_time(cell: TextileCell, task: Task) -> float:
    """Seconds the cell's IK (:func:`planning.ik.solve_ik`, the closed form for a UR5) takes to
    solve ``task``'s goal pose on this machine now, in the task's bobbin state; 0 when the goal
    is a joint configuration (``goal_ik_calls`` 0: segment 3's home A). The test set stores the
    goal configuration that IK found when the set was made; this re-solve (seeded by the task,
    its answer unused) puts an IK's cost into the totals of the planners that plan to it."""
    if task.goal_ik_calls <= 0:
        return 0.0
    cell.set_bobbin(task.bobbin)
    t0 = time.perf_counter()
    solve_ik(cell, task.goal_pose, rng=zlib.crc32(task.task_id.encode()))
    return time.perf_counter() - t0


#: The timings ``run_trial`` can apply: TOPP-RA (time-optimal), or TOPP-RA then Ruckig's
#: jerk-limited smoothing of it (:mod:`planning.jerk_timing`).
TIMINGS = ("toppra", "ruckig")


def run_trial(cell: TextileCell, planner: Planner, task: Task, trial: int, seed: int, time_limit: float, simplify: bool,
              *, ik_time: float = 0.0, timing: str = "toppra") -> tuple[TrialRecord, Trajectory | None]:
    """One task through the pipeline every planner shares, stage by stage:

    1. plan, and validate the answer (:func:`validate_plan`);
    2. check the raw path as the planner meant it (:func:`planning.paths.path_collision_free`);
    3. with ``simplify``, shortcut it (:func:`planning.shortcut.shortcut_path`; a spline's
       knots too, kept as a polyline only if that polyline is collision-free);
    4. time it (TOPP-RA) and re-check the trajectory densely; if a valid linear path's
       trajectory collides or breaks a limit, fit it closer (:data:`REFINE_STEPS`) and time
       again; with ``timing="ruckig"``, smooth the trajectory with jerk limits
       (:func:`planning.jerk_timing.smooth_with_ruckig`) and re-check that one densely too,
       jerk included;
    5. measure.

    ``ik_time`` (s, :func:`goal_ik_time`) is charged to a planner that plans to the task's goal
    configuration (:attr:`Planner.uses_task_goal`); ``total_time`` adds it to the planning,
    shortcutting and timing times.

    Never raises for a planner's failure: it is recorded with its :class:`FailureKind`.
    Ctrl-C (KeyboardInterrupt) passes.
    """
    rec = TrialRecord(planner.name, int(task.segment), trial, task.task_id, seed, success=False, timing=timing)
    if getattr(planner, "uses_task_goal", True):
        rec.ik_time = float(ik_time)

    def fail(kind: FailureKind, message: str, traj: Trajectory | None = None):
        rec.failure_kind, rec.failure = kind.value, message
        _total(rec)
        return rec, traj

    try:
        res = planner.plan(task, seed=seed, time_limit=time_limit, simplify=simplify)
    except (Exception, SystemExit) as exc:  # a planner's bug must not stop the comparison
        return fail(FailureKind.PLANNER_ERROR, f"planner raised {type(exc).__name__}: {exc}{_where(exc)}")
    try:
        checked = validate_plan(cell, task, res)
    except PlannerOutputError as exc:
        return fail(FailureKind.INVALID_OUTPUT, f"invalid planner output: {exc}")
    rec.planning_time, rec.simplify_time = float(res.planning_time), float(res.simplify_time)
    rec.ik_calls, rec.collision_checks = int(res.ik_calls), int(res.collision_checks)
    rec.stopped_by = str(res.stopped_by or "")
    rec.progress = [[float(t), float(c)] for t, c in (res.progress or [])]
    rec.extra = {str(k): v for k, v in (res.extra or {}).items() if isinstance(v, (bool, int, float, str))}
    if checked is None:
        try:
            kind = FailureKind(res.failure_kind) if res.failure_kind else FailureKind.NO_PATH
        except ValueError:
            kind = FailureKind.NO_PATH
        return fail(kind, res.message or "no path found")
    path, raw = checked
    rec.found_path = True
    rec.raw_waypoints = len(raw)
    rec.raw_joint_length = joint_path_length(raw)
    ok, where = path_collision_free(cell, path, res.path_kind, task)
    if not ok:
        rec.waypoints, rec.path = len(path), path.tolist()
        return fail(FailureKind.RAW_PATH_INVALID, f"the planner's path collides: {where}")
    kind = res.path_kind
    if simplify:
        t0 = time.perf_counter()
        short = shortcut_path(cell, path)
        if kind == "spline" and not polyline_free(cell, short.path):
            short = None  # the knots' polyline is not free: the spline stays as it is
        if short is not None:
            path, kind = short.path, "linear"
        rec.simplify_time += time.perf_counter() - t0
    rec.waypoints = len(path)
    rec.path = path.tolist()
    steps = (DENSIFY_STEP, *REFINE_STEPS) if kind == "linear" else (None,)
    traj, check, t0 = None, None, time.perf_counter()
    for attempt, step in enumerate(steps):
        if attempt == 1:
            t_first = time.perf_counter()
        knots = densify(path, step) if step is not None else path
        try:
            traj = time_parameterize(knots, cell.velocity_limits, cell.acceleration_limits)
        except TimingError as exc:
            rec.timing_time = time.perf_counter() - t0
            return fail(FailureKind.TIMING_FAILED, f"timing: {exc}")
        check = check_trajectory(cell, traj, task)
        rec.timing_refinements = attempt
        if not (check.collides or check.exceeds_limits):
            break
    if rec.timing_refinements:
        rec.refinement_time = time.perf_counter() - t_first
    rec.duration = rec.toppra_duration = traj.duration
    if timing == "ruckig" and not (check.collides or check.exceeds_limits):
        try:
            traj = smooth_with_ruckig(traj, cell.velocity_limits, cell.acceleration_limits, cell.jerk_limits)
        except TimingError as exc:
            rec.timing_time = time.perf_counter() - t0
            return fail(FailureKind.TIMING_FAILED, f"jerk-limited timing: {exc}")
        check = check_trajectory(cell, traj, task, jerk_limits=cell.jerk_limits)
        rec.duration = traj.duration
    rec.timing_time = time.perf_counter() - t0
    if check.collides:
        return fail(FailureKind.TIMING_COLLISION, f"trajectory {check.reason}", traj)
    if check.exceeds_limits:
        return fail(FailureKind.TIMING_FAILED, f"trajectory {check.reason}", traj)
    if check.misses_goal:
        return fail(FailureKind.GOAL_MISS, f"trajectory {check.reason}", traj)
    m = motion_metrics(cell, traj, check)
    rec.joint_path_length, rec.tcp_path_length = m.joint_path_length, m.tcp_path_length
    rec.min_clearance, rec.rms_jerk = m.min_clearance, m.rms_jerk
    rec.peak_jerk_ratio = jerk_ratio(traj, cell.jerk_limits)
    rec.success = True
    _total(rec)
    return rec, traj


def _total(rec: TrialRecord) -> None:
    parts = [rec.ik_time, rec.planning_time, rec.simplify_time, 0.0 if np.isnan(rec.timing_time) else rec.timing_time]
    rec.total_time = float(sum(parts)) if np.isfinite(rec.planning_time) else float("nan")


def load_planners(cell: TextileCell, names: list[str], segment: int) -> tuple[list[Planner], dict[str, str]]:
    """Load and prepare the named planners. One that cannot (its module does not import, its
    constructor or ``prepare`` raises, it is no :class:`Planner`) is returned in the second
    value with the reason, and the others still load."""
    planners: list[Planner] = []
    unavailable: dict[str, str] = {}
    for name in names:
        try:
            planner = load_planner(name, cell)
            if not callable(getattr(planner, "plan", None)):
                raise TypeError(f"{type(planner).__name__} has no plan() method; subclass planning.planners.Planner")
            planner.prepare(int(segment))
            planners.append(planner)
        except PlannerUnavailable as exc:
            unavailable[name] = str(exc)
        except (Exception, SystemExit) as exc:  # a plug-in's failure is that planner's only
            unavailable[name] = f"could not be loaded: {type(exc).__name__}: {exc}{_where(exc)}"
    return planners, unavailable


def run_comparison(
    cell: TextileCell,
    planner_names: list[str],
    *,
    segment: int | Segment,
    trials: int,
    seed: int,
    time_limit: float,
    simplify: bool,
    progress: bool = True,
    on_record: Callable[[TrialRecord], None] | None = None,
    workers: int = 1,
    timing: str = "toppra",
) -> Comparison:
    """Run every named planner on the same ``trials`` tasks of ``segment``.

    ``on_record`` is called with each record as its trial finishes (e.g.
    :meth:`ResultWriter.append`). Ctrl-C between or during trials ends the run early with the
    finished trials kept and :attr:`Comparison.interrupted` set.

    ``timing`` is ``"toppra"`` or ``"ruckig"`` (:data:`TIMINGS`, see :func:`run_trial`).

    ``workers`` > 1 runs the trials in that many worker processes, each with a
    :class:`TextileCell` of its own from the same model folder and the same registry; every
    trial's seed comes from ``(seed, trial)`` alone, so the records are those of a serial run
    (apart from the timing columns, and PRM, which is not seed-deterministic), in the same order.

    Raises:
        KeyError: a planner name is not registered (the message lists the valid ones).
        ValueError: a bad time limit, seed or trial count.
    """
    seg = Segment.parse(segment)
    for name in planner_names:
        planner_entry(name)  # fail fast on unknown names, before any work
    if not (np.isfinite(time_limit) and time_limit > 0):
        raise ValueError(f"time limit must be a positive number of seconds, got {time_limit!r}.")
    check_seed(seed)
    if timing not in TIMINGS:
        raise ValueError(f"unknown timing {timing!r}; use one of {', '.join(TIMINGS)}.")
    tasks = select_tasks(seg, trials, seed, directory=cell.config.test_set_dir)
    pool = None
    if workers > 1 and trials > 0 and planner_names:
        import multiprocessing as mp

        # Started first: the workers load their cells and planners while this process loads its own.
        pool = mp.get_context("spawn").Pool(
            min(int(workers), len(planner_names) * len(tasks)), initializer=_worker_init,
            initargs=(str(cell.config.model_dir), dict(registry_snapshot()), list(planner_names), int(seg),
                      trials, int(seed), float(time_limit), bool(simplify), timing))
    try:
        planners, unavailable = load_planners(cell, planner_names, int(seg))
    except BaseException:  # Ctrl-C while loading: the workers go too
        if pool is not None:
            pool.terminate()
        raise
    result = Comparison(int(seg), int(seed), float(time_limit), bool(simplify), [], unavailable,
                        {p.name: p.describe() for p in planners}, tasks, {}, timing=timing)
    t_start = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(planners) * len(tasks), desc=f"segment {int(seg)}", unit="trial", leave=False)
    jobs = [(p.name, k) for p in planners for k in range(len(tasks))]
    try:
        if pool is not None and jobs:
            # Task by task, so the slow planners' trials spread over the workers; the records are
            # put back in the serial order at the end.
            by_task = [(name, k) for k in range(len(tasks)) for name in [p.name for p in planners]]
            outcomes = ((job, out) for job, out in zip(by_task, pool.imap(_worker_trial, by_task)))
        else:
            by_name = {p.name: p for p in planners}
            ik_times: dict[int, float] = {}

            def serial(name: str, k: int):
                if k not in ik_times:
                    ik_times[k] = goal_ik_time(cell, tasks[k])
                return run_trial(cell, by_name[name], tasks[k], k, trial_seed(seed, k), time_limit, simplify,
                                 ik_time=ik_times[k], timing=timing)

            outcomes = (((name, k), serial(name, k)) for name, k in jobs)
        for (name, k), (rec, traj) in outcomes:
            result.records.append(rec)
            if traj is not None:
                result.trajectories[(name, k)] = traj
            if on_record is not None:
                on_record(rec)
            if bar is not None:
                bar.set_postfix_str(name)
                bar.update(1)
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()
        if bar is not None:
            bar.close()
        result.wall_time = time.perf_counter() - t_start
        order = {p.name: i for i, p in enumerate(planners)}
        result.records.sort(key=lambda r: (order.get(r.planner, len(order)), r.trial))
        cell.remove_bobbin()
    return result


_WORKER: dict = {}


def _worker_init(model_dir: str, entries: dict, names: list[str], segment: int, trials: int, seed: int,
                 time_limit: float, simplify: bool, timing: str) -> None:
    """A worker process: its own cell, the parent's registry, the same tasks; Ctrl-C is the
    parent's to handle."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    restore_registry(entries)
    cell = TextileCell(model_dir)
    planners, _ = load_planners(cell, names, segment)
    _WORKER.update(cell=cell, planners={p.name: p for p in planners}, tasks=select_tasks(segment, trials, seed, directory=cell.config.test_set_dir),
                   seed=seed, time_limit=time_limit, simplify=simplify, ik_times={}, timing=timing)


def _worker_trial(job: tuple[str, int]) -> tuple[TrialRecord, Trajectory | None]:
    name, k = job
    w = _WORKER
    planner = w["planners"].get(name)
    if planner is None:  # it loaded in the parent but not here
        rec = TrialRecord(name, int(w["tasks"][k].segment), k, w["tasks"][k].task_id, trial_seed(w["seed"], k), success=False,
                          failure_kind=FailureKind.PLANNER_ERROR.value, failure="the planner could not be loaded in a worker process")
        return rec, None
    if k not in w["ik_times"]:
        w["ik_times"][k] = goal_ik_time(w["cell"], w["tasks"][k])
    return run_trial(w["cell"], planner, w["tasks"][k], k, trial_seed(w["seed"], k), w["time_limit"], w["simplify"],
                     ik_time=w["ik_times"][k], timing=w["timing"])


# ---------------------------------------------------------------------- summary


@dataclass
class PlannerSummary:
    """One row of the comparison table. Medians are over successful trials, planning-time
    statistics over all trials."""

    planner: str
    trials: int
    successes: int
    plan_time_median: float
    plan_time_p95: float
    joint_path_length: float
    tcp_path_length: float
    duration: float
    min_clearance: float
    rms_jerk: float
    ik_calls: float
    collision_checks: float
    failures: dict[str, int]  # FailureKind value -> count
    total_time_median: float = float("nan")  # IK + planning + shortcut + timing, median of successes (s)
    fallbacks: int = 0  # trials in which a hybrid planner's classical fallback ran
    failure_examples: dict[str, str] = field(default_factory=dict)  # FailureKind value -> first message

    @property
    def success_rate(self) -> float:
        return self.successes / self.trials if self.trials else 0.0

    @property
    def success_interval(self) -> tuple[float, float]:
        """95 % Wilson score interval of the success rate."""
        return wilson_interval(self.successes, self.trials)


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (default 95 %) of a success rate ``successes / trials``: unlike the
    normal approximation it stays inside [0, 1] and is sensible at 0 % and 100 %."""
    if trials <= 0:
        return 0.0, 1.0
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * np.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


#: The planner the paired tests compare every other planner with.
REFERENCE_PLANNER = "rrtconnect"


@dataclass
class CommonMedians:
    """Medians of one planner over the tasks that every planner of the run solved, and the
    p-values of Wilcoxon signed-rank tests of its planning time and duration against
    :data:`REFERENCE_PLANNER` on those tasks (NaN for the reference itself, or when the test
    cannot be made: fewer than 2 tasks, or all differences zero)."""

    planner: str
    tasks: int
    plan_time: float
    duration: float
    joint_path_length: float
    tcp_path_length: float
    plan_time_p: float = float("nan")
    duration_p: float = float("nan")


def _wilcoxon_p(x: list[float], y: list[float]) -> float:
    from scipy.stats import wilcoxon

    d = np.asarray(x) - np.asarray(y)
    if len(d) < 2 or not np.any(np.abs(d) > 1e-12):
        return float("nan")
    return float(wilcoxon(x, y).pvalue)


def common_task_medians(comparison: Comparison) -> list[CommonMedians]:
    """Per planner, medians over the trials every planner that ran solved: the like-for-like
    comparison (per-planner medians each cover a different, easier or harder, set of tasks)."""
    names = list(dict.fromkeys(r.planner for r in comparison.records))
    solved = {n: {r.trial for r in comparison.records if r.planner == n and r.success} for n in names}
    common = set.intersection(*solved.values()) if solved else set()
    by = {n: sorted((r for r in comparison.records if r.planner == n and r.trial in common), key=lambda r: r.trial) for n in names}
    ref = by.get(REFERENCE_PLANNER)
    out = []
    for n, recs in by.items():
        row = CommonMedians(n, len(common), _median([r.planning_time for r in recs]), _median([r.duration for r in recs]),
                            _median([r.joint_path_length for r in recs]), _median([r.tcp_path_length for r in recs]))
        if ref is not None and n != REFERENCE_PLANNER:
            row.plan_time_p = _wilcoxon_p([r.planning_time for r in recs], [r.planning_time for r in ref])
            row.duration_p = _wilcoxon_p([r.duration for r in recs], [r.duration for r in ref])
        out.append(row)
    return out


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def summarize(comparison: Comparison) -> list[PlannerSummary]:
    """One :class:`PlannerSummary` per planner that ran, in run order."""
    rows = []
    names = list(dict.fromkeys(r.planner for r in comparison.records))
    for name in names:
        recs = [r for r in comparison.records if r.planner == name]
        ok = [r for r in recs if r.success]
        times = [r.planning_time for r in recs if np.isfinite(r.planning_time)]
        failures: dict[str, int] = {}
        examples: dict[str, str] = {}
        for r in recs:
            if not r.success:
                failures[r.failure_kind] = failures.get(r.failure_kind, 0) + 1
                examples.setdefault(r.failure_kind, r.failure)
        rows.append(PlannerSummary(
            planner=name, trials=len(recs), successes=len(ok),
            plan_time_median=_median(times), plan_time_p95=float(np.percentile(times, 95)) if times else float("nan"),
            joint_path_length=_median([r.joint_path_length for r in ok]),
            tcp_path_length=_median([r.tcp_path_length for r in ok]),
            duration=_median([r.duration for r in ok]),
            min_clearance=_median([r.min_clearance for r in ok]),
            rms_jerk=_median([r.rms_jerk for r in ok]),
            ik_calls=_median([float(r.ik_calls) for r in recs]),
            collision_checks=_median([float(r.collision_checks) for r in recs]),
            failures=failures,
            total_time_median=_median([r.total_time for r in ok]),
            fallbacks=sum(1 for r in recs if r.extra.get("fallback") is True),
            failure_examples=examples,
        ))
    return rows


TABLE_COLUMNS = [
    ("planner", "planner"),
    ("success", "success rate (successes/trials) [95 % Wilson interval, %]"),
    ("plan ms med", "planning time, median over all trials (ms)"),
    ("plan ms p95", "planning time, 95th percentile (ms)"),
    ("total ms", "time to a timed trajectory: goal IK + planning + shortcutting + timing, median of successes (ms)"),
    ("joint rad", "joint-space path length, median of successes (rad)"),
    ("TCP m", "TCP path length, median (m)"),
    ("dur s", "trajectory duration under TOPP-RA, median (s)"),
    ("clear mm", "minimum clearance along the trajectory, median (mm)"),
    ("jerk", "RMS jerk, median (rad/s^3); lower is smoother"),
    ("IK", "IK solver calls, median"),
    ("checks", "collision checks while planning, median"),
]


def format_table(rows: list[PlannerSummary], unavailable: dict[str, str] | None = None) -> str:
    """The comparison table as fixed-width text, with unavailable planners listed below it."""
    def f(x: float, scale: float = 1.0, digits: int = 2) -> str:
        return "-" if not np.isfinite(x) else f"{x * scale:.{digits}f}"

    header = [c[0] for c in TABLE_COLUMNS]
    body = [[
        r.planner, f"{100 * r.success_rate:.0f}% ({r.successes}/{r.trials}) [{100 * r.success_interval[0]:.0f}-{100 * r.success_interval[1]:.0f}]",
        f(r.plan_time_median, 1e3, 1), f(r.plan_time_p95, 1e3, 1), f(r.total_time_median, 1e3, 1), f(r.joint_path_length), f(r.tcp_path_length),
        f(r.duration), f(r.min_clearance, 1e3, 0), f(r.rms_jerk, 1.0, 1), f(r.ik_calls, 1.0, 0), f(r.collision_checks, 1.0, 0),
    ] for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) if i == 0 else h.rjust(w) for i, (h, w) in enumerate(zip(header, widths)))]
    lines.append("  ".join("-" * w for w in widths))
    for b in body:
        lines.append("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(b, widths))))
    for r in rows:
        if r.fallbacks:
            lines.append(f"  {r.planner}: its fallback ran in {r.fallbacks} of {r.trials} trials")
        for kind, n in sorted(r.failures.items(), key=lambda kv: -kv[1]):
            example = r.failure_examples.get(kind, "")
            lines.append(f"  {r.planner}: {n} failed: {kind}" + (f" (e.g. {example[:90]})" if example else ""))
    for name, reason in (unavailable or {}).items():
        lines.append(f"  {name}: not run: {reason}")
    return "\n".join(lines)


def format_common_medians(rows: list[CommonMedians]) -> str:
    """One line per planner: medians over the tasks every planner solved."""
    if not rows or rows[0].tasks == 0:
        return "no task was solved by every planner"
    lines = [f"medians over the {rows[0].tasks} tasks every planner solved: plan ms, dur s, joint rad, TCP m; "
             f"Wilcoxon p against {REFERENCE_PLANNER} (plan time, duration)"]
    w = max(len(r.planner) for r in rows)

    def p(x: float) -> str:
        return "-" if not np.isfinite(x) else f"{x:.3g}"

    for r in rows:
        lines.append(f"  {r.planner.ljust(w)}  {1e3 * r.plan_time:8.1f}  {r.duration:6.2f}  {r.joint_path_length:6.2f}  "
                     f"{r.tcp_path_length:5.2f}   p {p(r.plan_time_p):>7s}  {p(r.duration_p):>7s}")
    return "\n".join(lines)


# ---------------------------------------------------------------------- files


#: Record fields that hold lists: in the JSON, not in the CSV.
_LIST_FIELDS = ("path", "progress", "extra")
_CSV_FIELDS = [f for f in TrialRecord.__dataclass_fields__ if f not in _LIST_FIELDS]


def _csv_row(r: TrialRecord) -> dict:
    d = asdict(r)
    for name in _LIST_FIELDS:
        d.pop(name)
    return d


def write_csv(comparison: Comparison, path: Path) -> None:
    """Per-trial records as CSV, atomically (paths and progress are left out; they are in the JSON)."""
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=_CSV_FIELDS)
    w.writeheader()
    w.writerows(_csv_row(r) for r in comparison.records)
    write_atomic(path, buf.getvalue())


def _meta(comparison: Comparison) -> dict:
    return {
        "segment": comparison.segment, "seed": comparison.seed, "time_limit_s": comparison.time_limit,
        "simplify": comparison.simplify, "timing": comparison.timing, "trials": len(comparison.tasks), "wall_time_s": comparison.wall_time,
        "interrupted": comparison.interrupted, "finished_trials": len(comparison.records),
        "planner_settings": comparison.settings, "unavailable": comparison.unavailable,
        "task_ids": [t.task_id for t in comparison.tasks],
    }


def write_json(comparison: Comparison, path: Path) -> None:
    """Everything, as strict JSON (NaN written as null), atomically: run settings, per-trial
    records with their joint paths (rad)."""
    write_atomic(path, to_strict_json({"meta": _meta(comparison), "records": [asdict(r) for r in comparison.records]}, indent=1))


def load_records(path: Path) -> tuple[dict, list[TrialRecord]]:
    """Read a ``trials.json`` written by :func:`write_json` back into records."""
    data = json.loads(Path(path).read_text())
    return data["meta"], [TrialRecord.from_dict(r) for r in data["records"]]


#: Columns of OMPL's benchmark ``runs`` table (names as ompl_benchmark_statistics.py writes them).
_RUN_COLUMNS = [
    ("time", "REAL", lambda r: r.planning_time),
    ("solved", "BOOLEAN", lambda r: int(r.found_path)),
    ("correct_solution", "BOOLEAN", lambda r: int(r.success)),
    ("approximate_solution", "BOOLEAN", lambda r: 0),
    ("solution_length", "REAL", lambda r: r.raw_joint_length),
    ("simplification_time", "REAL", lambda r: r.simplify_time),
    ("simplified_solution_length", "REAL", lambda r: r.joint_path_length),
    ("solution_clearance", "REAL", lambda r: r.min_clearance),
    ("solution_smoothness", "REAL", lambda r: r.rms_jerk),
    ("peak_jerk_ratio", "REAL", lambda r: r.peak_jerk_ratio),
    ("trajectory_duration", "REAL", lambda r: r.duration),
    ("toppra_duration", "REAL", lambda r: r.toppra_duration),
    ("timing", "VARCHAR(16)", lambda r: r.timing),
    ("tcp_path_length", "REAL", lambda r: r.tcp_path_length),
    ("timing_time", "REAL", lambda r: r.timing_time),
    ("ik_time", "REAL", lambda r: r.ik_time),
    ("total_time", "REAL", lambda r: r.total_time),
    ("ik_calls", "INTEGER", lambda r: r.ik_calls),
    ("collision_checks", "INTEGER", lambda r: r.collision_checks),
    ("timing_refinements", "INTEGER", lambda r: r.timing_refinements),
    ("stopped_by", "VARCHAR(16)", lambda r: r.stopped_by),
    ("task_id", "VARCHAR(128)", lambda r: r.task_id),
    ("failure_kind", "VARCHAR(32)", lambda r: r.failure_kind),
    ("failure", "TEXT", lambda r: r.failure),
]


def _finite_or_none(x) -> float | None:
    return float(x) if x is not None and np.isfinite(x) else None


def write_sqlite(comparison: Comparison, path: Path) -> None:
    """An SQLite database in the layout of OMPL's benchmark databases (Planner Arena).

    Tables: ``experiments`` (one row for this run), ``plannerConfigs`` (one per planner),
    ``enums`` (the failure kinds), ``runs`` (one row per trial, ``failure_kind`` among them) and
    ``progress`` (the anytime planners' ``best_cost`` over ``time``, s, per run, for Planner
    Arena's progress plots). NaN is stored as NULL, as OMPL does for missing values; OMPL's
    ``ompl_benchmark_statistics -d benchmark.db -v`` adds its views to it. The database is built beside ``path`` and renamed
    into place, so an old database is replaced only by a complete new one.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.unlink(missing_ok=True)
    try:
        _fill_sqlite(comparison, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _fill_sqlite(comparison: Comparison, path: Path) -> None:
    con = sqlite3.connect(path)
    try:
        c = con.cursor()
        c.execute("PRAGMA FOREIGN_KEYS = ON")
        c.execute("CREATE TABLE experiments (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512), totaltime REAL, "
                  "timelimit REAL, memorylimit REAL, runcount INTEGER, version VARCHAR(128), hostname VARCHAR(1024), "
                  "cpuinfo TEXT, date DATETIME, seed INTEGER, setup TEXT)")
        c.execute("CREATE TABLE plannerConfigs (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT)")
        c.execute("CREATE TABLE enums (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value))")
        c.executemany("INSERT INTO enums (name, value, description) VALUES (?, ?, ?)",
                      [("failure_kind", i, k.value) for i, k in enumerate(FailureKind)])
        cols = ", ".join(f"{n} {t}" for n, t, _ in _RUN_COLUMNS)
        c.execute(f"CREATE TABLE runs (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER, {cols}, "
                  "FOREIGN KEY(experimentid) REFERENCES experiments(id) ON DELETE CASCADE, "
                  "FOREIGN KEY(plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE)")
        c.execute("CREATE TABLE progress (runid INTEGER, time REAL, best_cost REAL, PRIMARY KEY (runid, time), "
                  "FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE)")
        c.execute("INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, version, hostname, cpuinfo, date, seed, setup) "
                  "VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                  (f"textile-cell segment {comparison.segment}", comparison.wall_time, comparison.time_limit, 0.0,
                   len(comparison.tasks), "textile-cell-planning 0.1.0", platform.node(), platform.processor(),
                   datetime.now(timezone.utc).isoformat(timespec="seconds"), comparison.seed, json.dumps(_meta(comparison))))
        exp_id = c.lastrowid
        planner_ids = {}
        for name in dict.fromkeys(r.planner for r in comparison.records):
            c.execute("INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)", (f"geometric_{name}", comparison.settings.get(name, "")))
            planner_ids[name] = c.lastrowid
        marks = ",".join("?" * (len(_RUN_COLUMNS) + 2))
        names = ",".join(n for n, _, _ in _RUN_COLUMNS)
        for r in comparison.records:
            values = []
            for _, _, get in _RUN_COLUMNS:
                v = get(r)
                values.append(None if isinstance(v, float) and not np.isfinite(v) else v)
            c.execute(f"INSERT INTO runs (experimentid, plannerid, {names}) VALUES ({marks})", [exp_id, planner_ids[r.planner], *values])
            run_id = c.lastrowid
            c.executemany("INSERT OR IGNORE INTO progress (runid, time, best_cost) VALUES (?, ?, ?)",
                          [(run_id, float(t), _finite_or_none(cost)) for t, cost in r.progress])
        con.commit()
    finally:
        con.close()


RESULT_FILES = {"csv": "trials.csv", "json": "trials.json", "sqlite": "benchmark.db"}


def existing_results(out_dir: Path) -> list[Path]:
    """The result files of a comparison already in ``out_dir``."""
    return [Path(out_dir) / name for name in RESULT_FILES.values() if (Path(out_dir) / name).exists()]


def write_results(comparison: Comparison, out_dir: Path) -> dict[str, Path]:
    """Write ``trials.csv``, ``trials.json`` and ``benchmark.db`` under ``out_dir``, each atomically."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {k: out_dir / name for k, name in RESULT_FILES.items()}
    write_csv(comparison, paths["csv"])
    write_json(comparison, paths["json"])
    write_sqlite(comparison, paths["sqlite"])
    return paths


class ResultWriter:
    """Keeps a comparison's records on disk while it runs: each finished trial is appended to
    ``trials.csv`` at once (flushed), so even a killed process leaves the finished trials;
    :meth:`finish` then replaces all three files atomically with the complete set."""

    def __init__(self, out_dir: Path) -> None:
        self.out_dir = Path(out_dir)
        self._fh = None
        self._writer = None

    def append(self, record: TrialRecord) -> None:
        if self._fh is None:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            self._fh = (self.out_dir / RESULT_FILES["csv"]).open("w", newline="")
            self._writer = csv.DictWriter(self._fh, fieldnames=_CSV_FIELDS)
            self._writer.writeheader()
        self._writer.writerow(_csv_row(record))
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def finish(self, comparison: Comparison) -> dict[str, Path]:
        """Close the stream and write the three files of ``comparison`` atomically."""
        self.close()
        return write_results(comparison, self.out_dir)
