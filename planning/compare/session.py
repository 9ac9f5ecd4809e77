"""A comparison run with its files: what ``plan-compare`` does, for notebooks and scripts too.

:func:`compare_segment` checks the output folder before any work, locks it, streams the records
to ``trials.partial.csv`` while the trials run, writes the three record files at the end (or
nothing, when no trial finished) and lets Ctrl-C end the run with the finished trials kept.
:func:`compare_all_segments` runs the three segments into ``OUT/segment-N/`` and writes
``OUT/report.md`` (:mod:`planning.compare.report`). Neither prints: they return what happened
(:class:`SegmentRun`), and the caller reports it.
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from planning.cell import TextileCell
from planning.compare.harness import ComparisonSettings, compare_planners
from planning.compare.records import Comparison, TrialRecord, replay_items
from planning.compare.report import SegmentOutcome, all_segments_report
from planning.compare.writers import RESULT_FILES, ResultWriter, existing_results, load_records, read_partial_records
from planning.errors import CellModelError
from planning.files import OutputError, RunFolder, check_writable_dir, check_writable_file, write_atomic, write_json_atomic
from planning.interrupts import EXIT_INTERRUPTED, interruptible
from planning.tasks import Segment, move_number


class SessionError(Exception):
    """A run that cannot start, or whose planners could not run: the message says what was
    wrong and what to do (``plan-compare`` exits 2 with it)."""


@dataclass
class SegmentRun:
    """What :func:`compare_segment` did.

    Attributes:
        segment: the segment.
        out: the folder of its records.
        comparison: the records, or None when the run was interrupted before a trial finished.
        files: the record files written (csv, json, sqlite), empty when none were.
        write_error: why the record files could not be written (the table is still complete).
        cell: the cell it ran on (for a replay).
        error: for :func:`compare_all_segments`, the :class:`SessionError` that stopped the segment.
        note: what happened when nothing was written (interrupted before the start or before a trial).
    """

    segment: int
    out: Path
    comparison: Comparison | None = None
    files: dict[str, Path] = field(default_factory=dict)
    write_error: Exception | None = None
    cell: TextileCell | None = None
    error: str = ""
    note: str = ""

    @property
    def interrupted(self) -> bool:
        """Ctrl-C ended it (before the first trial, or during the trials)."""
        return not self.error and (self.comparison is None or self.comparison.interrupted)

    @property
    def exit_status(self) -> int:
        """``plan-compare``'s exit status for it: 2 refused, 130 interrupted, 1 records not written, else 0."""
        if self.error:
            return 2
        if self.interrupted:
            return EXIT_INTERRUPTED
        return 1 if self.write_error is not None else 0


#: The settings of a run, written into its folder when it starts: what ``--resume`` continues.
RUN_FILE = "run.json"


@dataclass(frozen=True)
class RunSpec:
    """What a run was started with (``OUT/run.json``): enough to continue it.

    Attributes:
        segment: its move's number, or ``"all"``.
        planners: the planner names, in order.
        settings: the comparison settings (``workers`` is not part of the records: a resumed
            run may use another count).
        models: the cell folder, or None for the shipped default.
        register: ``--register`` specs the run needed (``NAME=MODULE:CLASS``).
    """

    segment: int | str
    planners: tuple[str, ...]
    settings: ComparisonSettings
    models: str | None = None
    register: tuple[str, ...] = ()

    def to_json(self) -> dict:
        s = self.settings
        return {
            "segment": self.segment,
            "planners": list(self.planners),
            "trials": s.trials,
            "seed": s.seed,
            "time_limit": s.time_limit,
            "simplify": s.simplify,
            "timing": s.timing,
            "models": self.models,
            "register": list(self.register),
        }

    @classmethod
    def read(cls, folder: Path) -> RunSpec:
        """The spec in ``folder/run.json``.

        Raises:
            SessionError: there is none, or it cannot be read.
        """
        path = Path(folder) / RUN_FILE
        try:
            d = json.loads(path.read_text())
            settings = ComparisonSettings(int(d["trials"]), int(d["seed"]), float(d["time_limit"]), bool(d["simplify"]), str(d["timing"]))
            seg = d["segment"] if d["segment"] == "all" else int(d["segment"])
            return cls(seg, tuple(d["planners"]), settings, d.get("models"), tuple(d.get("register", ())))
        except FileNotFoundError:
            raise SessionError(
                f"{folder} holds no {RUN_FILE}: it is not the --out folder of a plan-compare run that can be resumed."
            ) from None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise SessionError(f"{path} cannot be read ({type(exc).__name__}: {exc}); start the run again with --overwrite.") from None

    def differences(self, other: RunSpec) -> list[str]:
        """What differs between two specs (``workers`` aside), as ``name: a != b``."""
        a, b = self.to_json(), other.to_json()
        return [f"{k}: {a[k]!r} != {b[k]!r}" for k in a if k != "register" and a[k] != b[k]]


