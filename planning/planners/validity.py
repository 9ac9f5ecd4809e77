"""What a planned state must keep: the margin, relaxed near an end that is itself inside it.

A state is valid when :meth:`Cell.in_collision` says it is free in the task's query with the
planning margin kept from the environment. An end that is free but closer than the margin (a
benchmark's goal beside an obstacle) would make every plan fail; within
:data:`END_RELAX_RADIUS` of such an end a state need only keep half the end's own clearance
(:data:`RELAXED_CLEARANCE`, as the certificate's floor does near it). Such a problem's edges
are checked at the harness's raw-check step (:data:`planning.pipeline.metrics.RAW_CHECK_FACTOR`
x the edge step): near an end inside the margin less margin absorbs the motion between two
samples (at 0.02 rad, 5 of 100 of MotionBenchMaker's UR5 table_pick paths touched the can).

With a sphere scene (:mod:`planning.spheres`: the robot as conservative spheres, the query's
objects and margin) a state the spheres call free is valid without asking Drake: the spheres
hold the robot's collision geometry, so such a state keeps the margin for Drake too, and every
verdict is the one Drake alone gives (a filter, not another rule: the same paths, sooner).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planning.cell.model import Cell
from planning.cell.query import CellQuery
from planning.pipeline.metrics import RAW_CHECK_FACTOR
from planning.spheres.kernels import state_free, workspace
from planning.spheres.model import SphereScene

#: Around a start or goal that is free but inside the margin, states this close (rad, L2 over
#: the joints) keep a smaller clearance: room to leave it (at a 1 m lever, 25 cm of travel).
END_RELAX_RADIUS = 0.25
#: Within END_RELAX_RADIUS of such an end a state keeps this fraction of the end's own clearance
#: (the certificate's floor near it: :func:`planning.pipeline.certificate.end_floor`).
RELAXED_CLEARANCE = 0.5


class EndRelaxedValidity:
    """The validity of a state (rad) for one problem: free in ``query`` (with its margin), or
    within :data:`END_RELAX_RADIUS` of an end that is inside the margin and keeping
    :data:`RELAXED_CLEARANCE` of that end's clearance. Counts its checks in :attr:`checks`.

    Args:
        cell: the cell.
        query: the task's query with the planning margin.
        ends: the problem's start and goal configurations (rad).
        spheres: the cell's sphere model in ``query`` (its margin); a state it calls free is
            valid without Drake's check (the same verdict, see the module's note). None: every
            state asks Drake.
    """

    def __init__(self, cell: Cell, query: CellQuery, ends: Sequence[np.ndarray], spheres: SphereScene | None = None) -> None:
        if spheres is not None and (spheres.margin, spheres.self_margin) != (query.margin, query.self_margin):
            raise ValueError(
                f"the sphere scene keeps {spheres.margin} m (and {spheres.self_margin} m between the arm's links), the query "
                f"{query.margin} m ({query.self_margin} m): make the scene from this query."
            )
        self.cell, self.query = cell, query
        self._spheres = (spheres.arrays, *workspace(spheres.arrays)) if spheres is not None else None
        #: States the spheres called free (valid without a Drake check), of :attr:`checks`.
        self.sphere_free = 0
        n = cell.num_joints
        #: The ends inside the margin (free at contact or not: the harness judges those).
        self.inside = np.array([q for q in ends if cell.in_collision(q, query)]).reshape(-1, n)
        self._near = [query.with_margin(RELAXED_CLEARANCE * cell.clearance(q, query).distance) for q in self.inside]
        #: States checked so far.
        self.checks = 0

    def __call__(self, q: np.ndarray) -> bool:
        self.checks += 1
        if self._spheres is not None and state_free(q, *self._spheres):
            self.sphere_free += 1
            return True
        if not self.cell.in_collision(q, self.query):
            return True
        if not len(self.inside):
            return False
        gaps = np.linalg.norm(self.inside - q, axis=1)
        nearest = int(np.argmin(gaps))
        return bool(gaps[nearest] <= END_RELAX_RADIUS) and not self.cell.in_collision(q, self._near[nearest])

    def step(self, resolution: float | None = None) -> float:
        """The edge-check step (rad): ``resolution`` if given, else the cell's edge step, or the
        raw-check step where an end is inside the margin."""
        if resolution is not None:
            return float(resolution)
        return float(self.cell.edge_step * RAW_CHECK_FACTOR if len(self.inside) else self.cell.edge_step)

    def notes(self, step: float) -> dict:
        """For a result's ``extra``: the ends inside the margin and the step, when any; with
        spheres, how many checks they answered."""
        notes: dict = {"ends_inside_margin": len(self.inside), "check_step": step} if len(self.inside) else {}
        if self._spheres is not None:
            notes["sphere_free_checks"] = self.sphere_free
        return notes
