"""``gcs``: Drake's ``GcsTrajectoryOptimization`` over the shipped collision-free regions.

The regions (:mod:`planning.regions.iris`, ``models/regions/segment_N.yaml``) are read once per
segment in :meth:`GcsPlanner.prepare`, with which of them intersect; nothing is computed at run
time. A plan is the shortest path in a graph of convex sets from the task's start to its goal:
piecewise-linear (``order`` 1) inside the regions, so every piece lies in one convex
collision-free set, minimising time plus joint path length under the velocity limits, solved
as Drake's convex relaxation with rounding (``max_rounded_paths``) with Clarabel.

The graph is not all the regions: the ~30 regions of a segment overlap so much (about 700
directed edges) that one relaxation took minutes. It holds the regions on the
``region_paths`` shortest sequences of intersecting regions from one that contains the start
to one that contains the goal (by the distances between their Chebyshev centres; networkx's
``shortest_simple_paths``), typically a handful.

A start or goal outside every region (the regions cover most ends of the test sets, not all:
``cell-regions`` prints how many) is joined to the graph by a straight joint-space edge to the
nearest point of one of the :data:`ENTRY_CANDIDATES` nearest regions (Drake's projection onto
the polytope, moved :data:`ENTRY_INSET` rad inside), the first whose edge keeps the planning
margin at the cell's edge step; the record says how many ends were joined so
(``extra["joined_ends"]``). The path's pieces are checked at the harness's raw-path step: a
region whose piece collides (a thin colliding slab the certification's samples slipped past)
is left out and the problem solved again, up to :data:`MAX_EXCLUDED_REGIONS` times
(``extra["regions_left_out"]``). Regions that do not connect them give no path, said so.
Deterministic: the rounding is seeded.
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

from planning.cell.fingerprint import StaleArtifactError
from planning.cell.model import Cell
from planning.cell.query import CellQuery
from planning.pipeline.metrics import RAW_CHECK_FACTOR
from planning.planners.base import Planner, PlannerOptions, PlannerUnavailable, PlanResult, count, distance, weight
from planning.regions.iris import RegionFileError, load_regions
from planning.tasks import Task

#: Regions, nearest first, whose nearest point a start or goal outside every region may be joined to.
ENTRY_CANDIDATES = 6
#: The entry point lies this far (rad) inside its region, towards the region's Chebyshev centre.
ENTRY_INSET = 1e-3
#: Regions a plan may leave out, one by one, whose piece of the path collided.
MAX_EXCLUDED_REGIONS = 3
#: Tolerance (rad) of "a piece's ends lie in the region" when finding the region of a piece.
PIECE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class GcsOptions(PlannerOptions):
    """Options of :class:`GcsPlanner`.

    Attributes:
        order: Bezier order of each piece (1: straight).
        max_rounded_paths: paths the convex relaxation's rounding tries.
        region_paths: shortest region sequences whose regions form the graph.
        time_weight: weight of the duration (s) in the cost.
        length_weight: weight of the joint path length (rad) in the cost.
        margin: clearance (m) the straight edges that join an end outside every region to a
            region keep from the environment; the cell's ``planning_margin`` when None.
    """

    order: int = count(1, least=1)
    max_rounded_paths: int = count(10, least=1)
    region_paths: int = count(3, least=1)
    time_weight: float = weight(1.0)
    length_weight: float = weight(1.0)
    margin: float | None = distance()


class GcsPlanner(Planner):
    """Shortest paths through the segment's convex regions (see the module docstring; options
    :class:`GcsOptions`)."""

    options_class = GcsOptions
    options: GcsOptions

    def __init__(self, cell: Cell, **options) -> None:
        super().__init__(cell, **options)
        #: Clearance (m) kept from the environment: the option, or the cell's planning margin.
        self.margin = self._resolve_margin()
        self._regions: dict[int, list] = {}
        self._graphs: dict[int, nx.Graph] = {}
        self._centres: dict[int, list[np.ndarray]] = {}

    def prepare(self, segment: int) -> None:
        seg = self.cell.config.move(int(segment)).number
        if seg in self._regions:
            return
        try:
            regions = list(load_regions(seg, self.cell.config.model_dir, fingerprint=self.cell.fingerprint).values())
        except (FileNotFoundError, RegionFileError, StaleArtifactError) as exc:
            raise PlannerUnavailable(str(exc)) from exc
        centres = [r.ChebyshevCenter() for r in regions]
        graph = nx.Graph()
        graph.add_nodes_from(range(len(regions)))
        for i in range(len(regions)):
            for j in range(i + 1, len(regions)):
                if regions[i].IntersectsWith(regions[j]):
                    graph.add_edge(i, j, weight=float(np.linalg.norm(centres[i] - centres[j])))
        self._regions[seg], self._graphs[seg], self._centres[seg] = regions, graph, centres

    def _subgraph(self, seg: int, start: np.ndarray, goal: np.ndarray, excluded: list[int]) -> list[int] | None:
        """Indices of the regions on the shortest region sequences from start to goal, the
        ``excluded`` ones left out; None if the regions do not connect them."""
        regions, centres = self._regions[seg], self._centres[seg]
        graph = self._graphs[seg].copy()
        graph.remove_nodes_from(excluded)
        for name, q in (("start", start), ("goal", goal)):
            for i, r in enumerate(regions):
                if i not in excluded and r.PointInSet(q):
                    graph.add_edge(name, i, weight=float(np.linalg.norm(q - centres[i])))
        try:
            paths = list(islice(nx.shortest_simple_paths(graph, "start", "goal", weight="weight"), self.options.region_paths))
        except nx.NetworkXNoPath:
            return None
        return sorted({i for path in paths for i in path[1:-1]})

    def _entry(self, seg: int, q: np.ndarray, query: CellQuery) -> np.ndarray | None:
        """``q`` (rad) if a region of ``seg`` holds it; else the entry point of the nearest
        region that a straight edge from ``q`` reaches free in ``query`` (the task's, with the
        margin); None if none of the :data:`ENTRY_CANDIDATES` nearest does."""
        regions, centres = self._regions[seg], self._centres[seg]
        if any(r.PointInSet(q) for r in regions):
            return q
        near = np.argsort([np.linalg.norm(c - q) for c in centres])[: 2 * ENTRY_CANDIDATES]
        projected = []
        for i in near:
            dist, points = regions[i].Projection(q.reshape(-1, 1))
            projected.append((float(dist[0]), int(i), np.asarray(points).ravel()))
        for _, i, p in sorted(projected, key=lambda x: (x[0], x[1]))[:ENTRY_CANDIDATES]:
            inward = centres[i] - p
            p = p + ENTRY_INSET * inward / max(float(np.linalg.norm(inward)), 1e-12)
            if regions[i].PointInSet(p) and self.cell.within_limits(p) and self.cell.edge_collision_free(q, p, query):
                return p
        return None

    def plan(self, task: Task, *, seed: int, time_limit: float, simplify: bool) -> PlanResult:
        seg = int(task.segment)
        if seg not in self._regions:
            self.prepare(seg)
        return self._plan(task, seg, seed)

    def _plan(self, task: Task, seg: int, seed: int) -> PlanResult:
        regions = self._regions[seg]
        t0 = time.perf_counter()
        entry_query = self.planning_query(task, self.margin)
        ends = {name: self._entry(seg, q, entry_query) for name, q in (("start", task.start_q), ("goal", task.goal_q))}
        where = [name for name, p in ends.items() if p is None]
        if where:
            return PlanResult(
                path=None,
                planning_time=time.perf_counter() - t0,
                ik_calls=task.goal_ik_calls,
                message=f"gcs: the {' and '.join(where)} {'lie' if len(where) > 1 else 'lies'} outside the segment's "
                f"{len(regions)} regions, none of the {ENTRY_CANDIDATES} nearest in free straight reach",
                failure_kind="no_path",
            )
        start, goal = ends["start"], ends["goal"]
        assert start is not None and goal is not None
        joined = int(start is not task.start_q) + int(goal is not task.goal_q)
        excluded: list[int] = []
        for _ in range(MAX_EXCLUDED_REGIONS + 1):
            chosen = self._subgraph(seg, start, goal, excluded)
            if chosen is None:
                return PlanResult(
                    path=None,
                    planning_time=time.perf_counter() - t0,
                    ik_calls=task.goal_ik_calls,
                    message="gcs: the segment's regions do not connect the start to the goal"
                    + (f" without the {len(excluded)} whose pieces collided" if excluded else ""),
                    failure_kind="no_path",
                    extra={"regions_left_out": len(excluded)},
                )
            points, status = self._solve(chosen, [regions[i] for i in chosen], start, goal, seed)
            if points is None:
                return PlanResult(
                    path=None,
                    planning_time=time.perf_counter() - t0,
                    ik_calls=task.goal_ik_calls,
                    stopped_by="solution",
                    message=f"gcs: no path through the regions ({status})",
                    failure_kind="no_path",
                    extra={"regions_left_out": len(excluded)},
                )
            bad = self._colliding_region(seg, chosen, points, task.query(self.cell))
            if bad is None:
                break
            excluded.append(bad)
        else:
            return PlanResult(
                path=None,
                planning_time=time.perf_counter() - t0,
                ik_calls=task.goal_ik_calls,
                stopped_by="solution",
                message=f"gcs: pieces through {len(excluded)} regions collided; left out, the others gave no free path",
                failure_kind="no_path",
                extra={"regions_left_out": len(excluded)},
            )
        path = np.array([task.start_q, *points, task.goal_q])
        keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9])
        path = path[keep]
        if len(path) < 2:
            path = np.array([task.start_q, task.goal_q])
        return PlanResult(
            path=path,
            planning_time=time.perf_counter() - t0,
            ik_calls=task.goal_ik_calls,
            stopped_by="solution",
            extra={"regions": len(chosen), "joined_ends": joined, "regions_left_out": len(excluded)},
        )

    def _solve(self, chosen: list[int], sets: list, start: np.ndarray, goal: np.ndarray, seed: int):
        """GCS through ``sets`` from ``start`` to ``goal`` (rad): the path's corner points (its
        straight pieces' ends, ``start`` and ``goal`` included) and the solver's status."""
        cell = self.cell
        gcs = GcsTrajectoryOptimization(cell.num_joints)
        main = gcs.AddRegions(sets, order=self.options.order)
        source = gcs.AddRegions([Point(start)], order=0)
        target = gcs.AddRegions([Point(goal)], order=0)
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
        if not result.is_success():
            return None, result.get_solution_result().name
        points = [np.asarray(traj.value(traj.start_time())).ravel()]
        for i in range(traj.get_number_of_segments()):
            piece = traj.segment(i)
            points.append(np.asarray(piece.value(piece.end_time())).ravel())
        points[0], points[-1] = start, goal
        return points, ""

    def _colliding_region(self, seg: int, chosen: list[int], points: list[np.ndarray], query: CellQuery) -> int | None:
        """The first region of ``chosen`` that holds a piece of the path which collides when
        checked at the harness's raw-path step (in ``query``, the task's without a margin); None if
        every piece is free. The regions are free on their certification's samples, which a
        thin colliding slab can slip between."""
        regions = self._regions[seg]
        step = self.cell.edge_step * RAW_CHECK_FACTOR
        free = self.cell.edges_collision_free(list(zip(points[:-1], points[1:])), query, resolution=step)
        for k in np.flatnonzero(~free):
            a, b = points[k], points[k + 1]
            for i in chosen:
                if regions[i].PointInSet(a, PIECE_TOLERANCE) and regions[i].PointInSet(b, PIECE_TOLERANCE):
                    return i
        return None
