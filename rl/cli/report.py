"""``rl-report``: the paper's Table 4 and Table 5 layouts and the learning curves from a sweep."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="rl-report", description=__doc__.splitlines()[0])
    p.add_argument("sweep", type=Path, help="the sweep folder (rl-sweep --out)")
    p.add_argument("--out", type=Path, default=None, help="where the tables and figures go (default <sweep>/report)")
    p.add_argument("--window", type=int, default=250, help="episodes per training-success window (paper: 250)")
    args = p.parse_args(argv)
    from rl.report import write_report

    if args.window < 1:
        print("rl-report: error: --window must be at least 1.", file=sys.stderr)
        return 2
    try:
        written = write_report(args.sweep, args.out or args.sweep / "report", window=args.window)
    except FileNotFoundError as exc:
        print(f"rl-report: error: {exc}", file=sys.stderr)
        return 2
    print(written["report"].read_text())
    for key, path in written.items():
        print(f"{key}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
