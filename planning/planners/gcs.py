"""``gcs``: Drake's ``GcsTrajectoryOptimization`` over the shipped collision-free regions.

The regions (:mod:`planning.regions`, ``models/regions/segment_N.yaml``) are read once per
segment in :meth:`GcsPlanner.prepare`, with which of them intersect; nothing is computed at run
time. A plan is the shortest path in a graph of convex sets from the task's start to its goal:
piecewise-linear (``order`` 1) inside the regions, so every piece lies in one convex
collision-free set, minimising time plus joint path length under the velocity limits, solved
as Drake's convex relaxation with rounding (``max_rounded_paths``) with Clarabel.

The graph is not all the regions: the ~30 regions of a segment overlap so much (about 700
directed edges) that one relaxation took minutes. It holds the regions on the
``region_paths`` shortest sequences of intersecting regions from one that contains the start
to one that contains the goal (by the distances between their Chebyshev centres; networkx's
``shortest_simple_paths``), typically a handful. A start or goal outside every region, or
regions that do not connect them, give no path, said so. Deterministic: the rounding is seeded.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from itertools import islice

import networkx as nx
import numpy as np
from pydrake.geometry.optimization import GraphOfConvexSetsOptions, Point
from pydrake.planning import GcsTrajectoryOptimization
from pydrake.solvers import ClarabelSolver

from planning.cell import TextileCell
from planning.planners.base import Planner, PlannerOptions, PlannerUnavailable, PlanResult, count, weight
from planning.regions import load_regions
from planning.tasks import Segment, Task


@dataclass(frozen=True)
class GcsOptions(PlannerOptions):
    """Options of :class:`GcsPlanner`.

    Attributes:
        order: Bezier order of each piece (1: straight).
        max_rounded_paths: paths the convex relaxation's rounding tries.
        region_paths: shortest region sequences whose regions form the graph.
        time_weight: weight of the duration (s) in the cost.
        length_weight: weight of the joint path length (rad) in the cost.
    """

    order: int = count(1, least=1)
    max_rounded_paths: int = count(10, least=1)
    region_paths: int = count(3, least=1)
    time_weight: float = weight(1.0)
    length_weight: float = weight(1.0)


class GcsPlanner(Planner):
    """Shortest paths through the segment's convex regions (see the module docstring; options
    :class:`GcsOptions`)."""

    options_class = GcsOptions

    def __init__(self, cell: TextileCell, **options) -> None:
        super().__init__(cell, **options)
        self._regions: dict[int, list] = {}
        self._graphs: dict[int, nx.Graph] = {}
        self._centres: dict[int, list[np.ndarray]] = {}

    def prepare(self, segment: int) -> None:
        seg = int(Segment.parse(segment))
        if seg in self._regions:
            return
        try:
            regions = list(load_regions(seg, self.cell.config.model_dir).values())
        except FileNotFoundError as exc:
            raise PlannerUnavailable(str(exc)) from exc
        centres = [r.ChebyshevCenter() for r in regions]
        graph = nx.Graph()
        graph.add_nodes_from(range(len(regions)))
        for i in range(len(regions)):
            for j in range(i + 1, len(regions)):
                if regions[i].IntersectsWith(regions[j]):
                    graph.add_edge(i, j, weight=float(np.linalg.norm(centres[i] - centres[j])))
        self._regions[seg], self._graphs[seg], self._centres[seg] = regions, graph, centres

    def _subgraph(self, seg: int, start: np.ndarray, goal: np.ndarray) -> list[int] | None:
        """Indices of the regions on the shortest region sequences from start to goal; None if
        the regions do not connect them."""
        regions, centres = self._regions[seg], self._centres[seg]
        graph = self._graphs[seg].copy()
        for name, q in (("start", start), ("goal", goal)):
            for i, r in enumerate(regions):
                if r.PointInSet(q):
                    graph.add_edge(name, i, weight=float(np.linalg.norm(q - centres[i])))
        try:
            paths = list(islice(nx.shortest_simple_paths(graph, "start", "goal", weight="weight"), self.options.region_paths))
        except nx.NetworkXNoPath:
            return None
        return sorted({i for path in paths for i in path[1:-1]})

    def plan(self, task: Task, *, seed: int, time_limit: float, simplify: bool) -> PlanResult:
        seg = int(task.segment)
        if seg not in self._regions:
            self.prepare(seg)
        regions = self._regions[seg]
        t0 = time.perf_counter()
        where = [name for name, q in (("start", task.start_q), ("goal", task.goal_q)) if not any(r.PointInSet(q) for r in regions)]
        if where:
            return PlanResult(path=None, planning_time=time.perf_counter() - t0, ik_calls=task.goal_ik_calls,
                              message=f"gcs: the {' and '.join(where)} {'lie' if len(where) > 1 else 'lies'} outside the segment's {len(regions)} regions",
                              failure_kind="no_path")
        chosen = self._subgraph(seg, task.start_q, task.goal_q)
        if chosen is None:
            return PlanResult(path=None, planning_time=time.perf_counter() - t0, ik_calls=task.goal_ik_calls,
                              message="gcs: the segment's regions do not connect the start to the goal", failure_kind="no_path")
        cell = self.cell
        gcs = GcsTrajectoryOptimization(cell.num_joints)
        main = gcs.AddRegions([regions[i] for i in chosen], order=self.options.order)
        source = gcs.AddRegions([Point(task.start_q)], order=0)
        target = gcs.AddRegions([Point(task.goal_q)], order=0)
        gcs.AddEdges(source, main)
        gcs.AddEdges(main, target)
        gcs.AddTimeCost(self.options.time_weight)
        gcs.AddPathLengthCost(self.options.length_weight)
        gcs.AddVelocityBounds(-cell.velocity_limits, cell.velocity_limits)
        options = GraphOfConvexSetsOptions()
        options.convex_relaxation = True
        options.max_rounded_paths = self.options.max_rounded_paths
        options.preprocessing = False  # with ~30 regions it solved two programs per edge first: minutes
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
                          extra={"regions": len(chosen)})
