"""The comparison harness: every planner on the same tasks, timed and measured the same way.

Tasks come from the segment's frozen test set (chosen by ``seed``); each trial's planner seed
is derived from ``(seed, trial)``, so one seed fixes every random choice. A planner that raises
on a trial is recorded as a failed trial with the error, and the run goes on.
"""

from __future__ import annotations

import csv
import json
import platform
import sqlite3
import time
import traceback
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from planning.cell import TextileCell
from planning.paths import check_trajectory, joint_path_length, motion_metrics
from planning.planners.base import Planner, PlannerUnavailable, PlanResult
from planning.planners.registry import load_planner, planner_entry
from planning.tasks import Segment, Task, load_test_set
from planning.timing import TimingError, Trajectory, densify, time_parameterize

#: Straight segments of linear paths are densified to this step (rad) before the spline fit.
DENSIFY_STEP = 0.1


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
    found_path: bool = False
    planning_time: float = float("nan")
    simplify_time: float = 0.0
    timing_time: float = float("nan")
    ik_calls: int = 0
    collision_checks: int = 0
    waypoints: int = 0
    raw_waypoints: int = 0
    raw_joint_length: float = float("nan")
    joint_path_length: float = float("nan")
    tcp_path_length: float = float("nan")
    duration: float = float("nan")
    min_clearance: float = float("nan")
    rms_jerk: float = float("nan")
    path: list = field(default_factory=list)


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


def trial_seed(seed: int, trial: int) -> int:
    """The planner seed of trial ``trial`` in a run seeded with ``seed``."""
    return int(np.random.SeedSequence([int(seed), int(trial)]).generate_state(1)[0])


def select_tasks(segment: int | Segment, trials: int, seed: int) -> list[Task]:
    """``trials`` distinct tasks of the frozen test set, chosen by ``seed``."""
    tasks = load_test_set(segment)
    if not 1 <= trials <= len(tasks):
        raise ValueError(f"trials must be between 1 and {len(tasks)} (the test set's size), got {trials}.")
    idx = np.random.default_rng(seed).choice(len(tasks), size=trials, replace=False)
    return [tasks[i] for i in idx]


def run_trial(cell: TextileCell, planner: Planner, task: Task, trial: int, seed: int, time_limit: float, simplify: bool) -> tuple[TrialRecord, Trajectory | None]:
    """Plan, time and measure one task. Never raises for a planner's failure: it is recorded."""
    rec = TrialRecord(planner.name, int(task.segment), trial, task.task_id, seed, success=False)
    try:
        res: PlanResult = planner.plan(task, seed=seed, time_limit=time_limit, simplify=simplify)
    except Exception as exc:  # a planner's bug must not stop the comparison
        where = traceback.extract_tb(exc.__traceback__)[-1]
        rec.failure = f"planner raised {type(exc).__name__}: {exc} (at {Path(where.filename).name}:{where.lineno})"
        return rec, None
    rec.planning_time, rec.simplify_time = res.planning_time, res.simplify_time
    rec.ik_calls, rec.collision_checks = res.ik_calls, res.collision_checks
    if not res.found:
        rec.failure = res.message or "no path found"
        return rec, None
    path = np.asarray(res.path, dtype=float)
    raw = path if res.raw_path is None else np.asarray(res.raw_path, dtype=float)
    rec.found_path = True
    rec.waypoints, rec.raw_waypoints = len(path), len(raw)
    rec.raw_joint_length = joint_path_length(raw)
    rec.path = path.tolist()
    if np.linalg.norm(path[0] - task.start_q) > 1e-6:
        rec.failure = "path does not start at the task's start configuration"
        return rec, None
    knots = densify(path, DENSIFY_STEP) if res.path_kind == "linear" else path
    t0 = time.perf_counter()
    try:
        traj = time_parameterize(knots, cell.velocity_limits, cell.acceleration_limits)
    except TimingError as exc:
        rec.timing_time = time.perf_counter() - t0
        rec.failure = f"timing: {exc}"
        return rec, None
    rec.timing_time = time.perf_counter() - t0
    check = check_trajectory(cell, traj, task)
    rec.duration = traj.duration
    if not check.ok:
        rec.failure = f"trajectory {check.reason}"
        return rec, traj
    m = motion_metrics(cell, traj, check)
    rec.joint_path_length, rec.tcp_path_length = m.joint_path_length, m.tcp_path_length
    rec.min_clearance, rec.rms_jerk = m.min_clearance, m.rms_jerk
    rec.success = True
    return rec, traj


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
) -> Comparison:
    """Run every named planner on the same ``trials`` tasks of ``segment``.

    Raises:
        KeyError: a planner name is not registered (the message lists the valid ones).
    """
    seg = Segment.parse(segment)
    for name in planner_names:
        planner_entry(name)  # fail fast on unknown names, before any work
    if not (np.isfinite(time_limit) and time_limit > 0):
        raise ValueError(f"time limit must be a positive number of seconds, got {time_limit!r}.")
    tasks = select_tasks(seg, trials, seed)
    planners: list[Planner] = []
    unavailable: dict[str, str] = {}
    for name in planner_names:
        try:
            planner = load_planner(name, cell)
            planner.prepare(int(seg))
            planners.append(planner)
        except (PlannerUnavailable, ImportError) as exc:
            unavailable[name] = str(exc)
    result = Comparison(int(seg), int(seed), float(time_limit), bool(simplify), [], unavailable,
                        {p.name: p.describe() for p in planners}, tasks, {})
    t_start = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(planners) * len(tasks), desc=f"segment {int(seg)}", unit="trial", leave=False)
    for planner in planners:
        for k, task in enumerate(tasks):
            if bar is not None:
                bar.set_postfix_str(planner.name)
            rec, traj = run_trial(cell, planner, task, k, trial_seed(seed, k), time_limit, simplify)
            result.records.append(rec)
            if traj is not None:
                result.trajectories[(planner.name, k)] = traj
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    result.wall_time = time.perf_counter() - t_start
    cell.remove_bobbin()
    return result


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
    failures: dict[str, int]

    @property
    def success_rate(self) -> float:
        return self.successes / self.trials if self.trials else 0.0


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
        for r in recs:
            if not r.success:
                key = r.failure.split(" at t=")[0].split(" (")[0][:70]
                failures[key] = failures.get(key, 0) + 1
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
        ))
    return rows


