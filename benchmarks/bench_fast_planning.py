"""``rrtconnect-fast`` beside OMPL's RRT-Connect and the learned policy's rollout, planning only
(issue 36): median and p95 plan time per problem, success and checks, on the textile cell's
segment 2 and, given an imported MotionBenchMaker cell (``cell-import mbm``), on its
table_pick and bookshelf_small sets; then the cost of one state check: the sphere scene's
compiled check against Drake's (with the margin, as the planners ask). VAMP's published 35 us
median (its RRT-Connect on MotionBenchMaker's Panda problems, one Ryzen 9 7950X core, a
non-conservative sphere model, no certificate) is printed as the anchor: another machine and
another collision model, so compare ratios inside one run.

Target (issue 36): rrtconnect-fast's median plan time <= 1 ms on each of the three.

    python benchmarks/bench_fast_planning.py [--mbm DIR] [--trials 40] [--planners rrtconnect-fast,rrtconnect,hm-ddpg]

The first use compiles the kernels (tens of seconds; cached afterwards): a warm-up plan runs
before anything is timed.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from planning.cell.model import Cell
from planning.planners.base import PlannerUnavailable
from planning.planners.registry import load_planner
from planning.spheres import kernels, sphere_model
from planning.tasks import load_test_set

#: VAMP's published median planning time (us) of its RRT-Connect on MotionBenchMaker's Panda problems.
VAMP_ANCHOR_US = 35.0


def _plan_times(cell: Cell, name: str, move: int, trials: int) -> str:
    try:
        planner = load_planner(name, cell)
        planner.prepare(move)
    except PlannerUnavailable as exc:
        return f"{name:16s} not run: {exc}"
    tasks = load_test_set(move, cell=cell)[:trials]
    planner.plan(tasks[0], seed=10_000, time_limit=5.0, simplify=True)  # compiled, cached, loaded
    times, found, checks = [], 0, []
    for i, task in enumerate(tasks):
        # The harness's stage 0 (start and goal free at contact) comes before every planner's
        # clock: it puts the task's objects into Drake's checker, which costs ~1 ms an object.
        cell.in_collision(task.start_q, task.query(cell))
        t0 = time.perf_counter()
        res = planner.plan(task, seed=i, time_limit=5.0, simplify=True)
        times.append(time.perf_counter() - t0)
        found += res.found
        checks.append(res.collision_checks)
    ms = np.array(times) * 1e3
    return (
        f"{name:16s} {found:3d}/{len(tasks):<3d} {np.median(ms):10.2f} {np.percentile(ms, 95):10.2f} "
        f"{np.median(checks):8.0f} {1e6 * np.sum(times) / max(1, np.sum(checks)):10.2f}"
    )


def _check_cost(cell: Cell, move: int) -> str:
    task = load_test_set(move, cell=cell)[0]
    query = task.query(cell, margin=cell.config.planning_margin)
    scene = sphere_model(cell).scene(query)
    S = scene.arrays
    work = kernels.workspace(S)
    qs = np.linspace(task.start_q, task.goal_q, 200)
    kernels.states_free(qs[:2], S, *work)
    t0 = time.perf_counter()
    for _ in range(20):
        kernels.states_free(qs, S, *work)
    sphere_us = (time.perf_counter() - t0) / (20 * len(qs)) * 1e6
    t0 = time.perf_counter()
    for q in qs:
        cell.in_collision(q, query)
    drake_us = (time.perf_counter() - t0) / len(qs) * 1e6
    return (
        f"one state check on the task's straight start-goal line (200 states): spheres {sphere_us:.2f} us "
        f"({scene.radii.size} spheres, {len(scene.obstacle_kind)} obstacles), Drake {drake_us:.1f} us ({drake_us / sphere_us:.0f}x)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mbm", default=None, help="an imported MotionBenchMaker cell folder (cell-import mbm)")
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--planners", default="rrtconnect-fast,rrtconnect,hm-ddpg")
    args = parser.parse_args()
    cases = [(Cell(), "2")]
    if args.mbm:
        mbm = Cell(args.mbm)
        cases += [(mbm, "table_pick"), (mbm, "bookshelf_small")]
    for cell, move_name in cases:
        move = cell.config.move(move_name)
        print(f"\n{cell.config.model_dir.name}: {move.name} (move {move.number}), {args.trials} frozen test tasks; planning only")
        print(f"{'planner':16s} {'solved':>7s} {'median ms':>10s} {'p95 ms':>10s} {'checks':>8s} {'us/check':>10s}")
        for name in args.planners.split(","):
            print(_plan_times(cell, name, move.number, args.trials))
        print(_check_cost(cell, move.number))
    print(
        f"\nanchor: VAMP's RRT-Connect, MotionBenchMaker's Panda problems, median {VAMP_ANCHOR_US:g} us planning per problem "
        "(its resources/README.md: one Ryzen 9 7950X core, a sphere model that is not conservative, no certificate)"
    )


if __name__ == "__main__":
    main()