def _finished_records(out: Path) -> list[TrialRecord]:
    """The records an interrupted run left in ``out``: the streamed whole records of a killed
    run, else those of its ``trials.json`` (an interrupted run's, or a finished one's)."""
    streamed = read_partial_records(out)
    if streamed:
        return streamed
    if (out / RESULT_FILES["json"]).is_file():
        return load_records(out / RESULT_FILES["json"])[1]
    return []


def default_out(segment: int | str, seed: int) -> Path:
    """A new folder for one run's records: ``runs/plan-compare/segment-N-seed-S/<YYYYmmdd-HHMMSS>``
    (``segment-all-...`` for all segments; with ``-2``, ``-3``, ... if that exists), so a run
    never replaces another's results."""
    base = Path("runs") / "plan-compare" / f"segment-{segment}-seed-{seed}" / datetime.now().strftime("%Y%m%d-%H%M%S")
    out, k = base, 1
    while out.exists():
        k += 1
        out = base.with_name(f"{base.name}-{k}")
    return out


def compare_segment(
    planner_names: list[str],
    segment: int | Segment,
    settings: ComparisonSettings,
    out: Path,
    *,
    overwrite: bool = False,
    remove_if_empty: bool = False,
    model_dir: Path | None = None,
    meshcat=None,
    also_writes: tuple[Path, ...] = (),
    progress: bool = True,
    resume: bool = False,
    register: tuple[str, ...] = (),
) -> SegmentRun:
    """Run the comparison of one segment into ``out`` (trials.csv, trials.json, benchmark.db).

    The run's settings go to ``out/run.json`` with its first finished trial. With ``resume``, ``out`` must hold an
    interrupted (or killed) run of the same planners and settings (its ``run.json``; otherwise
    :class:`SessionError` names each difference): its finished trials are kept and only the
    others run, so the files end as an uninterrupted run's (timing columns aside). ``register``
    (``NAME=MODULE:CLASS`` specs already registered) is written into ``run.json`` for a resume.

    ``out`` and every path of ``also_writes`` (e.g. a replay's HTML file) are checked before any
    work, so nothing is computed that cannot be written; results already in ``out`` are
    replaced only with ``overwrite``. ``remove_if_empty`` removes ``out`` afterwards if it holds
    no results (a folder made for this run). The cell is built from ``model_dir`` (the
    shipped cell by default), with ``meshcat`` for a replay.

    Raises:
        SessionError: ``out`` is not writable or holds results, the cell or the settings are
            unusable, or no planner could run.
    """
    seg = move_number(segment)
    try:
        check_writable_dir(out, what="--out folder")
        for path in also_writes:
            check_writable_file(path, what="output file")
        old = existing_results(out)
        if old and not overwrite and not resume:
            raise SessionError(
                f"{out} already holds results ({', '.join(p.name for p in old)}); give another --out, or --overwrite to replace them "
                f"(or --resume {out} to continue an interrupted run)."
            )
        spec = RunSpec(seg, tuple(planner_names), settings, str(model_dir) if model_dir is not None else None, tuple(register))
        if resume:
            differ = RunSpec.read(out).differences(spec)
            if differ:
                raise SessionError(f"{out} holds a run with other settings ({'; '.join(differ)}); resume it with its own.")
        lock = RunFolder(out).acquire()
    except OutputError as exc:
        raise SessionError(str(exc)) from None
    run = SegmentRun(seg, out)
    writer = ResultWriter(out)
    try:
        finished = _finished_records(out) if resume else []
        started = [resume]

        def on_record(record: TrialRecord) -> None:
            if not started[0]:  # the settings go in with the first finished trial: a run that writes none leaves none
                write_json_atomic(out / RUN_FILE, spec.to_json())
                started[0] = True
            writer.append(record)

        with interruptible():
            run.cell = TextileCell(model_dir, meshcat=meshcat)
            comparison = compare_planners(run.cell, planner_names, seg, settings, progress=progress, on_record=on_record, finished=finished)
            if not comparison.records:
                writer.discard()
                if comparison.interrupted:
                    run.note = "interrupted before any trial finished; nothing written."
                    return run
                raise SessionError(
                    "no planner could run, nothing written: " + "; ".join(f"{k}: {v}" for k, v in comparison.unavailable.items())
                )
            run.comparison = comparison
            try:
                run.files = writer.finish(comparison)
            except (OSError, sqlite3.Error) as exc:
                run.write_error = exc
    except KeyboardInterrupt:
        writer.discard()
        run.note = "interrupted before the comparison started; nothing written."
        return run
    except (CellModelError, ValueError, FileNotFoundError, RuntimeError, OSError) as exc:
        if not resume:
            writer.discard()
        raise SessionError(str(exc)) from None
    finally:
        lock.release()
        if remove_if_empty and not existing_results(out):
            with contextlib.suppress(OSError):
                out.rmdir()  # the run's own new folder, left empty: nothing to keep
    return run


