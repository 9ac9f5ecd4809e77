"""``rl-report``: the paper's Table 4 and Table 5 layouts and the learning curves from a sweep."""

from __future__ import annotations

import argparse
import sys

from planning.cli.options import path_arg


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="rl-report", description=__doc__.splitlines()[0])
    p.add_argument("sweep", type=path_arg, help="the sweep folder (rl-sweep --out)")
    p.add_argument("--out", type=path_arg, default=None, help="where the tables and figures go (default <sweep>/report)")
    p.add_argument("--window", type=int, default=250, help="episodes per training-success window (paper: 250)")
    args = p.parse_args(argv)
    from planning.files import OutputError, check_writable_dir
    from rl.report import ReportInputError, write_report

    if args.window < 1:
        print("rl-report: error: --window must be at least 1.", file=sys.stderr)
        return 2
    out = args.out or args.sweep / "report"
    try:
        if not args.sweep.is_dir():
            raise FileNotFoundError(f"{args.sweep} is not a folder: give the sweep folder (rl-sweep --out).")
        check_writable_dir(out, what="--out folder")
        written = write_report(args.sweep, out, window=args.window)
    except (FileNotFoundError, ReportInputError, OutputError) as exc:
        print(f"rl-report: error: {exc}", file=sys.stderr)
        return 2
    print(written["report"].read_text())
    for key, path in written.items():
        print(f"{key}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
