"""Microseconds per cell query: FK, collision check, clearance, edge check (single and batch),
and inverse kinematics of a goal pose, closed-form (UR5) against Drake's numeric IK.

Targets (issue 2): collision check <= 30 us median on a free configuration, FK <= 10 us.
Prints medians over repeated timings; the machine is shared and noisy, so read them as orders
of magnitude and compare ratios within one run.

    python benchmarks/bench_cell.py [--repeats N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from planning.cell.analytic_ik import ur5_ik_branches
from planning.cell.ik import NOMINAL_Q, solve_ik
from planning.cell.model import Cell
from planning.cell.query import EMPTY_QUERY
from planning.tasks import TaskSampler, load_test_set


def median_us(fn, repeats: int, inner: int = 1) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) / inner)
    return float(np.median(times) * 1e6)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2000)
    args = parser.parse_args()
    n = args.repeats
    cell = Cell()
    rng = np.random.default_rng(0)
    free = []
    while len(free) < 200:
        q = rng.uniform(cell.lower_limits, cell.upper_limits)
        if not cell.in_collision(q, EMPTY_QUERY):
            free.append(q)
    task = TaskSampler(cell, 0).sample(2)
    it = iter(range(10**9))

    def pick():
        return free[next(it) % len(free)]

    plant, ctx, tcp = cell.plant, cell._plant_context, cell._tcp  # raw Drake call, for reference
    rows = [
        ("FK tcp_pose (checked input)", median_us(lambda: cell.tcp_pose(pick()), n)),
        (
            "FK raw Drake (SetPositions + CalcRelativeTransform)",
            median_us(lambda: (plant.SetPositions(ctx, pick()), plant.CalcRelativeTransform(ctx, plant.world_frame(), tcp)), n),
        ),
        ("in_collision, free q", median_us(lambda: cell.in_collision(pick(), EMPTY_QUERY), n)),
        ("clearance (default influence 0.25 m)", median_us(lambda: cell.clearance(pick(), EMPTY_QUERY), n // 4)),
        ("clearance (influence 0.05 m)", median_us(lambda: cell.clearance(pick(), EMPTY_QUERY, influence_distance=0.05), n // 4)),
    ]
    batch = free[:100]
    rows.append(
        ("in_collision_batch, per q (100, 2 threads)", median_us(lambda: cell.in_collision_batch(batch, EMPTY_QUERY), 50, len(batch)))
    )
    rows.append(
        (
            "in_collision_batch, per q (100, serial)",
            median_us(lambda: cell.in_collision_batch(batch, EMPTY_QUERY, parallelize=False), 50, len(batch)),
        )
    )
    a, b = task.start_q, task.goal_q
    held = task.query(cell)
    rows.append(
        (
            f"edge check B->C held bobbin ({np.linalg.norm(b - a):.2f} rad at {cell.edge_step} rad)",
            median_us(lambda: cell.edge_collision_free(a, b, held), n // 10),
        )
    )
    short = [(q, q + 0.5 * (free[(i + 1) % 100] - q) / max(np.linalg.norm(free[(i + 1) % 100] - q), 1e-9)) for i, q in enumerate(batch)]
    short = [(p, np.clip(e, cell.lower_limits, cell.upper_limits)) for p, e in short]
    rows.append(
        ("edge check 0.5 rad, free start", median_us(lambda: cell.edge_collision_free(*short[next(it) % 100], EMPTY_QUERY), n // 4))
    )
    rows.append(
        (
            "edges_collision_free batch, per edge (100 x 0.5 rad)",
            median_us(lambda: cell.edges_collision_free(short, EMPTY_QUERY), 20, len(short)),
        )
    )
    poses = [t.goal_pose for t in load_test_set(1)[:20]]
    pose = iter(range(10**9))
    rows.append(
        (
            "IK closed form, all branches (ur-analytic-ik, no checks)",
            median_us(lambda: ur5_ik_branches(cell, poses[next(pose) % 20], NOMINAL_Q), n // 4),
        )
    )
    rows.append(
        (
            "solve_ik analytic (branches + pose and collision checks)",
            median_us(lambda: solve_ik(cell, poses[next(pose) % 20], EMPTY_QUERY, method="analytic"), n // 10),
        )
    )
    rows.append(
        (
            "solve_ik numeric (Drake InverseKinematics, 8 guesses max)",
            median_us(lambda: solve_ik(cell, poses[next(pose) % 20], EMPTY_QUERY, rng=0, method="numeric"), 40),
        )
    )
    width = max(len(r[0]) for r in rows)
    print(f"{'query':<{width}}  median us")
    for name, us in rows:
        print(f"{name:<{width}}  {us:9.1f}")


if __name__ == "__main__":
    main()