def record_replay_of(run: SegmentRun, meshcat) -> str | None:
    """Record in ``meshcat`` the trial most planners solved, every planner that solved it side
    by side (:func:`planning.compare.records.replay_items`); what it shows, or None when no
    trajectory succeeded."""
    from planning.viz import REPLAY_CAMERA, record_replay, set_overview_camera

    if run.comparison is None or run.cell is None:
        return None
    items = replay_items(run.comparison)
    if not items:
        return None
    set_overview_camera(meshcat, REPLAY_CAMERA)
    record_replay(run.cell, items)
    return f"replay of {items[0][1].task_id} ({', '.join(i[0] for i in items)})"


@dataclass
class AllSegmentsRun:
    """What :func:`compare_all_segments` did: one :class:`SegmentRun` per segment run, the
    segments an interruption left out, and the report's path."""

    runs: list[SegmentRun]
    not_run: list[int]
    report: Path

    @property
    def interrupted(self) -> bool:
        return any(r.interrupted for r in self.runs)

    @property
    def exit_status(self) -> int:
        """The first segment's non-zero exit status, else 0."""
        return next((r.exit_status for r in self.runs if r.exit_status), 0)


def compare_all_segments(
    planner_names: list[str],
    settings: ComparisonSettings,
    root: Path,
    *,
    on_segment: Callable[[SegmentRun], None] | None = None,
    resume: bool = False,
    **segment_options,
) -> AllSegmentsRun:
    """Segments 1, 2 and 3 into ``root/segment-N/`` (:func:`compare_segment` with
    ``segment_options``), a plot of each and ``root/report.md``. A segment that is refused is
    reported "not run" and the next runs; an interruption stops the run, and the report says
    which segment it cut short and which it left out. ``on_segment`` is called with each
    segment's run as it ends. The run's settings go to ``root/run.json``; with ``resume``, the
    segments already begun continue (:func:`compare_segment`'s ``resume``; a finished one runs
    no trial) and the others start.

    Raises:
        SessionError: ``root`` is not a writable folder.
    """
    from planning.plots import plot_comparison

    try:
        check_writable_dir(root, what="--out folder")
    except OutputError as exc:
        raise SessionError(str(exc)) from None
    runs: list[SegmentRun] = []
    outcomes: list[SegmentOutcome] = []
    not_run: list[int] = []
    from planning.cell_config import load_cell_config

    try:
        segments = [m.number for m in load_cell_config(segment_options.get("model_dir")).moves]
    except CellModelError as exc:
        raise SessionError(str(exc)) from None
    model_dir = segment_options.get("model_dir")
    spec = RunSpec(
        "all", tuple(planner_names), settings, str(model_dir) if model_dir is not None else None, segment_options.get("register", ())
    )
    if resume:
        differ = RunSpec.read(root).differences(spec)
        if differ:
            raise SessionError(f"{root} holds a run with other settings ({'; '.join(differ)}); resume it with its own.")
    else:
        write_json_atomic(root / RUN_FILE, spec.to_json())
    for i, seg in enumerate(segments):
        out = root / f"segment-{int(seg)}"
        try:
            run = compare_segment(planner_names, seg, settings, out, resume=resume and (out / RUN_FILE).is_file(), **segment_options)
        except SessionError as exc:
            run = SegmentRun(int(seg), out, error=str(exc))
        runs.append(run)
        if on_segment is not None:
            on_segment(run)
        plot = None
        if run.comparison is not None and run.comparison.records:
            plot = plot_comparison(run.comparison.records, root / f"segment-{int(seg)}.png", title=f"segment {int(seg)}")
        outcomes.append(SegmentOutcome(int(seg), run.exit_status, run.comparison, plot))
        if run.interrupted:
            not_run = [int(s) for s in segments[i + 1 :]]
            break
    interrupted = any(r.interrupted for r in runs)
    text = all_segments_report(
        outcomes, trials=settings.trials, seed=settings.seed, timing=settings.timing, interrupted=interrupted, not_run=not_run
    )
    write_atomic(root / "report.md", text)
    return AllSegmentsRun(runs, not_run, root / "report.md")
