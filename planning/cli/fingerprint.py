"""``cell-fingerprint``: a cell's fingerprint, and which of its artifacts were made for it.

Lists every test set, region file and policy in the cell folder as ``made for this cell``,
``made for another cell`` or ``no fingerprint`` (made before fingerprints existed). ``--stamp``
writes this cell's fingerprint into the artifacts that have none, without changing what they
hold: for artifacts you know were made for this very cell (the shipped ones were stamped so).
An artifact made for another cell is never restamped: remake it.
"""

from __future__ import annotations

import argparse
import sys

from planning.cli.options import add_model_dir_option


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cell-fingerprint", description=__doc__.splitlines()[0])
    add_model_dir_option(p)
    p.add_argument("--stamp", action="store_true", help="write the fingerprint into the artifacts that have none")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from planning.cell.fingerprint import artifact_status, stamp_artifact
    from planning.cell.model import Cell
    from planning.errors import CellModelError

    try:
        cell = Cell(args.models)  # a cell that cannot load has no fingerprint worth printing
        config, fingerprint = cell.config, cell.fingerprint
    except CellModelError as exc:
        print(f"cell-fingerprint: error: {exc}", file=sys.stderr)
        return 2
    print(f"cell {config.model_dir}: fingerprint {fingerprint}")
    stale = 0
    for path, found in artifact_status(config.model_dir):
        if found == fingerprint:
            state = "made for this cell"
        elif found:
            state, stale = f"made for another cell ({found}): remake it", stale + 1
        elif args.stamp:
            stamp_artifact(path, fingerprint)
            state = "stamped now"
        else:
            state, stale = "no fingerprint (stamp it with --stamp if it was made for this cell)", stale + 1
        print(f"  {path.relative_to(config.model_dir)}: {state}")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
