"""``cell-tasks``: the frozen test sets of a cell, made for it (its fingerprint stored in each).

Each segment's set is drawn from its fixed seed, so the same cell gives the same tasks; a set
is written atomically to ``<models>/test_sets/segment_N.json`` when all its tasks are drawn.
"""

from __future__ import annotations

import argparse
import sys

from planning.cli.options import add_model_dir_option


def build_parser() -> argparse.ArgumentParser:
    from planning.tasks import TEST_SET_SIZE

    p = argparse.ArgumentParser(prog="cell-tasks", description=__doc__.splitlines()[0])
    add_model_dir_option(p)
    p.add_argument("--segment", default="all", help="a move's number or name, or all (default all)")
    p.add_argument("--tasks", type=int, default=TEST_SET_SIZE, help=f"tasks per segment (default {TEST_SET_SIZE})")
    p.add_argument("--seed", type=int, default=None, help="the draw's seed (default: the segment's fixed test-set seed)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _error(msg: str) -> int:
    print(f"cell-tasks: error: {msg}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from planning.cell.model import Cell
    from planning.errors import CellModelError, UnknownMoveError
    from planning.interrupts import EXIT_INTERRUPTED, interruptible
    from planning.tasks import write_test_set

    if args.tasks < 1:
        return _error(f"--tasks must be at least 1, got {args.tasks}.")
    if args.seed is not None and args.seed < 0:
        return _error(f"--seed must be a whole number >= 0, got {args.seed}.")
    try:
        cell = Cell(args.models)
        moves = cell.config.moves
        segments = [m.number for m in moves] if str(args.segment).lower() == "all" else [cell.config.move(args.segment).number]
    except (UnknownMoveError, CellModelError) as exc:
        return _error(str(exc))
    from planning.files import OutputError, check_writable_dir

    try:
        check_writable_dir(cell.config.test_set_dir, what="test-set folder")
    except OutputError as exc:
        return _error(f"{exc} (copy the cell folder somewhere writable)")
    try:
        with interruptible():
            for seg in segments:
                path = write_test_set(cell, seg, n=args.tasks, seed=args.seed, progress=not args.no_progress)
                print(f"segment {int(seg)}: {args.tasks} tasks for cell {cell.fingerprint}: {path}")
    except KeyboardInterrupt:
        print("cell-tasks: interrupted; the sets written before are complete, the one being drawn was not written.", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (RuntimeError, CellModelError) as exc:  # no reachable task in the draws; an endpoint in collision
        return _error(str(exc))
    except OSError as exc:  # a read-only cell folder, a full disk
        return _error(f"cannot write the test set: {exc}. Make {cell.config.test_set_dir} writable, or copy the cell folder.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
