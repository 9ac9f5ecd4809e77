"""The files of a comparison: ``trials.csv`` (one row per trial), ``trials.json`` (everything,
joint paths included) and ``benchmark.db`` (SQLite in OMPL's benchmark layout), each written
atomically; :class:`ResultWriter` appends each record to ``trials.partial.csv`` as its trial
finishes, and replaces the three files as one set when the run ends.

A folder therefore holds a complete set (``trials.json`` is written last and is the set's
mark: ``interrupted`` in it says whether the run was cut short), possibly beside the marked
partial records of a run that was killed before it could finish (``trials.partial.csv``), never
the files of two runs mixed. Every file is replaced by a rename, so a symbolic link at a result
path is replaced, never followed.
"""

from __future__ import annotations

import csv
import importlib.metadata
import io
import json
import os
import platform
import sqlite3
from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path
from typing import IO

import numpy as np

from planning.compare.records import Comparison, TrialRecord
from planning.failures import FailureKind
from planning.files import atomic_path, to_strict_json, write_atomic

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
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=_CSV_FIELDS)
    w.writeheader()
    w.writerows(_csv_row(r) for r in comparison.records)
    write_atomic(path, buf.getvalue())


def _meta(comparison: Comparison) -> dict:
    return {
        "segment": comparison.segment,
        "seed": comparison.seed,
        "time_limit_s": comparison.time_limit,
        "simplify": comparison.simplify,
        "timing": comparison.timing,
        "trials": len(comparison.tasks),
        "wall_time_s": comparison.wall_time,
        "interrupted": comparison.interrupted,
        "finished_trials": len(comparison.records),
        "planner_settings": comparison.planner_settings,
        "models": comparison.models,
        "cell_fingerprint": comparison.cell_fingerprint,
        "unavailable": comparison.unavailable,
        "task_ids": [t.task_id for t in comparison.tasks],
    }


def write_json(comparison: Comparison, path: Path) -> None:
    """Everything, as strict JSON (NaN written as null), atomically: run settings, per-trial
    records with their joint paths (rad)."""
    write_atomic(path, to_strict_json({"meta": _meta(comparison), "records": [asdict(r) for r in comparison.records]}, indent=1))


def load_records(path: Path) -> tuple[dict, list[TrialRecord]]:
    """Read a ``trials.json`` written by :func:`write_json` back into records."""
    data = json.loads(Path(path).read_text())
    if not isinstance(data, dict) or not isinstance(data.get("meta"), dict) or not isinstance(data.get("records"), list):
        raise ValueError(f"{path} is not a plan-compare record file (an object with 'meta' and a 'records' list).")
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
    ("certified", "BOOLEAN", lambda r: int(r.certified)),
    ("certified_clearance", "REAL", lambda r: r.certified_clearance),
    ("certificate_queries", "INTEGER", lambda r: r.certificate_queries),
    ("certificate_time", "REAL", lambda r: r.certificate_time),
    ("dense_check_time", "REAL", lambda r: r.dense_check_time),
    ("stopped_by", "VARCHAR(16)", lambda r: r.stopped_by),
    ("fallback", "BOOLEAN", lambda r: None if r.fallback is None else int(r.fallback)),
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
    with atomic_path(path) as tmp:
        _fill_sqlite(comparison, tmp)


def _fill_sqlite(comparison: Comparison, path: Path) -> None:
    con = sqlite3.connect(path)
    try:
        c = con.cursor()
        c.execute("PRAGMA FOREIGN_KEYS = ON")
        c.execute(
            "CREATE TABLE experiments (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512), totaltime REAL, "
            "timelimit REAL, memorylimit REAL, runcount INTEGER, version VARCHAR(128), hostname VARCHAR(1024), "
            "cpuinfo TEXT, date DATETIME, seed INTEGER, setup TEXT)"
        )
        c.execute("CREATE TABLE plannerConfigs (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT)")
        c.execute("CREATE TABLE enums (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value))")
        c.executemany(
            "INSERT INTO enums (name, value, description) VALUES (?, ?, ?)",
            [("failure_kind", i, k.value) for i, k in enumerate(FailureKind)],
        )
        cols = ", ".join(f"{n} {t}" for n, t, _ in _RUN_COLUMNS)
        c.execute(
            f"CREATE TABLE runs (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER, {cols}, "
            "FOREIGN KEY(experimentid) REFERENCES experiments(id) ON DELETE CASCADE, "
            "FOREIGN KEY(plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE)"
        )
        c.execute(
            "CREATE TABLE progress (runid INTEGER, time REAL, best_cost REAL, PRIMARY KEY (runid, time), "
            "FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE)"
        )
        c.execute(
            "INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, version, hostname, cpuinfo, date, seed, setup) "
            "VALUES (?,?,?,?,?,?,?,?,?,?,?)",
            (
                f"{Path(comparison.models).name or 'cell'} segment {comparison.segment}",
                comparison.wall_time,
                comparison.time_limit,
                0.0,
                len(comparison.tasks),
                f"cell-planning {importlib.metadata.version('cell-planning')}",
                platform.node(),
                platform.processor(),
                datetime.now(UTC).isoformat(timespec="seconds"),
                comparison.seed,
                json.dumps(_meta(comparison)),
            ),
        )
        exp_id = c.lastrowid
        planner_ids = {}
        for name in dict.fromkeys(r.planner for r in comparison.records):
            c.execute(
                "INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)",
                (f"geometric_{name}", comparison.planner_settings.get(name, "")),
            )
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
            c.executemany(
                "INSERT OR IGNORE INTO progress (runid, time, best_cost) VALUES (?, ?, ?)",
                [(run_id, float(t), _finite_or_none(cost)) for t, cost in r.progress],
            )
        con.commit()
    finally:
        con.close()


