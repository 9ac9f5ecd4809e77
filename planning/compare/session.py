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

from planning.cell.model import Cell
from planning.compare.comparison import compare_planners
from planning.compare.records import TrialRecord, replay_items
from planning.compare.report import SegmentOutcome, SegmentRun, all_segments_report
from planning.compare.settings import ComparisonSettings
from planning.compare.writers import RESULT_FILES, ResultWriter, existing_results, load_records, read_partial_records
from planning.errors import CellModelError
from planning.files import OutputError, RunFolder, check_writable_dir, check_writable_file, write_atomic, write_json_atomic
from planning.interrupts import interruptible
from planning.tasks import move_number


class SessionError(Exception):
    """A run that cannot start, or whose planners could not run: the message says what was
    wrong and what to do (``plan-compare`` exits 2 with it)."""


#: The settings of a run, written into its folder when it starts: what ``--resume`` continues.
RUN_FILE = "run.json"


@dataclass(frozen=True)
class RunSpec:
    """What a run was started with (``OUT/run.json``): enough to continue it, and the evidence of
    what it ran on.

    Attributes:
        segment: its move's number, or ``"all"``.
        planners: the planner names, in order.
        settings: the comparison settings (``workers`` is not part of the records: a resumed
            run may use another count).
        models: the cell folder, or None for the shipped default.
        register: ``--register`` specs the run needed (``NAME=MODULE:CLASS``).
        cell_fingerprint: the fingerprint of the cell it runs in (:mod:`planning.cell.fingerprint`).
        test_sets: the fingerprint of each of its segments' test sets
            (:func:`planning.tasks.test_set_fingerprint`), by segment number as text.
        planning_margin: the cell's planning margin (m; not part of the fingerprint).
        planning_self_margin: the cell's planning self margin (m; not part of the fingerprint;
            0 in a run.json from before it existed).
    """

    segment: int | str
    planners: tuple[str, ...]
    settings: ComparisonSettings
    models: str | None = None
    register: tuple[str, ...] = ()
    cell_fingerprint: str = ""
    test_sets: dict[str, str] = field(default_factory=dict)
    planning_margin: float = float("nan")
    planning_self_margin: float = 0.0

    @classmethod
    def of(
        cls,
        segment: int | str,
        planners: list[str],
        settings: ComparisonSettings,
        model_dir: Path | None,
        register: tuple[str, ...] = (),
        *,
        cell: Cell | None = None,
    ) -> RunSpec:
        """The spec of a run of ``segment`` (or ``"all"``) in the cell folder ``model_dir`` as it
        is now (``cell``, when given, is that folder's cell, loaded once for a run of every move).

        Raises:
            SessionError: the cell cannot be read.
        """
        from planning.cell.config import load_cell_config
        from planning.cell.fingerprint import cell_fingerprint
        from planning.tasks import test_set_fingerprint

        try:
            config = cell.config if cell is not None else load_cell_config(model_dir)
            fingerprint = cell.fingerprint if cell is not None else cell_fingerprint(config)
        except CellModelError as exc:
            raise SessionError(str(exc)) from None
        numbers = [m.number for m in config.moves] if segment == "all" else [int(segment)]
        test_sets = {str(n): test_set_fingerprint(n, config.test_set_dir) for n in numbers}
        models = str(model_dir) if model_dir is not None else None
        return cls(
            segment,
            tuple(planners),
            settings,
            models,
            tuple(register),
            fingerprint,
            test_sets,
            config.planning_margin,
            config.planning_self_margin,
        )

    def to_json(self) -> dict:
        return {
            "segment": self.segment,
            "planners": list(self.planners),
            **self.settings.to_json(),
            "models": self.models,
            "register": list(self.register),
            "cell_fingerprint": self.cell_fingerprint,
            "test_sets": dict(self.test_sets),
            "planning_margin": self.planning_margin,
            "planning_self_margin": self.planning_self_margin,
        }

    @classmethod
    def read(cls, folder: Path) -> RunSpec:
        """The spec in ``folder/run.json``.

        Raises:
            SessionError: there is none, it cannot be read, or it was written before runs
                stored their cell's fingerprint (such a run cannot be resumed safely).
        """
        path = Path(folder) / RUN_FILE
        try:
            d = json.loads(path.read_text())
            if not isinstance(d, dict):
                raise TypeError(f"expected a JSON object, got {type(d).__name__}")
            settings = ComparisonSettings.from_json(d)
            seg = d["segment"] if d["segment"] == "all" else int(d["segment"])
            if not d.get("cell_fingerprint"):
                raise SessionError(
                    f"{path} was written before runs stored the fingerprint of their cell, so nothing shows that its records "
                    f"belong to the cell as it is now; start the run again (--overwrite, or another --out)."
                )
            test_sets = {str(k): str(v) for k, v in dict(d["test_sets"]).items()}
            return cls(
                seg,
                tuple(d["planners"]),
                settings,
                d.get("models"),
                tuple(d.get("register", ())),
                str(d["cell_fingerprint"]),
                test_sets,
                float(d["planning_margin"]),
                float(d.get("planning_self_margin", 0.0)),
            )
        except FileNotFoundError:
            raise SessionError(
                f"{folder} holds no {RUN_FILE}: it is not the --out folder of a plan-compare run that can be resumed."
            ) from None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise SessionError(f"{path} cannot be read ({type(exc).__name__}: {exc}); start the run again with --overwrite.") from None

    def differences(self, other: RunSpec) -> list[str]:
        """What differs between two specs (``workers`` and the fingerprints aside), as ``name: a != b``."""
        a, b = self.to_json(), other.to_json()
        skip = ("register", "cell_fingerprint", "test_sets")
        return [f"{k}: {a[k]!r} != {b[k]!r}" for k in a if k not in skip and a[k] != b[k]]

    def check_resumable_as(self, now: RunSpec, folder: Path) -> None:
        """Refuse to continue this run (read from ``folder``) as ``now``, the spec of the same
        command today, unless it is the same run in the same cell on the same test sets.

        Raises:
            SessionError: naming each difference; for an edited cell or a remade test set, both
                fingerprints and what to do.
        """
        again = "start a new run (another --out, or --overwrite), or restore what changed to resume"
        if self.cell_fingerprint != now.cell_fingerprint:
            raise SessionError(
                f"{folder} holds a run made in the cell with fingerprint {self.cell_fingerprint}; the cell "
                f"{now.models or 'shipped'} has fingerprint {now.cell_fingerprint} now (it was edited since the run began). "
                f"Its records are no evidence for the edited cell: {again}."
            )
        remade = [
            f"segment {k}: {v or 'none'} then, {now.test_sets.get(k) or 'none'} now"
            for k, v in self.test_sets.items()
            if now.test_sets.get(k) != v
        ]
        if remade:
            raise SessionError(
                f"{folder} holds a run on other test sets than the cell's now ({'; '.join(remade)}: remade with cell-tasks "
                f"since the run began); its trials are not the same tasks: {again}."
            )
        differ = self.differences(now)
        if differ:
            raise SessionError(f"{folder} holds a run with other settings ({'; '.join(differ)}); resume it with its own.")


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
    segment: int,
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
    cell: Cell | None = None,
) -> SegmentRun:
    """Run the comparison of one segment into ``out`` (trials.csv, trials.json, benchmark.db).

    The run's settings go to ``out/run.json`` with its first finished trial. With ``resume``, ``out`` must hold an
    interrupted (or killed) run of the same planners and settings (its ``run.json``; otherwise
    :class:`SessionError` names each difference): its finished trials are kept and only the
    others run, so the files end as an uninterrupted run's (timing columns aside). ``register``
    (``NAME=MODULE:CLASS`` specs already registered) is written into ``run.json`` for a resume.

    ``out`` and every path of ``also_writes`` (a replay's HTML file) are checked before any work;
    results in ``out`` are replaced only with ``overwrite``. ``remove_if_empty`` removes an
    ``out`` left with no results. The cell is built from ``model_dir`` (default: shipped), with
    ``meshcat`` for a replay, unless ``cell`` is that folder's cell loaded already.

    Raises:
        SessionError: ``out`` is not writable or holds results, the cell or the settings are
            unusable, or no planner could run.
    """
    seg = move_number(segment)
    lock, spec = _claim_out(
        out, lambda: RunSpec.of(seg, planner_names, settings, model_dir, tuple(register), cell=cell), also_writes, overwrite, resume
    )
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
            run.cell = cell if cell is not None and meshcat is None else Cell(model_dir, meshcat=meshcat)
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


