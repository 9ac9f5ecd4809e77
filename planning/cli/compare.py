"""``plan-compare``: every planner on the same tasks of one segment, measured the same way.

Prints one row per planner, writes the per-trial records (CSV, JSON, and an SQLite database
in OMPL's benchmark layout) under ``--out``, and optionally a Meshcat replay (``--html``).
"""

from __future__ import annotations

import argparse
import os
import sys

from planning.cli.meshcat_options import add_meshcat_options
from planning.cli.options import MAX_WORKERS, add_model_dir_option, bounded_int_arg, path_arg, ray_address_arg
from planning.errors import UnknownSegmentError

#: Worker processes by default: one per core, at most 4 (each loads its own cell and policies).
DEFAULT_WORKERS = max(1, min(4, os.cpu_count() or 1))

#: Shipped defaults: sized so that the whole default run takes well under 2 minutes on 2 cores.
#: Planners stop on their collision-check budgets (machine-independent); the time limit is a
#: safety net that should never bind.
DEFAULT_TRIALS = 20
DEFAULT_TIME_LIMIT = 5.0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="plan-compare", description=__doc__.splitlines()[0])
    p.add_argument(
        "--segment",
        default="2",
        help="the move (segment) to compare on: its number or name (the textile cell: 1 A->B, 2 B->C with the bobbin held, 3 C->A), or all (each, one report); default 2",
    )
    p.add_argument("--planners", default=None, help="comma-separated planner names (default: all registered; see --list-planners)")
    add_model_dir_option(p)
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
        "--resume",
        type=path_arg,
        default=None,
        metavar="OUT",
        help="continue the interrupted (or killed) run in OUT with its own settings (OUT/run.json): its finished trials "
        "are kept, the others run; the files end as an uninterrupted run's (timing columns aside). Other options "
        "that differ from the run's are refused (--workers, --no-progress may differ)",
    )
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
        type=bounded_int_arg(1, MAX_WORKERS, "workers"),
        default=DEFAULT_WORKERS,
        help=f"workers for the trials, each with its own cell: a local Ray's (a process pool's where Ray is not "
        f"installed; default {DEFAULT_WORKERS}: this machine's cores, at most 4; 1 runs them in this process); "
        "records equal a serial run's",
    )
    p.add_argument(
        "--address",
        type=ray_address_arg,
        default=None,
        help="run the trials on this running Ray cluster (host:port, ray://..., auto; default the RAY_ADDRESS "
        "variable's): one worker per CPU it has, each with the same models/ (see docs/cluster.md); without it, "
        "--workers > 1 starts a local Ray on loopback only (a process pool where Ray is not installed)",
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


#: The options a resumed run takes from its run.json (dest, run.json key).
_RESUMED = (
    ("segment", "segment"),
    ("planners", "planners"),
    ("trials", "trials"),
    ("seed", "seed"),
    ("time_limit", "time_limit"),
    ("simplify", "simplify"),
    ("timing", "timing"),
    ("models", "models"),
    ("register", "register"),
)


def _take_resumed_settings(args) -> str | None:
    """Set ``args`` from the run.json of ``args.resume``; an error message when an option given
    differs from the run's, or the folder holds no run."""
    from planning.compare.session import RunSpec, SessionError

    try:
        spec = RunSpec.read(args.resume).to_json()
    except SessionError as exc:
        return str(exc)
    defaults = build_parser().parse_args([])
    if args.out is not None and args.out != args.resume:
        return f"--out {args.out} differs from --resume {args.resume}: a resumed run writes into its own folder."
    if args.overwrite:
        return "--overwrite and --resume contradict each other: --resume keeps the finished trials."
    wanted = {"planners": lambda v: ",".join(v), "models": lambda v: v}
    for dest, key in _RESUMED:
        given, theirs = getattr(args, dest), spec[key]
        if dest == "planners" and given is not None:
            given = given.split(",")
        if dest == "models" and given is not None:
            given = str(given)
        if given != getattr(defaults, dest) and str(given) != str(theirs) and given != theirs:
            return f"--{dest.replace('_', '-')} {given} differs from the run's {theirs} ({args.resume}/run.json); leave it out to resume."
    for dest, key in _RESUMED:
        value = spec[key]
        setattr(args, dest, wanted[dest](value) if dest in wanted and value is not None else value)
    args.out = args.resume
    return None


def _main(args) -> int:
    from planning.cell_config import load_cell_config
    from planning.errors import CellModelError
    from planning.planners.registry import available_planners, planner_entry, planner_names, register_from_spec

    if args.resume is not None:
        problem = _take_resumed_settings(args)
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
    except UnknownSegmentError as exc:
        return _error(f"{exc} Or 'all' for every one in one run.")
    if every and (args.html is not None or args.meshcat):
        return _error("--html and --meshcat replay one segment: give a segment's number with them.")
    try:
        names = planner_names(args.planners)
    except ValueError as exc:
        return _error(f"--planners: {exc}")
    from planning.compare import ComparisonSettings, SettingsError

    if args.address is None and os.environ.get("RAY_ADDRESS"):
        try:
            args.address = ray_address_arg(os.environ["RAY_ADDRESS"])
        except argparse.ArgumentTypeError as exc:
            return _error(f"RAY_ADDRESS: {exc}")
    try:
        settings = ComparisonSettings(args.trials, args.seed, args.time_limit, args.simplify, args.timing, args.workers, args.address)
    except SettingsError as exc:
        return _error(f"--{exc.field.replace('_', '-')} {exc.requirement}")
    if every:
        return _compare_all_segments(args, names, settings)
    return _compare_segment(args, names, settings, segment)


def _compare_all_segments(args, names: list[str], settings) -> int:
    """Segments 1, 2 and 3 in one run (:func:`planning.compare.session.compare_all_segments`)."""
    from planning.compare.session import SessionError, compare_all_segments, default_out

    root = args.out or default_out("all", args.seed)
    try:
        done = compare_all_segments(
            names,
            settings,
            root,
            on_segment=lambda run: _print_segment(run),
            overwrite=args.overwrite,
            resume=args.resume is not None,
            register=tuple(args.register),
            remove_if_empty=True,
            model_dir=args.models,
            progress=not args.no_progress,
        )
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
        from planning.viz import start_meshcat

        meshcat = start_meshcat(args.host, args.port)
    try:
        run = compare_segment(
            names,
            segment,
            settings,
            out,
            overwrite=args.overwrite,
            remove_if_empty=args.out is None,
            model_dir=args.models,
            meshcat=meshcat,
            also_writes=(args.html,) if args.html is not None else (),
            progress=not args.no_progress,
            resume=args.resume is not None,
            register=tuple(args.register),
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
    if args.html is not None:
        from planning.files import write_atomic

        write_atomic(args.html, meshcat.StaticHtml())
        print(f"{what}: {args.html}")
    if args.meshcat:
        print(f"{what} served at {meshcat.web_url()}  (open Controls > Animation to play; Ctrl-C to stop)")
        from planning.viz import serve_until_interrupted

        serve_until_interrupted()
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
