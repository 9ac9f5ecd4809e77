"""``plan-compare``: every planner on the same tasks of one segment, measured the same way. Prints
a row per planner, writes the per-trial records (CSV, JSON, SQLite in OMPL's benchmark layout)
under ``--out``, and a Meshcat replay with ``--html`` or ``--meshcat``."""

from __future__ import annotations

import argparse
import sys

from planning.cli.compare_options import build_parser, planner_options, take_resumed_settings
from planning.cli.options import address_or_environment
from planning.errors import UnknownMoveError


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
    from planning.cell.config import load_cell_config
    from planning.errors import CellModelError
    from planning.planners.registry import available_planners, planner_entry, planner_names, register_from_spec

    if args.resume is not None:
        problem = take_resumed_settings(args)
        if problem is not None:
            return _error(problem)
    try:
        for spec in args.register:
            register_from_spec(spec)
    except ValueError as exc:
        return _error(str(exc))
    if args.list_planners:
        width = max(len(n) for n in available_planners())
        for name in available_planners():
            print(f"{name:{width}s}  {planner_entry(name).description}")
        return 0
    every = str(args.segment).strip().lower() == "all"
    try:
        config = load_cell_config(args.models)
        segment = None if every else config.move(args.segment).number
    except CellModelError as exc:
        return _error(str(exc))
    except UnknownMoveError as exc:
        return _error(f"{exc} Or 'all' for every one in one run.")
    if every and (args.html is not None or args.meshcat):
        return _error("--html and --meshcat replay one segment: give a segment's number with them.")
    try:
        names = planner_names(args.planners)
    except ValueError as exc:
        return _error(f"--planners: {exc}")
    from planning.compare import ComparisonSettings, SettingsError

    try:
        args.address = address_or_environment(args.address)
    except argparse.ArgumentTypeError as exc:
        return _error(str(exc))
    try:
        options = planner_options(args.planner_option)
    except ValueError as exc:
        return _error(str(exc))
    try:
        settings = ComparisonSettings.from_json(vars(args) | {"planner_options": options}, workers=args.workers, address=args.address)
    except SettingsError as exc:
        return _error(f"--{exc.field.replace('_', '-')} {exc.requirement}")
    if every:
        return _compare_all_segments(args, names, settings)
    return _compare_segment(args, names, settings, segment)


def _session_options(args) -> dict:
    """The session's keywords the two kinds of run share."""
    return dict(
        overwrite=args.overwrite,
        resume=args.resume is not None,
        register=tuple(args.register),
        model_dir=args.models,
        progress=not args.no_progress,
    )


def _compare_all_segments(args, names: list[str], settings) -> int:
    """Segments 1, 2 and 3 in one run (:func:`planning.compare.session.compare_all_segments`)."""
    from planning.compare.session import SessionError, compare_all_segments, default_out

    root = args.out or default_out("all", args.seed)
    try:
        done = compare_all_segments(names, settings, root, on_segment=_print_segment, remove_if_empty=True, **_session_options(args))
    except SessionError as exc:
        return _error(str(exc))
    print(f"report: {done.report}" + (" (incomplete: interrupted)" if done.interrupted else ""))
    return done.exit_status


def _compare_segment(args, names: list[str], settings, segment) -> int:
    """One segment (:func:`planning.compare.session.compare_segment`), its table, its replay."""
    from planning.compare.session import SessionError, compare_segment, default_out, record_replay_of

    out = args.out or default_out(int(segment), args.seed)
    meshcat = None
    if args.html is not None or args.meshcat:
        from planning.cell.viz import start_meshcat

        meshcat = start_meshcat(args.host, args.port)
    also = (args.html,) if args.html is not None else ()
    try:
        run = compare_segment(
            names, segment, settings, out, remove_if_empty=args.out is None, meshcat=meshcat, also_writes=also, **_session_options(args)
        )
    except SessionError as exc:
        return _error(str(exc))
    _print_segment(run)
    if run.exit_status or meshcat is None:
        return run.exit_status
    what = record_replay_of(run, meshcat)
    if what is None:
        print("no successful trajectory to replay")
        return 0
    from planning.cell.viz import deliver_replay

    deliver_replay(meshcat, what, html=args.html, serve=args.meshcat)
    return 0


def _print_segment(run) -> None:
    """What one segment's run did (:func:`planning.compare.report.run_summary`)."""
    from planning.compare.report import run_summary

    out, err = run_summary(run)
    for line in out:
        print(line)
    for line in err:
        print(f"plan-compare: {line}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
