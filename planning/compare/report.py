"""What a comparison run reports, as text: :func:`run_summary`, the lines ``plan-compare``
prints for a segment (its settings, the table, the common-task medians, where the records went,
what an interruption or a full disk did), and :func:`all_segments_report`, the markdown page of a
``--segment all`` run with each segment's table, medians and plot, saying which segment an
interruption cut short and which it left unrun. The caller prints or writes them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from planning.compare.records import Comparison
from planning.compare.summary import common_task_medians, format_common_medians, format_table, summarize
from planning.interrupts import EXIT_INTERRUPTED

if TYPE_CHECKING:
    from planning.cell.model import Cell


@dataclass
class SegmentRun:
    """What :func:`planning.compare.session.compare_segment` did.

    Attributes:
        segment: the segment.
        out: the folder of its records.
        comparison: the records, or None when the run was interrupted before a trial finished.
        files: the record files written (csv, json, sqlite), empty when none were.
        write_error: why the record files could not be written (the table is still complete).
        cell: the cell it ran on (for a replay).
        error: for :func:`planning.compare.session.compare_all_segments`, the ``SessionError`` that stopped the segment.
        note: what happened when nothing was written (interrupted before the start or before a trial).
    """

    segment: int
    out: Path
    comparison: Comparison | None = None
    files: dict[str, Path] = field(default_factory=dict)
    write_error: Exception | None = None
    cell: Cell | None = None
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


@dataclass
class SegmentOutcome:
    """One segment of the run: its exit status, its comparison (None when it did not run) and
    the plot of its records (None without records)."""

    segment: int
    exit_status: int
    comparison: Comparison | None
    plot: Path | None = None


def segment_section(outcome: SegmentOutcome) -> str:
    """The markdown section of one segment: its table and medians, or why it has none; marked
    "Cut short" when an interruption stopped it."""
    c = outcome.comparison
    if c is None or not c.records:
        return f"## Segment {outcome.segment}\n\nnot run (exit status {outcome.exit_status}).\n"
    cut = ""
    if c.interrupted:
        total = len(c.tasks) * len(c.planner_settings)
        cut = f"**Cut short**: interrupted after {len(c.records)} of {total} trials; the table covers the finished trials only.\n\n"
    table = format_table(summarize(c), c.unavailable)
    picture = f"![segment {outcome.segment}]({outcome.plot.name})\n" if outcome.plot is not None else ""
    return f"## Segment {outcome.segment}\n\n{cut}```\n{table}\n\n{format_common_medians(common_task_medians(c))}\n```\n\n{picture}"


def all_segments_report(
    outcomes: list[SegmentOutcome], *, trials: int, seed: int, timing: str, interrupted: bool, not_run: list[int]
) -> str:
    """The whole report: a heading with the run's settings, a section per segment run, and
    ``not_run`` (segments an interruption left out) listed; an ``interrupted`` run is marked so
    at the top."""
    head = f"# plan-compare --segment all: {trials} tasks per segment, seed {seed}, timing {timing}\n"
    if interrupted:
        head += "\n**This run was interrupted**: the report is incomplete (see the marked sections).\n"
    sections = [segment_section(o) for o in outcomes]
    if not_run:
        sections.append(f"## Not run\n\nSegment(s) {', '.join(map(str, not_run))}: the run was interrupted before them.\n")
    return "\n".join([head, *sections])


def run_summary(run: SegmentRun) -> tuple[list[str], list[str]]:
    """The report of one segment's run (:class:`SegmentRun`): the
    lines for stdout (settings, table, common-task medians, the record files) and for stderr
    (why it was refused, an interruption, records that could not be written)."""
    if run.error:
        return [], [f"error: {run.error}"]
    c = run.comparison
    if c is None:
        return [], [run.note]
    out = [
        f"segment {run.segment}: {len(c.tasks)} frozen test tasks, seed {c.seed}, time limit {c.time_limit:g} s, "
        f"simplify {'on' if c.simplify else 'off'}, timing {c.timing}, {c.wall_time:.1f} s in all",
        format_table(summarize(c), c.unavailable),
        format_common_medians(common_task_medians(c)),
    ]
    if run.write_error is not None:
        e = run.write_error
        return out, [
            f"error: the records could not be written to {run.out} ({type(e).__name__}: {e}); the table above is complete, "
            f"and the files that were in {run.out} before are as they were. Free space (or choose another --out) and run again."
        ]
    files = run.files
    out.append(f"records: {files['csv']}, {files['json']}, {files['sqlite']} (OMPL benchmark layout)")
    err = []
    if c.interrupted:
        done = len(c.records)
        err.append(
            f"interrupted after {done} of {len(c.tasks) * len(c.planner_settings)} trials; the records of the {done} "
            f"finished trials are written above."
        )
    return out, err
