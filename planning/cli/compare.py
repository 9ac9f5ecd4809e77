"""``plan-compare``: every planner on the same tasks of one segment, measured the same way.

Prints one row per planner, writes the per-trial records (CSV, JSON, and an SQLite database
in OMPL's benchmark layout) under ``--out``, and optionally a Meshcat replay (``--html``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from planning.errors import CellModelError, UnknownSegmentError

#: Shipped defaults: sized so that the whole default run takes well under 2 minutes on 2 cores.
DEFAULT_TRIALS = 20
DEFAULT_TIME_LIMIT = 0.5


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="plan-compare", description=__doc__.splitlines()[0])
    p.add_argument("--segment", default="2", help="1 (A->B), 2 (B->C, bobbin held) or 3 (C->A); default 2")
    p.add_argument("--planners", default=None, help="comma-separated planner names (default: all registered; see --list-planners)")
    p.add_argument("--trials", type=int, default=DEFAULT_TRIALS, help=f"tasks from the frozen test set (default {DEFAULT_TRIALS})")
    p.add_argument("--seed", type=int, default=0, help="fixes the tasks chosen and every planner's randomness (default 0)")
    p.add_argument("--time-limit", type=float, default=DEFAULT_TIME_LIMIT, help=f"seconds per plan (default {DEFAULT_TIME_LIMIT})")
    p.add_argument("--simplify", action=argparse.BooleanOptionalAction, default=True,
                   help="shortcut OMPL paths before timing (default on); the raw path's length is recorded too")
    p.add_argument("--out", type=Path, default=None, help="folder for trials.csv, trials.json, benchmark.db (default runs/plan-compare/segment-N-seed-S)")
    p.add_argument("--html", type=Path, default=None, help="also write a Meshcat replay of one task, every planner that solved it, to this HTML file")
    p.add_argument("--meshcat", action="store_true", help="serve the replay live in Meshcat (prints the URL; Ctrl-C ends)")
    p.add_argument("--register", action="append", default=[], metavar="NAME=MODULE:CLASS",
                   help="register a planner of your own for this run (repeatable)")
    p.add_argument("--list-planners", action="store_true", help="list the registered planners and exit")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _error(msg: str) -> int:
    print(f"plan-compare: error: {msg}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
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
        for name in available_planners():
            print(f"{name:12s} {planner_entry(name).description}")
        return 0
    try:
        segment = Segment.parse(args.segment)
    except UnknownSegmentError as exc:
        return _error(str(exc))
    names = [n.strip() for n in args.planners.split(",") if n.strip()] if args.planners else available_planners()
    unknown = [n for n in names if n not in available_planners()]
    if unknown:
        return _error(f"unknown planner(s) {', '.join(unknown)}; valid planners: {', '.join(available_planners())}.")
    if args.trials < 1:
        return _error(f"--trials must be at least 1, got {args.trials}.")
    if not args.time_limit > 0:
        return _error(f"--time-limit must be a positive number of seconds, got {args.time_limit}.")

    from planning.cell import TextileCell
    from planning.compare import format_table, run_comparison, summarize, write_results

    meshcat = None
    if args.html is not None or args.meshcat:
        from pydrake.geometry import Meshcat

        meshcat = Meshcat()
    try:
        cell = TextileCell(meshcat=meshcat)
        comparison = run_comparison(cell, names, segment=segment, trials=args.trials, seed=args.seed,
                                    time_limit=args.time_limit, simplify=args.simplify, progress=not args.no_progress)
    except (CellModelError, ValueError, FileNotFoundError) as exc:
        return _error(str(exc))
    rows = summarize(comparison)
    print(f"segment {int(segment)}: {len(comparison.tasks)} frozen test tasks, seed {args.seed}, "
          f"time limit {args.time_limit:g} s, simplify {'on' if args.simplify else 'off'}, "
          f"{comparison.wall_time:.1f} s in all")
    print(format_table(rows, comparison.unavailable))
    out = args.out or Path("runs") / "plan-compare" / f"segment-{int(segment)}-seed-{args.seed}"
    paths = write_results(comparison, out)
    print(f"records: {paths['csv']}, {paths['json']}, {paths['sqlite']} (OMPL benchmark layout)")
    if meshcat is not None:
        from planning.viz import REPLAY_CAMERA, record_replay, set_overview_camera

        items = replay_items(comparison)
        if items:
            set_overview_camera(meshcat, REPLAY_CAMERA)
            record_replay(cell, items)
            what = f"replay of {items[0][1].task_id} ({', '.join(i[0] for i in items)})"
            if args.html is not None:
                args.html.parent.mkdir(parents=True, exist_ok=True)
                args.html.write_text(meshcat.StaticHtml())
                print(f"{what}: {args.html}")
            if args.meshcat:
                print(f"{what} served at {meshcat.web_url()}  (open Controls > Animation to play; Ctrl-C to stop)")
                _serve_until_interrupted()
        else:
            print("no successful trajectory to replay")
    if not rows:
        return _error("no planner could run: " + "; ".join(f"{k}: {v}" for k, v in comparison.unavailable.items()))
    return 0


def _serve_until_interrupted() -> None:
    import time

    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass


def replay_items(comparison) -> list:
    """``(planner, task, trajectory)`` for the trial most planners solved, one per planner."""
    ok = [r for r in comparison.records if r.success]
    if not ok:
        return []
    counts: dict[int, int] = {}
    for r in ok:
        counts[r.trial] = counts.get(r.trial, 0) + 1
    trial = min(counts, key=lambda k: (-counts[k], k))
    task = comparison.tasks[trial]
    return [(r.planner, task, comparison.trajectories[(r.planner, trial)]) for r in ok if r.trial == trial]


if __name__ == "__main__":
    sys.exit(main())
