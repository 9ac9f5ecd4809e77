"""``cell-import``: a cell folder made from another tool's planning problems.

``cell-import mbm`` imports MotionBenchMaker's problem sets (the ``vamp-planner==0.6.4`` source
archive ``make mbm-data`` fetched): the robot, one published move per problem set, each set's
problems its test set, so that ``plan-compare --models DIR --segment table_pick`` runs them."""

from __future__ import annotations

import argparse
import sys

from planning.cli.options import path_arg


def build_parser() -> argparse.ArgumentParser:
    from planning.imports.mbm import PROBLEM_SETS, ROBOTS, default_archive

    p = argparse.ArgumentParser(prog="cell-import", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="source", required=True)
    mbm = sub.add_parser("mbm", help="MotionBenchMaker's problem sets (Chamzas et al., RA-L 2022)")
    mbm.add_argument("--robot", required=True, choices=sorted(ROBOTS), help="the robot whose problem sets to import")
    mbm.add_argument("--out", required=True, type=path_arg, help="the new cell folder (must not exist, or be empty)")
    mbm.add_argument("--archive", type=path_arg, default=None, help=f"the source archive (default {default_archive()})")
    mbm.add_argument(
        "--sets", default=",".join(PROBLEM_SETS), help=f"problem sets, comma-separated (default all: {','.join(PROBLEM_SETS)})"
    )
    mbm.add_argument("--limit", type=int, default=None, help="keep only the first N problems of each set (a quick look)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from planning.errors import CellModelError
    from planning.imports.mbm import import_mbm

    if args.limit is not None and args.limit < 1:
        print(f"cell-import: error: --limit must be at least 1, got {args.limit}.", file=sys.stderr)
        return 2
    sets = tuple(s.strip() for s in args.sets.split(",") if s.strip())
    try:
        out = import_mbm(args.robot, args.out, archive=args.archive, sets=sets, limit=args.limit)
    except (CellModelError, OSError) as exc:
        print(f"cell-import: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"cell-import: wrote {out} ({len(sets)} problem sets of the {args.robot}); plan with `plan-compare --models {out} --segment {sets[0]}`"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
