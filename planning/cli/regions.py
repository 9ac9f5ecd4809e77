"""``cell-regions``: grow the collision-free convex regions the ``gcs`` planner reads.

Writes ``models/regions/segment_N.yaml`` (or under ``--models``) and prints each segment's
regions, the time they took and their coverage of the frozen test set (starts and goals
inside their union). ``plan-compare`` never computes regions; run this after changing the
cell's models.
"""

from __future__ import annotations

import argparse
import sys

from planning.cli.options import add_model_dir_option
from planning.errors import CellModelError, UnknownSegmentError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cell-regions", description=__doc__.splitlines()[0])
    p.add_argument("--segment", default="all", help="1, 2, 3 or all (default all)")
    p.add_argument("--certify-only", action="store_true",
                   help="do not grow regions: certify the ones in the folder again (fresh samples; a region is shrunk until they are free)")
    add_model_dir_option(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from planning.cell import TextileCell
    from planning.regions import certify_regions, frozen_set_coverage, grow_regions, load_regions, regions_path, save_regions
    from planning.tasks import Segment

    try:
        segments = list(Segment) if str(args.segment).lower() == "all" else [Segment.parse(args.segment)]
    except (UnknownSegmentError, ValueError) as exc:
        print(f"cell-regions: {exc}", file=sys.stderr)
        return 2
    try:
        cell = TextileCell(args.models)
    except (CellModelError, FileNotFoundError) as exc:
        print(f"cell-regions: {exc}", file=sys.stderr)
        return 2
    for seg in segments:
        if args.certify_only:
            path = regions_path(seg, cell.config.model_dir)
            regions = certify_regions(cell, seg, load_regions(seg, cell.config.model_dir), seed=10_000)
            save_regions(regions, path)
            starts, goals = frozen_set_coverage(cell, seg, regions)
            print(f"segment {int(seg)}: {len(regions)} regions certified again; test set inside them: {100 * starts:.1f} % of "
                  f"starts, {100 * goals:.1f} % of goals; {path}")
            continue

        def progress(done: int, total: int) -> None:
            print(f"  segment {int(seg)}: seed {done}/{total}", file=sys.stderr, flush=True)

        found = grow_regions(cell, seg, progress=progress)
        path = regions_path(seg, cell.config.model_dir)
        save_regions(found.regions, path)
        starts, goals = frozen_set_coverage(cell, seg, found.regions)
        print(f"segment {int(seg)}: {len(found.regions)} regions in {found.seconds:.0f} s ({found.skipped_seeds} seeds already "
              f"covered or in collision); test set inside them: {100 * starts:.1f} % of starts, {100 * goals:.1f} % of goals; {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
