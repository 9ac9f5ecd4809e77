"""Per planner and stage of the pipeline: median milliseconds for the goal's IK, planning,
shortcutting, timing (TOPP-RA and the dense re-check) and timing refinement, with success and
collision checks per plan.

Targets (issue 4, segment 2): RRT-Connect planning median <= 10 ms, timing <= 5 ms per path.
The goal IK is what the classical planners get for free from the task (its configuration was
solved when the test set was made): it is measured here by solving each goal pose again with
the same solver, in the task's bobbin state. Refinement is the time spent re-fitting paths
whose first timed trajectory failed the dense check (median over the trials that needed it).
Figures are from one run on a shared machine: compare planners within the run.

    python benchmarks/bench_planning.py [--segment 2] [--trials 40] [--planners a,b]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from planning.cell import TextileCell
from planning.compare import run_comparison
from planning.ik import solve_ik


def _ms(values) -> str:
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float) * 1e3
    return f"{np.median(v):9.2f}" if v.size else f"{'-':>9s}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segment", type=int, default=2)
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--time-limit", type=float, default=5.0)
    parser.add_argument("--planners", default="rrtconnect,rrt,prm,rrtstar,aorrtc,spline")
    args = parser.parse_args()
    cell = TextileCell()
    names = args.planners.split(",")
    comparison = run_comparison(cell, names, segment=args.segment, trials=args.trials, seed=0,
                                time_limit=args.time_limit, simplify=True, progress=False)
    ik_times = []
    for task in comparison.tasks:
        cell.set_bobbin(task.bobbin)
        t0 = time.perf_counter()
        solve_ik(cell, task.goal_pose, rng=0)
        ik_times.append(time.perf_counter() - t0)
    cell.remove_bobbin()
    print(f"segment {args.segment}, {args.trials} frozen test tasks, seed 0, shortcut on; median ms per trial")
    print(f"goal IK (numeric, once per task): {_ms(ik_times).strip()} ms")
    print(f"{'planner':12s} {'success':>8s} {'planning':>9s} {'p95':>9s} {'shortcut':>9s} {'timing':>9s} {'refine':>9s} "
          f"{'refined':>8s} {'checks':>8s}")
    for name in names:
        recs = [r for r in comparison.records if r.planner == name]
        if not recs:
            print(f"{name:12s} not run: {comparison.unavailable.get(name, '')}")
            continue
        pt = np.array([r.planning_time for r in recs]) * 1e3
        refined = [r for r in recs if r.timing_refinements]
        print(f"{name:12s} {np.mean([r.success for r in recs]):8.0%} {np.median(pt):9.2f} {np.percentile(pt, 95):9.2f} "
              f"{_ms([r.simplify_time for r in recs if r.found_path])} {_ms([r.timing_time for r in recs])} "
              f"{_ms([r.refinement_time for r in refined])} {len(refined):8d} {np.median([r.collision_checks for r in recs]):8.0f}")


if __name__ == "__main__":
    main()
