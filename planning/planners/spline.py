"""Cubic-spline baseline: a joint-space spline through start, IK(teach points) and goal.

The teach points are the Cartesian via positions a cell engineer teaches for the segment
(``cell.yaml``), tool down. Each is solved by IK, seeded from the previous configuration so
the arm stays on one branch. The spline is checked by the harness like every other path, and
never repaired: if it cuts through an obstacle the trial fails.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from planning.planners.base import PathKind, Planner, PlannerOptions, PlannerUnavailable, PlanResult
from planning.route import taught_route
from planning.tasks import Task


@dataclass(frozen=True)
class SplineOptions(PlannerOptions):
    """The spline has no options: its knots are the task's teach points (``cell.yaml``)."""


class SplinePlanner(Planner):
    """The spline baseline (no search; deterministic)."""

    options_class = SplineOptions
    options: SplineOptions

    def prepare(self, segment: int) -> None:
        """The spline follows its move's teach points: a move without any has no spline."""
        move = self.cell.config.move(int(segment))
        if len(move.teach_points) == 0:
            raise PlannerUnavailable(
                f"move {move.number} ({move.name}) has no teach points: the spline goes through a move's teach points; "
                f"give some in cell.yaml (moves[{move.number - 1}].teach_points, W, m)"
            )

    def plan(self, task: Task, *, seed: int, time_limit: float, simplify: bool) -> PlanResult:
        t0 = time.perf_counter()
        route = taught_route(self.cell, task, seed=seed)
        ik_calls = task.goal_ik_calls + route.ik_calls
        if route.knots is None:
            return PlanResult(path=None, planning_time=time.perf_counter() - t0, ik_calls=ik_calls, message=route.message)
        return PlanResult(path=route.knots, planning_time=time.perf_counter() - t0, ik_calls=ik_calls, path_kind=PathKind.SPLINE)
