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
import math
import os
import sys

from planning.cli.options import MAX_AUDIT_CHAINS, MAX_WORKERS, add_model_dir_option, bounded_int_arg, ray_address_arg
from planning.errors import CellModelError, UnknownSegmentError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cell-regions", description=__doc__.splitlines()[0])
    p.add_argument("--segment", default="all", help="a move's number or name, or all (default all)")
    p.add_argument(
        "--certify-only",
        action="store_true",
        help="do not grow regions: certify the ones in the folder again (corners, then uniform points, fresh "
        "samples; a region is cut until a whole round is free)",
    )
    p.add_argument(
        "--audit",
        type=bounded_int_arg(1, MAX_AUDIT_CHAINS, "chains"),
        default=None,
        metavar="CHAINS",
        help="do not grow or certify: sample CHAINS chains of 1000 points in every region in the folder and "
        "report the colliding ones (exit 1 if any collide)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the --audit samples (default 0)")
    p.add_argument(
        "--max-regions", type=int, default=None, help="stop growing once the segment holds this many regions (run again to go on)"
    )
    p.add_argument("--time-budget", type=float, default=None, help="stop growing after this many seconds per segment (run again to go on)")
    p.add_argument("--restart", action="store_true", help="grow the regions afresh, even where a growth is complete or under way")
    p.add_argument(
        "--domain-radius",
        type=float,
        default=None,
        metavar="RAD",
        help="bound each region to the box of +-RAD rad about its seed (faster growth and certification on arms "
        "of 7 joints; default: the joint limits alone, or a resumed growth's own)",
    )
    p.add_argument(
        "--workers",
        type=bounded_int_arg(1, MAX_WORKERS, "workers"),
        default=1,
        help="seeds grown side by side on a local Ray (loopback only), each worker with its own cell on one thread "
        "(default 1: in this process, its checks on every core); the regions equal a serial growth's",
    )
    p.add_argument(
        "--address",
        type=ray_address_arg,
        default=None,
        help="grow the seeds on this running Ray cluster (host:port, ray://..., auto; default the RAY_ADDRESS "
        "variable's): one worker per CPU it has, each with the same cell folder (see docs/cluster.md)",
    )
    add_model_dir_option(p)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.audit is not None and args.certify_only:
        parser.error("--audit and --certify-only do not go together: audit the regions after certifying them")
    if args.seed < 0:
        parser.error(f"--seed must be >= 0, got {args.seed}")
    if args.max_regions is not None and args.max_regions < 1:
        parser.error(f"--max-regions must be at least 1, got {args.max_regions}")
    if args.time_budget is not None and not args.time_budget > 0:
        parser.error(f"--time-budget must be a positive number of seconds, got {args.time_budget}")
    if args.domain_radius is not None and not (math.isfinite(args.domain_radius) and args.domain_radius > 0):
        parser.error(f"--domain-radius must be a positive angle in rad, got {args.domain_radius}")
    address = args.address
    if address is None and os.environ.get("RAY_ADDRESS"):
        try:
            address = ray_address_arg(os.environ["RAY_ADDRESS"])
        except argparse.ArgumentTypeError as exc:
            parser.error(f"RAY_ADDRESS: {exc}")
    if args.workers > 1 or address:
        from planning.compare.backends import ray_installed

        if not ray_installed():
            parser.error("--workers > 1 and --address grow the seeds on Ray, which is not installed: pip install '.[cluster]'")
    from planning.cell import TextileCell
    from planning.files import OutputError, RunFolder, check_writable_dir
    from planning.fingerprint import StaleArtifactError, stored_fingerprint
    from planning.interrupts import EXIT_INTERRUPTED, interruptible
    from planning.region_growth import grow_regions
    from planning.regions import (
        AUDIT_CHAIN_POINTS,
        RegionFileError,
        audit_regions,
        certify_regions,
        domain_words,
        frozen_set_coverage,
        load_growth,
        load_regions,
        regions_path,
        save_regions,
    )

    try:
        cell = TextileCell(args.models)
        moves = cell.config.moves
        segments = [m.number for m in moves] if str(args.segment).lower() == "all" else [cell.config.move(args.segment).number]
    except (CellModelError, FileNotFoundError, UnknownSegmentError) as exc:
        print(f"cell-regions: {exc}", file=sys.stderr)
        return 2
    lock = None
    if args.audit is None:  # growing or certifying writes region files: the folder is checked and held first
        folder = regions_path(segments[0], cell.config.model_dir).parent
        try:
            check_writable_dir(folder, what="regions folder")
            lock = RunFolder(folder).acquire()  # a second growth on this folder is refused while this one runs
        except OutputError as exc:
            print(f"cell-regions: error: {exc} (copy the cell folder somewhere writable)", file=sys.stderr)
            return 2
    try:
        any_colliding = False
        for seg in segments:
            if args.audit is not None or args.certify_only:
                try:
                    regions = load_regions(seg, cell.config.model_dir, fingerprint=cell.fingerprint)
                except (FileNotFoundError, RegionFileError, StaleArtifactError) as exc:
                    print(f"cell-regions: error: {exc}", file=sys.stderr)
                    return 2
            if args.audit is not None:
                colliding = audit_regions(cell, seg, regions, chains=args.audit, seed=args.seed)
                points = len(regions) * args.audit * AUDIT_CHAIN_POINTS
                listed = ", ".join(f"{name}: {n}" for name, n in colliding.items()) or "none"
                print(f"segment {int(seg)}: {len(regions)} regions, {points:,} points sampled, colliding: {listed}")
                any_colliding |= bool(colliding)
                continue
            if args.certify_only:
                path = regions_path(seg, cell.config.model_dir)

                def certified(done: int, total: int, seg=seg) -> None:
                    print(f"  segment {int(seg)}: region {done}/{total} certified", file=sys.stderr, flush=True)

                regions = certify_regions(cell, seg, regions, seed=10_000, progress=certified)
                save_regions(regions, path, fingerprint=cell.fingerprint)
                starts, goals = frozen_set_coverage(cell, seg, regions)
                print(
                    f"segment {int(seg)}: {len(regions)} regions certified again; test set inside them: {100 * starts:.1f} % of "
                    f"starts, {100 * goals:.1f} % of goals; {path}"
                )
                continue

            out = regions_path(seg, cell.config.model_dir)
            resume = None if args.restart else load_growth(seg, cell.config.model_dir, fingerprint=cell.fingerprint)
            if resume is None and not args.restart and out.is_file() and stored_fingerprint(out) == cell.fingerprint:
                print(f"segment {int(seg)}: its regions are complete ({out}); --restart grows them afresh")
                continue
            radius = args.domain_radius
            if resume is not None:
                if radius is not None and radius != resume.domain_radius:
                    print(
                        f"cell-regions: error: segment {int(seg)}'s growth under way bounds its regions to "
                        f"{domain_words(resume.domain_radius)}"
                        f", not +-{radius:g} rad: leave --domain-radius out to resume it, or add --restart to grow afresh.",
                        file=sys.stderr,
                    )
                    return 2
                radius = resume.domain_radius
                print(
                    f"segment {int(seg)}: resuming the growth at seed {resume.next_seed}/{resume.seeds} with {len(resume.regions)} regions",
                    file=sys.stderr,
                )

            def progress(done: int, total: int, seg=seg) -> None:
                print(f"  segment {int(seg)}: seed {done}/{total}", file=sys.stderr, flush=True)

            def rounds(index: int, round_: int, seg=seg) -> None:
                print(f"  segment {int(seg)}: seed {index + 1}: certification round {round_ + 1}", file=sys.stderr, flush=True)

            def save(state, out=out) -> None:
                save_regions(state.regions, out, fingerprint=cell.fingerprint, growth=state)

            try:
                with interruptible():
                    found = grow_regions(
                        cell,
                        seg,
                        progress=progress,
                        max_regions=args.max_regions,
                        time_budget=args.time_budget,
                        resume=resume,
                        on_region=save,
                        domain_radius=radius,
                        workers=args.workers,
                        address=address,
                        on_round=rounds,
                    )
            except KeyboardInterrupt:
                print(
                    f"cell-regions: interrupted; the regions certified so far are saved in {out}: run the same command again to go on.",
                    file=sys.stderr,
                )
                return EXIT_INTERRUPTED
            save(found)
            state = "complete" if found.complete else f"stopped at seed {found.next_seed}/{found.seeds}: run again to go on"
            starts, goals = frozen_set_coverage(cell, seg, found.regions) if found.regions else (0.0, 0.0)
            print(
                f"segment {int(seg)}: {len(found.regions)} regions in {found.seconds:.0f} s ({found.skipped_seeds} seeds already "
                f"covered, in collision or not certified), {state}; test set inside them: {100 * starts:.1f} % of starts, "
                f"{100 * goals:.1f} % of goals; {out}"
            )
        return 1 if any_colliding else 0
    except KeyboardInterrupt:  # an audit or a certification: nothing of it was saved
        print("cell-regions: interrupted; the region files are as they were before this run.", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        print(f"cell-regions: error: cannot write the regions: {exc}", file=sys.stderr)
        return 2
    except StaleArtifactError as exc:  # e.g. the growth's seeds avoid the cell's test sets: they must be its own
        print(f"cell-regions: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if lock is not None:
            lock.release()


if __name__ == "__main__":
    sys.exit(main())
