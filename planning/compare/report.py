"""The report of a ``--segment all`` run: one markdown page with each segment's table, its
common-task medians and its plot, saying which segment an interruption cut short and which it
left unrun. Plain text from :class:`planning.compare.records.Comparison` objects; the caller
writes it (``plan-compare`` into ``OUT/report.md``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from planning.compare.records import Comparison
from planning.compare.summary import common_task_medians, format_common_medians, format_table, summarize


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