TABLE_COLUMNS = [
    ("planner", "planner"),
    ("success", "success rate (successes/trials)"),
    ("plan ms med", "planning time, median over all trials (ms)"),
    ("plan ms p95", "planning time, 95th percentile (ms)"),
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
        r.planner, f"{100 * r.success_rate:.0f}% ({r.successes}/{r.trials})",
        f(r.plan_time_median, 1e3, 1), f(r.plan_time_p95, 1e3, 1), f(r.joint_path_length), f(r.tcp_path_length),
        f(r.duration), f(r.min_clearance, 1e3, 0), f(r.rms_jerk, 1.0, 1), f(r.ik_calls, 1.0, 0), f(r.collision_checks, 1.0, 0),
    ] for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) if i == 0 else h.rjust(w) for i, (h, w) in enumerate(zip(header, widths)))]
    lines.append("  ".join("-" * w for w in widths))
    for b in body:
        lines.append("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(b, widths))))
    for r in rows:
        for reason, n in sorted(r.failures.items(), key=lambda kv: -kv[1]):
            lines.append(f"  {r.planner}: {n} failed: {reason}")
    for name, reason in (unavailable or {}).items():
        lines.append(f"  {name}: not run: {reason}")
    return "\n".join(lines)


# ---------------------------------------------------------------------- files


def write_csv(comparison: Comparison, path: Path) -> None:
    """Per-trial records as CSV (the path column is left out; it is in the JSON)."""
    fields = [f for f in TrialRecord.__dataclass_fields__ if f != "path"]
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        for r in comparison.records:
            d = asdict(r)
            d.pop("path")
            w.writerow(d)


def _meta(comparison: Comparison) -> dict:
    return {
        "segment": comparison.segment, "seed": comparison.seed, "time_limit_s": comparison.time_limit,
        "simplify": comparison.simplify, "trials": len(comparison.tasks), "wall_time_s": comparison.wall_time,
        "planner_settings": comparison.settings, "unavailable": comparison.unavailable,
        "task_ids": [t.task_id for t in comparison.tasks],
    }


def write_json(comparison: Comparison, path: Path) -> None:
    """Everything: run settings, per-trial records with their joint paths (rad)."""
    path.write_text(json.dumps({"meta": _meta(comparison), "records": [asdict(r) for r in comparison.records]}, indent=1))


def load_records(path: Path) -> tuple[dict, list[TrialRecord]]:
    """Read a ``trials.json`` written by :func:`write_json` back into records."""
    data = json.loads(Path(path).read_text())
    return data["meta"], [TrialRecord(**r) for r in data["records"]]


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
    ("trajectory_duration", "REAL", lambda r: r.duration),
    ("tcp_path_length", "REAL", lambda r: r.tcp_path_length),
    ("timing_time", "REAL", lambda r: r.timing_time),
    ("ik_calls", "INTEGER", lambda r: r.ik_calls),
    ("collision_checks", "INTEGER", lambda r: r.collision_checks),
    ("task_id", "VARCHAR(128)", lambda r: r.task_id),
    ("failure", "TEXT", lambda r: r.failure),
]


def write_sqlite(comparison: Comparison, path: Path) -> None:
    """An SQLite database in the layout of OMPL's benchmark databases (Planner Arena).

    Tables: ``experiments`` (one row for this run), ``plannerConfigs`` (one per planner),
    ``enums`` (empty), ``runs`` (one row per trial) and ``progress`` (empty). NaN is stored as
    NULL, as OMPL does for missing values.
    """
    if path.exists():
        path.unlink()
    con = sqlite3.connect(path)
    try:
        c = con.cursor()
        c.execute("PRAGMA FOREIGN_KEYS = ON")
        c.execute("CREATE TABLE experiments (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512), totaltime REAL, "
                  "timelimit REAL, memorylimit REAL, runcount INTEGER, version VARCHAR(128), hostname VARCHAR(1024), "
                  "cpuinfo TEXT, date DATETIME, seed INTEGER, setup TEXT)")
        c.execute("CREATE TABLE plannerConfigs (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT)")
        c.execute("CREATE TABLE enums (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value))")
        cols = ", ".join(f"{n} {t}" for n, t, _ in _RUN_COLUMNS)
        c.execute(f"CREATE TABLE runs (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER, {cols}, "
                  "FOREIGN KEY(experimentid) REFERENCES experiments(id) ON DELETE CASCADE, "
                  "FOREIGN KEY(plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE)")
        c.execute("CREATE TABLE progress (runid INTEGER, time REAL, PRIMARY KEY (runid, time), "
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
        con.commit()
    finally:
        con.close()


def write_results(comparison: Comparison, out_dir: Path) -> dict[str, Path]:
    """Write ``trials.csv``, ``trials.json`` and ``benchmark.db`` under ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out_dir / "trials.csv", "json": out_dir / "trials.json", "sqlite": out_dir / "benchmark.db"}
    write_csv(comparison, paths["csv"])
    write_json(comparison, paths["json"])
    write_sqlite(comparison, paths["sqlite"])
    return paths