RESULT_FILES = {"csv": "trials.csv", "json": "trials.json", "sqlite": "benchmark.db"}
#: The records of a run still going (or killed), one CSV row per finished trial.
PARTIAL_CSV = "trials.partial.csv"
#: The same records whole (joint paths included), one JSON object per line: what a resumed run
#: (``plan-compare --resume``) keeps.
PARTIAL_JSONL = "trials.partial.jsonl"


def existing_results(out_dir: Path) -> list[Path]:
    """The result files of a comparison already in ``out_dir`` (a killed run's partial records
    among them)."""
    names = [*RESULT_FILES.values(), PARTIAL_CSV, PARTIAL_JSONL]
    return [Path(out_dir) / name for name in names if (Path(out_dir) / name).exists() or (Path(out_dir) / name).is_symlink()]


def write_results(comparison: Comparison, out_dir: Path) -> dict[str, Path]:
    """Replace ``trials.csv``, ``trials.json`` and ``benchmark.db`` under ``out_dir`` as one set.

    All three are written in full beside their targets first (so a full disk fails here, with
    the old set untouched); then the old ``trials.json``, the set's mark, is removed, the CSV
    and the database are renamed into place and the new ``trials.json`` last.

    Raises:
        OSError, sqlite3.Error: a file could not be written; the old set is as it was.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {k: out_dir / name for k, name in RESULT_FILES.items()}
    staged = {k: out_dir / f".{p.name}.new" for k, p in paths.items()}
    try:
        for k in staged:
            staged[k].unlink(missing_ok=True)
        write_csv(comparison, staged["csv"])
        write_sqlite(comparison, staged["sqlite"])
        write_json(comparison, staged["json"])
    except BaseException:
        for p in staged.values():
            p.unlink(missing_ok=True)
        raise
    paths["json"].unlink(missing_ok=True)
    for k in ("csv", "sqlite", "json"):
        os.replace(staged[k], paths[k])
    return paths


class ResultWriter:
    """Keeps a comparison's records on disk while it runs: each finished trial is appended to
    ``trials.partial.csv`` at once (flushed), so even a killed process leaves the finished
    trials, marked partial, beside the folder's previous set; :meth:`finish` then replaces the
    three files with the complete set (:func:`write_results`) and removes the partial file.

    A write that fails while streaming (a full disk) stops the streaming, not the run: the error
    is kept in :attr:`stream_error` and the records are still written at :meth:`finish`.
    """

    def __init__(self, out_dir: Path) -> None:
        self.out_dir = Path(out_dir)
        self._fh: IO[str] | None = None
        self._jsonl: IO[str] | None = None
        self._writer: csv.DictWriter | None = None
        self.stream_error: OSError | None = None

    @property
    def partial_path(self) -> Path:
        return self.out_dir / PARTIAL_CSV

    @property
    def partial_records_path(self) -> Path:
        return self.out_dir / PARTIAL_JSONL

    def append(self, record: TrialRecord) -> None:
        if self.stream_error is not None:
            return
        try:
            if self._fh is None:
                self.out_dir.mkdir(parents=True, exist_ok=True)
                self.partial_path.unlink(missing_ok=True)  # a link is removed, its target left alone
                self.partial_records_path.unlink(missing_ok=True)
                self._fh = self.partial_path.open("x", newline="")
                self._jsonl = self.partial_records_path.open("x")
                self._writer = csv.DictWriter(self._fh, fieldnames=_CSV_FIELDS)
                self._writer.writeheader()
            assert self._fh is not None and self._writer is not None and self._jsonl is not None
            self._writer.writerow(_csv_row(record))
            self._fh.flush()
            self._jsonl.write(to_strict_json(asdict(record)) + "\n")
            self._jsonl.flush()
        except OSError as exc:
            self.stream_error = exc
            self.close()

    def close(self) -> None:
        for name in ("_fh", "_jsonl"):
            fh = getattr(self, name)
            if fh is not None:
                try:
                    fh.close()
                except OSError as exc:
                    self.stream_error = self.stream_error or exc
                setattr(self, name, None)

    def discard(self) -> None:
        """Close the stream and remove the partial records it wrote (a run that wrote no trial);
        those of an earlier, killed run that it never replaced stay for a resume."""
        opened = self._writer is not None
        self.close()
        if opened:
            self.partial_path.unlink(missing_ok=True)
            self.partial_records_path.unlink(missing_ok=True)

    def finish(self, comparison: Comparison) -> dict[str, Path]:
        """Close the stream, replace the three files with ``comparison``'s and remove the
        partial records. Raises what :func:`write_results` raises (the partial file is kept)."""
        self.close()
        paths = write_results(comparison, self.out_dir)
        self.partial_path.unlink(missing_ok=True)
        self.partial_records_path.unlink(missing_ok=True)
        return paths


def read_partial_records(out_dir: Path) -> list[TrialRecord]:
    """The whole records streamed to ``trials.partial.jsonl`` in ``out_dir`` (none when there is
    no such file); a last line cut short by a killed process is left out."""
    path = Path(out_dir) / PARTIAL_JSONL
    if not path.is_file():
        return []
    records = []
    for k, line in enumerate(path.read_text().splitlines(), 1):
        try:
            doc = json.loads(line)
        except json.JSONDecodeError:
            break  # the line being written when the process died
        if not isinstance(doc, dict):
            raise ValueError(f"{path}, line {k}: not a trial record (a JSON {type(doc).__name__}).")
        records.append(TrialRecord.from_dict(doc))
    return records
