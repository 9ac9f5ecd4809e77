"""Cubic-spline baseline: a joint-space spline through start, IK(teach points) and goal.

The teach points are the Cartesian via positions a cell engineer teaches for the segment
(``cell.yaml``), tool down. Each is solved by IK, seeded from the previous configuration so
the arm stays on one branch. The spline is checked by the harness like every other path, and
never repaired: if it cuts through an obstacle the trial fails.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.math import RigidTransform

from planning.ik import solve_ik
from planning.planners.base import Planner, PlanResult
from planning.tasks import Task


class SplinePlanner(Planner):
    """The spline baseline (no search; deterministic)."""

    def plan(self, task: Task, *, seed: int, time_limit: float, simplify: bool) -> PlanResult:
        cell = self.cell
        cell.set_bobbin(task.bobbin)
        t0 = time.perf_counter()
        knots = [task.start_q]
        ik_calls = task.goal_ik_calls
        for k, p in enumerate(cell.config.teach_points[int(task.segment)]):
            res = solve_ik(cell, RigidTransform(cell.tool_down, p), rng=seed + k, q_nominal=knots[-1])
            ik_calls += res.solver_calls
            if not res.success:
                return PlanResult(
                    path=None, planning_time=time.perf_counter() - t0, ik_calls=ik_calls,
                    message=f"no collision-free IK for teach point {k} at {np.round(p, 3).tolist()} m",
                )
            knots.append(res.q)
        knots.append(task.goal_q)
        return PlanResult(
            path=np.array(knots), planning_time=time.perf_counter() - t0, ik_calls=ik_calls, path_kind="spline"
        )
