"""``plan-compare``: every planner on the same tasks of one segment, measured the same way.

Prints one row per planner, writes the per-trial records (CSV, JSON, and an SQLite database
in OMPL's benchmark layout) under ``--out``, and optionally a Meshcat replay (``--html``).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from pathlib import Path

from planning.cli.options import add_meshcat_options, path_arg
from planning.errors import CellModelError, UnknownSegmentError

#: Worker processes by default: one per core, at most 4 (each loads its own cell and policies).
DEFAULT_WORKERS = max(1, min(4, os.cpu_count() or 1))

#: Shipped defaults: sized so that the whole default run takes well under 2 minutes on 2 cores.
#: Planners stop on their collision-check budgets (machine-independent); the time limit is a
#: safety net that should never bind.
DEFAULT_TRIALS = 20
DEFAULT_TIME_LIMIT = 5.0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="plan-compare", description=__doc__.splitlines()[0])
    p.add_argument("--segment", default="2", help="1 (A->B), 2 (B->C, bobbin held), 3 (C->A) or all (the three, one report); default 2")
    p.add_argument("--planners", default=None, help="comma-separated planner names (default: all registered; see --list-planners)")
    p.add_argument("--trials", type=int, default=DEFAULT_TRIALS, help=f"tasks from the frozen test set (default {DEFAULT_TRIALS})")
    p.add_argument("--seed", type=int, default=0, help="fixes the tasks chosen and every planner's randomness (default 0)")
    p.add_argument(
        "--time-limit",
        type=float,
        default=DEFAULT_TIME_LIMIT,
        help=f"wall-clock safety net per plan, s (default {DEFAULT_TIME_LIMIT}; planners stop on their check budgets first)",
    )
    p.add_argument(
        "--simplify",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="shortcut every planner's path with the same shortcutter before timing (default on); raw and shortcut lengths are both recorded",
    )
    p.add_argument(
        "--timing",
        choices=("toppra", "ruckig"),
        default="toppra",
        help="toppra: time-optimal (default); ruckig: TOPP-RA, then jerk-limited smoothing with Ruckig within "
        "cell.yaml's jerk_limits, re-checked the same way",
    )
    p.add_argument(
        "--out",
        type=path_arg,
        default=None,
        help="folder for trials.csv, trials.json, benchmark.db (default: a new runs/plan-compare/segment-N-seed-S/<date-time>)",
    )
    p.add_argument("--overwrite", action="store_true", help="allow replacing the results already in --out")
    p.add_argument(
        "--html",
        type=path_arg,
        default=None,
        help="also write a Meshcat replay of one task, every planner that solved it, to this HTML file",
    )
    p.add_argument("--meshcat", action="store_true", help="serve the replay live in Meshcat (prints the URL; Ctrl-C ends)")
    add_meshcat_options(p)
    p.add_argument(
        "--register",
        action="append",
        default=[],
        metavar="NAME=MODULE:CLASS",
        help="register a planner of your own for this run (repeatable)",
    )
    p.add_argument("--list-planners", action="store_true", help="list the registered planners and exit")
    p.add_argument(
        "--workers",
        type=int,
        default=DEFAULT_WORKERS,
        help=f"worker processes for the trials, each with its own cell (default {DEFAULT_WORKERS}: this machine's "
        "cores, at most 4; 1 runs them in this process); records equal a serial run's",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _error(msg: str) -> int:
    print(f"plan-compare: error: {msg}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from planning.interrupts import EXIT_INTERRUPTED, interruptible

    try:
        with interruptible():
            return _main(args)
    except KeyboardInterrupt:  # after the records were written (printing, the replay): they stay
        print("plan-compare: interrupted; the records already written are kept.", file=sys.stderr)
        return EXIT_INTERRUPTED


def _main(args) -> int:
    from planning.planners.registry import available_planners, planner_entry, register_planner
    from planning.tasks import Segment

    for spec in args.register:
        name, sep, target = spec.partition("=")
        if not sep or not name:
            return _error(f"--register expects NAME=MODULE:CLASS, got {spec!r}.")
        try:
            register_planner(name, target)
        except ValueError as exc:
            return _error(str(exc))
    if args.list_planners:
        names = available_planners()
        width = max(len(n) for n in names)
        for name in names:
            print(f"{name:{width}s}  {planner_entry(name).description}")
        return 0
    every = str(args.segment).strip().lower() == "all"
    try:
        segment = Segment.B_TO_C if every else Segment.parse(args.segment)
    except UnknownSegmentError as exc:
        return _error(f"{exc} Or 'all' for the three in one run.")
    if every and (args.html is not None or args.meshcat):
        return _error("--html and --meshcat replay one segment: give --segment 1, 2 or 3 with them.")
    names = [n.strip() for n in args.planners.split(",") if n.strip()] if args.planners is not None else available_planners()
    if not names:
        return _error(
            f"--planners {args.planners!r} names no planner; give comma-separated names, e.g. rrtconnect,spline "
            f"(or leave --planners out for all)."
        )
    unknown = [n for n in names if n not in available_planners()]
    if unknown:
        return _error(f"unknown planner(s) {', '.join(unknown)}; valid planners: {', '.join(available_planners())}.")
    from planning.compare.harness import check_planner_names

    try:
        check_planner_names(names)
    except ValueError as exc:
        return _error(f"--planners: {exc}")

    from planning.compare import ComparisonSettings, SettingsError

    try:
        ComparisonSettings(args.trials, args.seed, args.time_limit, args.simplify, args.timing, args.workers)
    except SettingsError as exc:
        return _error(f"--{exc.field.replace('_', '-')} {exc.requirement}")
    if every:
        return _compare_all_segments(args, names)
    return _compare_segment(args, names, segment, args.out or default_out(int(segment), args.seed))[0]


def _compare_all_segments(args, names: list[str]) -> int:
    """Segments 1, 2 and 3 in one run: ``OUT/segment-N/`` each, and ``OUT/report.md`` with the
    three tables, the common-task medians and a plot per segment. An interrupted run's report
    says which segment was cut short and which were not run."""
    from planning.compare import common_task_medians, format_common_medians, format_table, summarize
    from planning.files import OutputError, check_writable_dir, write_atomic
    from planning.interrupts import EXIT_INTERRUPTED
    from planning.tasks import Segment

    root = args.out or default_out("all", args.seed)
    try:
        check_writable_dir(root, what="--out folder")
    except OutputError as exc:
        return _error(str(exc))
    sections, code = [], 0
    segments = list(Segment)
    status = "complete"
    for i, seg in enumerate(segments):
        rc, comparison = _compare_segment(args, names, seg, root / f"segment-{int(seg)}")
        code = code or rc
        if comparison is None or not comparison.records:
            sections.append(f"## Segment {int(seg)}\n\nnot run (exit status {rc}).\n")
        else:
            from planning.plots import plot_comparison

            png = plot_comparison(comparison.records, root / f"segment-{int(seg)}.png", title=f"segment {int(seg)}")
            table = format_table(summarize(comparison), comparison.unavailable)
            cut = ""
            if comparison.interrupted:
                total = len(comparison.tasks) * len(comparison.settings)
                cut = (
                    f"**Cut short**: interrupted after {len(comparison.records)} of {total} trials; the table covers "
                    f"the finished trials only.\n\n"
                )
            sections.append(
                f"## Segment {int(seg)}\n\n{cut}```\n{table}\n\n{format_common_medians(common_task_medians(comparison))}\n```\n\n"
                f"![segment {int(seg)}]({png.name})\n"
            )
        if rc == EXIT_INTERRUPTED:
            rest = [int(s) for s in segments[i + 1 :]]
            status = "interrupted"
            if rest:
                sections.append(f"## Not run\n\nSegment(s) {', '.join(map(str, rest))}: the run was interrupted before them.\n")
            break
    head = f"# plan-compare --segment all: {args.trials} tasks per segment, seed {args.seed}, timing {args.timing}\n"
    if status == "interrupted":
        head += "\n**This run was interrupted**: the report is incomplete (see the marked sections).\n"
    write_atomic(root / "report.md", "\n".join([head, *sections]))
    print(f"report: {root / 'report.md'}" + (" (incomplete: interrupted)" if status == "interrupted" else ""))
    return code


def _compare_segment(args, names: list[str], segment, out: Path):
    """One segment's comparison into ``out``: (exit status, the comparison or None)."""
    import sqlite3

    from planning.compare import (
        ResultWriter,
        common_task_medians,
        existing_results,
        format_common_medians,
        format_table,
        replay_items,
        run_comparison,
        summarize,
    )
    from planning.files import OutputError, RunFolder, check_writable_dir, check_writable_file
    from planning.interrupts import EXIT_INTERRUPTED, interruptible

    # Outputs are checked before any work, so nothing is computed that cannot be written.
    try:
        check_writable_dir(out, what="--out folder")
        if args.html is not None:
            check_writable_file(args.html, what="--html file")
        old = existing_results(out)
        if old and not args.overwrite:
            return _error(
                f"{out} already holds results ({', '.join(p.name for p in old)}); give another --out, or --overwrite to replace them."
            ), None
        lock = RunFolder(out).acquire()
    except OutputError as exc:
        return _error(str(exc)), None

    from planning.cell import TextileCell

    writer = ResultWriter(out)
    write_error = None
    try:
        with interruptible():
            meshcat = None
            if args.html is not None or args.meshcat:
                from planning.viz import start_meshcat

                meshcat = start_meshcat(args.host, args.port)
            cell = TextileCell(meshcat=meshcat)
            comparison = run_comparison(
                cell,
                names,
                segment=segment,
                trials=args.trials,
                seed=args.seed,
                time_limit=args.time_limit,
                simplify=args.simplify,
                progress=not args.no_progress,
                on_record=writer.append,
                workers=args.workers,
                timing=args.timing,
            )
            rows = summarize(comparison)
            if not comparison.records:
                writer.discard()
                if comparison.interrupted:
                    print("plan-compare: interrupted before any trial finished; nothing written.", file=sys.stderr)
                    return EXIT_INTERRUPTED, None
                return _error(
                    "no planner could run, nothing written: " + "; ".join(f"{k}: {v}" for k, v in comparison.unavailable.items())
                ), None
            try:
                paths = writer.finish(comparison)
            except (OSError, sqlite3.Error) as exc:
                write_error = exc
    except KeyboardInterrupt:
        writer.discard()
        print("plan-compare: interrupted before the comparison started; nothing written.", file=sys.stderr)
        return EXIT_INTERRUPTED, None
    except (CellModelError, ValueError, FileNotFoundError, RuntimeError) as exc:
        writer.discard()
        return _error(str(exc)), None
    finally:
        lock.release()
        if out != args.out and not existing_results(out):
            with contextlib.suppress(OSError):
                out.rmdir()  # the run's own new folder, left empty: nothing to keep
    done = len(comparison.records)
    print(
        f"segment {int(segment)}: {len(comparison.tasks)} frozen test tasks, seed {args.seed}, "
        f"time limit {args.time_limit:g} s, simplify {'on' if args.simplify else 'off'}, timing {args.timing}, "
        f"{comparison.wall_time:.1f} s in all"
    )
    print(format_table(rows, comparison.unavailable))
    print(format_common_medians(common_task_medians(comparison)))
    if write_error is not None:
        print(
            f"plan-compare: error: the records could not be written to {out} ({type(write_error).__name__}: {write_error}); "
            f"the table above is complete, and the files that were in {out} before are as they were. Free space "
            f"(or choose another --out) and run again.",
            file=sys.stderr,
        )
        return 1, comparison
    print(f"records: {paths['csv']}, {paths['json']}, {paths['sqlite']} (OMPL benchmark layout)")
    if comparison.interrupted:
        print(
            f"plan-compare: interrupted after {done} of {len(comparison.tasks) * len(comparison.settings)} trials; "
            f"the records of the {done} finished trials are written above.",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED, comparison
    if meshcat is not None:
        from planning.viz import REPLAY_CAMERA, record_replay, set_overview_camera

        items = replay_items(comparison)
        if items:
            set_overview_camera(meshcat, REPLAY_CAMERA)
            record_replay(cell, items)
            what = f"replay of {items[0][1].task_id} ({', '.join(i[0] for i in items)})"
            if args.html is not None:
                from planning.files import write_atomic

                write_atomic(args.html, meshcat.StaticHtml())
                print(f"{what}: {args.html}")
            if args.meshcat:
                print(f"{what} served at {meshcat.web_url()}  (open Controls > Animation to play; Ctrl-C to stop)")
                _serve_until_interrupted()
        else:
            print("no successful trajectory to replay")
    return 0, comparison


def default_out(segment: int | str, seed: int) -> Path:
    """A new folder for one run's records: ``runs/plan-compare/segment-N-seed-S/<YYYYmmdd-HHMMSS>``
    (``segment-all-...`` for ``--segment all``; with ``-2``, ``-3``, ... if that exists), so a
    run never replaces another's results."""
    from datetime import datetime

    base = Path("runs") / "plan-compare" / f"segment-{segment}-seed-{seed}" / datetime.now().strftime("%Y%m%d-%H%M%S")
    out, k = base, 1
    while out.exists():
        k += 1
        out = base.with_name(f"{base.name}-{k}")
    return out


def _serve_until_interrupted() -> None:
    import time

    from planning.interrupts import interruptible

    try:
        with interruptible():
            while True:
                time.sleep(1.0)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    sys.exit(main())
