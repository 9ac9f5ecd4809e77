"""Per planner: median and p95 planning time, collision checks per plan, TOPP-RA ms per path.

Targets (issue 4, segment 2): RRTConnect median <= 10 ms, TOPP-RA <= 5 ms per path. Figures
are from one run on a shared machine: compare planners within the run.

    python benchmarks/bench_planning.py [--segment 2] [--trials 40] [--planners a,b]
"""

from __future__ import annotations

import argparse

import numpy as np

from planning.cell import TextileCell
from planning.compare import run_comparison


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segment", type=int, default=2)
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--time-limit", type=float, default=0.5)
    parser.add_argument("--planners", default="rrtconnect,rrt,prm,rrtstar,aorrtc,spline")
    args = parser.parse_args()
    cell = TextileCell()
    names = args.planners.split(",")
    comparison = run_comparison(cell, names, segment=args.segment, trials=args.trials, seed=0,
                                time_limit=args.time_limit, simplify=True, progress=False)
    print(f"segment {args.segment}, {args.trials} frozen test tasks, time limit {args.time_limit} s, simplify on")
    print(f"{'planner':12s} {'success':>8s} {'plan ms med':>12s} {'plan ms p95':>12s} {'checks/plan':>12s} {'TOPP-RA ms med':>15s} {'TOPP-RA ms p95':>15s}")
    for name in names:
        recs = [r for r in comparison.records if r.planner == name]
        if not recs:
            print(f"{name:12s} not run: {comparison.unavailable.get(name, '')}")
            continue
        pt = np.array([r.planning_time for r in recs]) * 1e3
        tt = np.array([r.timing_time for r in recs if np.isfinite(r.timing_time)]) * 1e3
        checks = np.median([r.collision_checks for r in recs])
        tmed = f"{np.median(tt):15.2f}" if tt.size else f"{'-':>15s}"
        tp95 = f"{np.percentile(tt, 95):15.2f}" if tt.size else f"{'-':>15s}"
        ok = np.mean([r.success for r in recs])
        print(f"{name:12s} {ok:8.0%} {np.median(pt):12.2f} {np.percentile(pt, 95):12.2f} {checks:12.0f} {tmed} {tp95}")


if __name__ == "__main__":
    main()
