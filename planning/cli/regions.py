"""``cell-regions``: grow the collision-free convex regions the ``gcs`` planner reads.

Writes ``models/regions/segment_N.yaml`` (or under ``--models``) and prints each segment's
regions, the time they took and their coverage of the frozen test set (starts and goals
inside their union). ``plan-compare`` never computes regions; run this after changing the
cell's models. ``--certify-only`` certifies the regions in the folder again; ``--audit CHAINS``
samples them and lists the regions with a colliding point (exit code 1 if any). ``--workers N``
grows N seeds at once on a local Ray, ``--address`` on a cluster's workers: the same regions.
"""

from __future__ import annotations

import argparse
import sys

from planning.cli.options import (
    MAX_AUDIT_CHAINS,
    MAX_WORKERS,
    add_model_dir_option,
    address_or_environment,
    bounded_int_arg,
    positive_float_arg,
    ray_address_arg,
)
from planning.errors import CellModelError, UnknownMoveError

#: The options (flag, argparse keywords), in the order of ``--help``.
_OPTIONS: list[tuple[str, dict]] = [
    ("--segment", dict(default="all", help="a move's number or name, or all (default all)")),
    ("--certify-only", dict(action="store_true", help="do not grow regions: certify the ones in the folder again (corners, then "
                            "uniform points, fresh samples; a region is cut until a whole round is free)")),
    ("--audit", dict(type=bounded_int_arg(1, MAX_AUDIT_CHAINS, "chains"), metavar="CHAINS", help="do not grow or certify: sample "
                     "CHAINS chains of 1000 points in every region in the folder and report the colliding ones (exit 1 if any collide)")),
    ("--seed", dict(type=bounded_int_arg(0, 2**63 - 1, "seed"), default=0, help="seed of the --audit samples (default 0)")),
    ("--max-regions", dict(type=bounded_int_arg(1, 10**6, "regions"), help="stop growing once the segment holds this many regions (run again to go on)")),
    ("--time-budget", dict(type=positive_float_arg("s"), help="stop growing after this many seconds per segment (run again to go on)")),
    ("--restart", dict(action="store_true", help="grow the regions afresh, even where a growth is complete or under way")),
    ("--domain-radius", dict(type=positive_float_arg("rad"), metavar="RAD", help="bound each region to the box of +-RAD rad about its "
                             "seed (faster growth and certification on arms of 7 joints; default: the joint limits alone, or a resumed growth's own)")),
    ("--workers", dict(type=bounded_int_arg(1, MAX_WORKERS, "workers"), default=1, help="seeds grown side by side on a local Ray (loopback "
                       "only), each worker with its own cell on one thread (default 1: in this process, its checks on every core); the regions "
                       "equal a serial growth's")),
    ("--address", dict(type=ray_address_arg, help="grow the seeds on this running Ray cluster (host:port, ray://..., auto; default the "
                       "RAY_ADDRESS variable's): one worker per CPU it has, each with the same cell folder (see docs/cluster.md)")),
]  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cell-regions", description=__doc__.splitlines()[0])
    for flag, keywords in _OPTIONS:
        p.add_argument(flag, **keywords)
    add_model_dir_option(p)
    return p


def _checked(parser: argparse.ArgumentParser, argv: list[str] | None) -> argparse.Namespace:
    """The options, with the combinations and ranges argparse cannot check refused, and
    ``RAY_ADDRESS`` read as ``--address`` (the one place it is read)."""
    args = parser.parse_args(argv)
    if args.audit is not None and args.certify_only:
        parser.error("--audit and --certify-only do not go together: audit the regions after certifying them")
    try:
        args.address = address_or_environment(args.address)
    except argparse.ArgumentTypeError as exc:
        parser.error(str(exc))
    if args.workers > 1 or args.address:
        from planning.compare.backends import ray_installed

        if not ray_installed():
            parser.error("--workers > 1 and --address grow the seeds on Ray, which is not installed: pip install '.[cluster]'")
    return args


def _say(line: str) -> None:  # progress and notices go to stderr
    print(line, file=sys.stderr, flush=True)


def _run(cell, seg: int, args: argparse.Namespace) -> int:
    """One move: audit, certify again or grow; 0, or 1 for an audit that found a collision."""
    from planning.interrupts import interruptible
    from planning.regions.jobs import GrowthSettings, audit_move, certify_move, grow_move

    with interruptible():  # Ctrl-C and SIGTERM stop each job, even where SIGINT came in ignored (a background job)
        if args.audit is not None:
            audit = audit_move(cell, seg, chains=args.audit, seed=args.seed)
            print(audit.line())
            return 1 if audit.colliding else 0
        if args.certify_only:
            print(certify_move(cell, seg, progress=lambda done, n: _say(f"  segment {seg}: region {done}/{n} certified")).line())
            return 0
        settings = GrowthSettings(args.restart, args.domain_radius, args.max_regions, args.time_budget, args.workers, args.address)
        grown = grow_move(
            cell,
            seg,
            settings,
            notice=_say,
            progress=lambda done, n: _say(f"  segment {seg}: seed {done}/{n}"),
            on_round=lambda index, r: _say(f"  segment {seg}: seed {index + 1}: certification round {r + 1}"),
        )
    print(grown.line())
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _checked(build_parser(), argv)
    from planning.cell.fingerprint import StaleArtifactError
    from planning.cell.model import Cell
    from planning.files import OutputError, RunFolder, check_writable_dir
    from planning.interrupts import EXIT_INTERRUPTED
    from planning.regions.iris import RegionFileError, regions_path
    from planning.regions.jobs import GrowthRefused

    try:
        cell = Cell(args.models)
        segments = [m.number for m in cell.config.moves] if str(args.segment).lower() == "all" else [cell.config.move(args.segment).number]
    except (CellModelError, FileNotFoundError, UnknownMoveError) as exc:
        print(f"cell-regions: {exc}", file=sys.stderr)
        return 2
    lock, growing, folder = None, args.audit is None and not args.certify_only, regions_path(segments[0], cell.config.model_dir).parent
    if args.audit is None:  # growing or certifying writes region files: the folder is checked and held first
        try:
            check_writable_dir(folder, what="regions folder")
            lock = RunFolder(folder).acquire()  # a second growth on this folder is refused while this one runs
        except OutputError as exc:
            print(f"cell-regions: error: {exc} (copy the cell folder somewhere writable)", file=sys.stderr)
            return 2
    try:
        return max([_run(cell, int(seg), args) for seg in segments])  # every move, 1 if an audit found a collision
    except KeyboardInterrupt:
        if growing:
            print(
                f"cell-regions: interrupted; the regions certified so far are saved in {folder}: run the same command again to go on.",
                file=sys.stderr,
            )
        else:  # an audit or a certification: nothing of it was saved
            print("cell-regions: interrupted; the region files are as they were before this run.", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (FileNotFoundError, RegionFileError, StaleArtifactError, GrowthRefused) as exc:
        print(f"cell-regions: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"cell-regions: error: cannot write the regions: {exc}", file=sys.stderr)
        return 2
    finally:
        if lock is not None:
            lock.release()


if __name__ == "__main__":
    sys.exit(main())