def _claim_out(out: Path, make_spec: Callable[[], RunSpec], also_writes: tuple[Path, ...], overwrite: bool, resume: bool):
    """Check ``out`` and ``also_writes`` before any work (writable; no results in ``out`` unless
    replaced or resumed; a resumed run's settings those ``make_spec`` makes) and hold ``out``'s
    lock; the lock and the run's settings.

    Raises:
        SessionError: as :func:`compare_segment` says.
    """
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
        spec = make_spec()
        if resume:
            RunSpec.read(out).check_resumable_as(spec, out)
        return RunFolder(out).acquire(), spec
    except OutputError as exc:
        raise SessionError(str(exc)) from None


def record_replay_of(run: SegmentRun, meshcat) -> str | None:
    """Record in ``meshcat`` the trial most planners solved, every planner that solved it side
    by side (:func:`planning.compare.records.replay_items`); what it shows, or None when no
    trajectory succeeded."""
    from planning.cell.viz import REPLAY_CAMERA, record_replay, set_overview_camera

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
    """Every move of the cell into ``root/segment-N/`` (:func:`compare_segment` with
    ``segment_options``, the cell loaded once for all of them), a plot of each and ``root/report.md``. A segment that is refused is
    reported "not run" and the next runs; an interruption stops the run, and the report says
    which segment it cut short and which it left out. ``on_segment`` is called with each
    segment's run as it ends. The run's settings go to ``root/run.json``; with ``resume``, the
    segments already begun continue (:func:`compare_segment`'s ``resume``; a finished one runs
    no trial) and the others start.

    Raises:
        SessionError: ``root`` is not a writable folder.
    """
    from planning.compare.plots import plot_comparison

    try:
        check_writable_dir(root, what="--out folder")
    except OutputError as exc:
        raise SessionError(str(exc)) from None
    runs: list[SegmentRun] = []
    outcomes: list[SegmentOutcome] = []
    not_run: list[int] = []
    from planning.cell.config import load_cell_config

    try:
        segments = [m.number for m in load_cell_config(segment_options.get("model_dir")).moves]
        shared = Cell(segment_options.get("model_dir"))  # loaded once for every move
    except CellModelError as exc:
        raise SessionError(str(exc)) from None
    spec = RunSpec.of(
        "all", planner_names, settings, segment_options.get("model_dir"), tuple(segment_options.get("register", ())), cell=shared
    )
    if resume:
        RunSpec.read(root).check_resumable_as(spec, root)
    else:
        write_json_atomic(root / RUN_FILE, spec.to_json())
    for i, seg in enumerate(segments):
        out = root / f"segment-{int(seg)}"
        try:
            run = compare_segment(
                planner_names, seg, settings, out, resume=resume and (out / RUN_FILE).is_file(), cell=shared, **segment_options
            )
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
