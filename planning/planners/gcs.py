"""``gcs``: Drake's ``GcsTrajectoryOptimization`` over the shipped collision-free regions.

The regions (:mod:`planning.regions`, ``models/regions/segment_N.yaml``) are read once per
segment in :meth:`GcsPlanner.prepare`; nothing is computed at run time. A plan is the shortest
path in the graph of convex sets from the task's start to its goal: piecewise-linear
(``order`` 1) inside the regions, so every piece lies in one convex collision-free set,
minimising time plus joint path length under the velocity limits. Solved as Drake's convex
relaxation with rounding (``max_rounded_paths``) with Clarabel. A start or goal outside every
region has no path ("outside the regions"). Deterministic: the rounding is seeded.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.geometry.optimization import GraphOfConvexSetsOptions, Point
from pydrake.planning import GcsTrajectoryOptimization
from pydrake.solvers import ClarabelSolver

from planning.cell import TextileCell
from planning.planners.base import Planner, PlannerUnavailable, PlanResult
from planning.regions import load_regions
from planning.tasks import Segment, Task


class GcsPlanner(Planner):
    """Shortest paths through the segment's convex regions (see the module docstring).

    Options: ``order`` (Bezier order of each piece, default 1: straight), ``max_rounded_paths``
    (default 10), ``time_weight`` and ``length_weight`` of the cost (default 1 and 1).
    """

    def __init__(self, cell: TextileCell, order: int = 1, max_rounded_paths: int = 10, time_weight: float = 1.0,
                 length_weight: float = 1.0) -> None:
        super().__init__(cell, order=int(order), max_rounded_paths=int(max_rounded_paths), time_weight=float(time_weight),
                         length_weight=float(length_weight))
        self._regions: dict[int, list] = {}

    def prepare(self, segment: int) -> None:
        seg = int(Segment.parse(segment))
        try:
            self._regions[seg] = list(load_regions(seg, self.cell.config.model_dir).values())
        except FileNotFoundError as exc:
            raise PlannerUnavailable(str(exc)) from exc

    def plan(self, task: Task, *, seed: int, time_limit: float, simplify: bool) -> PlanResult:
        seg = int(task.segment)
        if seg not in self._regions:
            self.prepare(seg)
        regions = self._regions[seg]
        t0 = time.perf_counter()
        where = [name for name, q in (("start", task.start_q), ("goal", task.goal_q)) if not any(r.PointInSet(q) for r in regions)]
        if where:
            return PlanResult(path=None, planning_time=time.perf_counter() - t0, ik_calls=task.goal_ik_calls,
                              message=f"gcs: the {' and '.join(where)} lie outside the segment's {len(regions)} regions",
                              failure_kind="no_path")
        cell = self.cell
        gcs = GcsTrajectoryOptimization(cell.num_joints)
        main = gcs.AddRegions(regions, order=self.options["order"])
        source = gcs.AddRegions([Point(task.start_q)], order=0)
        target = gcs.AddRegions([Point(task.goal_q)], order=0)
        gcs.AddEdges(source, main)
        gcs.AddEdges(main, target)
        gcs.AddTimeCost(self.options["time_weight"])
        gcs.AddPathLengthCost(self.options["length_weight"])
        gcs.AddVelocityBounds(-cell.velocity_limits, cell.velocity_limits)
        options = GraphOfConvexSetsOptions()
        options.convex_relaxation = True
        options.max_rounded_paths = self.options["max_rounded_paths"]
        options.preprocessing = True
        options.rounding_seed = int(seed) % (2**31 - 1)
        options.solver = ClarabelSolver()
        traj, result = gcs.SolvePath(source, target, options)
        planning_time = time.perf_counter() - t0
        if not result.is_success():
            return PlanResult(path=None, planning_time=planning_time, ik_calls=task.goal_ik_calls, stopped_by="solution",
                              message=f"gcs: no path through the regions ({result.get_solution_result().name})",
                              failure_kind="no_path")
        points = [np.asarray(traj.value(traj.start_time())).ravel()]
        for i in range(traj.get_number_of_segments()):
            piece = traj.segment(i)
            points.append(np.asarray(piece.value(piece.end_time())).ravel())
        path = np.array(points)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9])
        path = path[keep]
        path[0], path[-1] = task.start_q, task.goal_q
        if len(path) < 2:
            path = np.array([task.start_q, task.goal_q])
        return PlanResult(path=path, planning_time=planning_time, ik_calls=task.goal_ik_calls, stopped_by="solution",
                          extra={"regions": len(regions)})
