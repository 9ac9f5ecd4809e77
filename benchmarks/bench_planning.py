"""Per planner and stage of the pipeline: median milliseconds for the goal's IK, planning,
shortcutting, timing (TOPP-RA), the certificate (and its distance queries), the dense sampled
cross-check, timing refinement and the total, with success and collision checks per plan, and
the post-processing / planning ratio (shortcut + timing + certificate over planning, the
median of the per-trial ratios); then the wall time of one 100-trial comparison of every
registered planner (``--parallel-planners``) serially, on a process pool and on a local Ray of two workers (issue 26: Ray <= 0.6x serial and no slower
than the pool).

Targets (issue 25, segment 2, rrtconnect): post-processing / planning <= 1.0, and the
certificate no slower than the dense check beside it.

Targets (issue 4, segment 2): RRT-Connect planning median <= 10 ms, timing <= 5 ms per path.
The goal IK is what the classical planners get from the task (its configuration was solved
when the test set was made): the harness measures it by solving each goal pose again with the
same solver (``planning.compare.goal_ik_time``) and charges it to the planners that plan to it. Refinement is the time spent re-fitting paths
whose first timed trajectory was not certified or left the position limits (median over the trials that needed it).
Figures are from one run on a shared machine: compare planners within the run.

On an imported MotionBenchMaker cell (``cell-import mbm``), the table is the plan time per problem
and the pipeline's time per trial, printed beside VAMP's published anchor (its RRT-Connect's
median on MotionBenchMaker's Panda problems, 35 us on one Ryzen 9 7950X core: another machine,
another collision model; compare ratios, not the figures):

    python benchmarks/bench_planning.py --models cells/mbm-panda --segment table_pick --trials 100 \
        --planners rrtconnect,aorrtc --parallel-trials 0

    python benchmarks/bench_planning.py [--models DIR] [--segment 2] [--trials 40] [--planners a,b] [--workers 2]
        [--parallel-trials 100] [--parallel-planners all] [--no-table]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from planning.cell.model import Cell
from planning.cli.options import cell_folder_arg
from planning.compare import ComparisonSettings, compare_planners, run_comparison
from planning.planners.registry import planner_names

#: VAMP's published median planning time (us) of its RRT-Connect on MotionBenchMaker's Panda problems.
VAMP_ANCHOR_US = 35.0


def _ms(values) -> str:
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float) * 1e3
    return f"{np.median(v):9.2f}" if v.size else f"{'-':>9s}"


def _post_ratio(recs) -> float:
    """Median over the timed trials of (shortcut + timing + certificate) / planning."""
    ratios = [
        (r.simplify_time + r.timing_time + r.certificate_time) / r.planning_time
        for r in recs
        if r.planning_time > 0 and np.isfinite(r.timing_time) and np.isfinite(r.certificate_time)
    ]
    return float(np.median(ratios)) if ratios else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=cell_folder_arg, default=None, help="a cell folder or a shipped cell's name (default textile)")
    parser.add_argument("--segment", default="2", help="a move's number or name")
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--time-limit", type=float, default=5.0)
    parser.add_argument("--planners", default="rrtconnect,rrt,prm,rrtstar,aorrtc,spline,hm-ddpg")
    parser.add_argument("--workers", type=int, default=2, help="worker processes of the parallel run")
    parser.add_argument("--parallel-trials", type=int, default=100, help="tasks of the serial / pool / Ray runs (0: none of these runs)")
    parser.add_argument("--parallel-planners", default="all", help="planners of the serial / pool / Ray runs (default all registered)")
    parser.add_argument("--no-table", action="store_true", help="only the serial / pool / Ray wall times")
    args = parser.parse_args()
    if args.trials < 1 or args.parallel_trials < 0 or args.workers < 1:
        parser.error("--trials and --workers must be at least 1, --parallel-trials at least 0.")
    cell = Cell(args.models)
    args.segment = cell.config.move(args.segment).number
    names = args.planners.split(",")
    if not args.no_table:
        _table(cell, names, args)
    if args.parallel_trials == 0:
        return
    parallel = planner_names(None if args.parallel_planners == "all" else args.parallel_planners)
    walls = {}
    for label, workers, backend in (("serial", 1, "auto"), ("pool", args.workers, "pool"), ("ray", args.workers, "ray")):
        t0 = time.perf_counter()
        settings = ComparisonSettings(args.parallel_trials, 0, args.time_limit, True, "toppra", workers, None, backend)
        compare_planners(cell, parallel, args.segment, settings, progress=False)
        walls[label] = time.perf_counter() - t0
    print(
        f"\n{args.parallel_trials}-trial run, {len(parallel)} planners ({', '.join(parallel)}), segment {args.segment} "
        f"(worker start-up included): serial {walls['serial']:.1f} s; {args.workers} workers: process pool {walls['pool']:.1f} s "
        f"({walls['pool'] / walls['serial']:.2f}x serial), local Ray {walls['ray']:.1f} s ({walls['ray'] / walls['serial']:.2f}x serial, "
        f"{walls['ray'] / walls['pool']:.2f}x the pool)"
    )


def _table(cell, names: list[str], args) -> None:
    comparison = run_comparison(
        cell, names, segment=args.segment, trials=args.trials, seed=0, time_limit=args.time_limit, simplify=True, progress=False
    )
    move = cell.config.move(args.segment)
    print(
        f"{cell.config.model_dir.name}: segment {args.segment} ({move.name}), {args.trials} frozen test tasks, seed 0, shortcut on; median ms per trial"
    )
    print(
        f"{'planner':12s} {'success':>8s} {'goal IK':>9s} {'planning':>9s} {'p95':>9s} {'shortcut':>9s} {'timing':>9s} "
        f"{'certify':>9s} {'queries':>8s} {'dense':>9s} {'refine':>9s} {'refined':>8s} {'total':>9s} {'checks':>8s} {'post/plan':>9s}"
    )
    for name in names:
        recs = [r for r in comparison.records if r.planner == name]
        if not recs:
            print(f"{name:12s} not run: {comparison.unavailable.get(name, '')}")
            continue
        pt = np.array([r.planning_time for r in recs]) * 1e3
        refined = [r for r in recs if r.timing_refinements]
        print(
            f"{name:12s} {np.mean([r.success for r in recs]):8.0%} {_ms([r.ik_time for r in recs])} {np.median(pt):9.2f} "
            f"{np.percentile(pt, 95):9.2f} {_ms([r.simplify_time for r in recs if r.found_path])} {_ms([r.timing_time for r in recs])} "
            f"{_ms([r.certificate_time for r in recs])} {np.median([r.certificate_queries for r in recs if r.found_path] or [0]):8.0f} "
            f"{_ms([r.dense_check_time for r in recs])} "
            f"{_ms([r.refinement_time for r in refined])} {len(refined):8d} {_ms([r.total_time for r in recs if r.success])} "
            f"{np.median([r.collision_checks for r in recs]):8.0f} {_post_ratio(recs):9.2f}"
        )
    print(
        f"anchor: VAMP's RRT-Connect, MotionBenchMaker's Panda problems, median {VAMP_ANCHOR_US:g} us planning per problem "
        "(its resources/README.md: one Ryzen 9 7950X core, sphere model, no certificate)"
    )


if __name__ == "__main__":
    main()
