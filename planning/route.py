"""The taught route of a task: start, IK of the segment's teach points, goal (joint space).

A cell engineer teaches a few Cartesian via positions per segment (``cell.yaml``,
``teach_points``, W frame, m, tool down). The route's knots are the task's start configuration,
a collision-free IK solution of each teach point (each seeded from the knot before it, so the
arm stays on one IK branch) and the task's goal configuration. The spline baseline plans
through these knots; the learning environment measures progress along them
(:class:`JointRoute`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from planning.cell.ik import solve_ik
from planning.cell.model import Cell
from planning.tasks import Task


@dataclass
class TaughtRoute:
    """Outcome of :func:`taught_route`.

    Attributes:
        knots: (n, 6) joint configurations (rad), start first, goal last; None if a teach
            point has no collision-free IK solution.
        ik_calls: IK solver calls spent on the teach points.
        message: which teach point failed, when one did.
    """

    knots: np.ndarray | None
    ik_calls: int
    message: str = ""


def taught_route(cell: Cell, task: Task, *, seed: int = 0) -> TaughtRoute:
    """The knots start -> IK(teach points) -> goal of ``task`` (rad), in the task's bobbin state.

    ``seed`` seeds the IK's initial guesses (teach point k uses ``seed + k``), so a seed gives
    the same knots.
    """
    knots = [task.start_q]
    calls = 0
    query = task.query(cell)
    for k, p in enumerate(cell.config.move(int(task.segment)).teach_points):
        res = solve_ik(cell, RigidTransform(cell.tool_down, p), query, rng=seed + k, q_nominal=knots[-1])
        calls += res.solver_calls
        if res.q is None:
            why = (
                f"all {res.rejected_in_collision} IK solutions collide"
                if res.rejected_in_collision
                else "no IK solution (tool down): out of reach"
            )
            return TaughtRoute(None, calls, f"teach point {k} at {np.round(p, 3).tolist()} m: {why}")
        knots.append(res.q)
    knots.append(task.goal_q)
    return TaughtRoute(np.array(knots), calls)


class JointRoute:
    """A polyline in joint space and the distance still to go along it (rad).

    ``distance_to_go(q)`` is the smallest, over the polyline's pieces, of ``off_route_weight``
    times the distance from ``q`` to its closest point on the piece plus the route length left
    after that point: 0 at the last knot and continuous in ``q``. A weight above 1 makes
    cutting across to a later piece cost more than following the route (with weight 1 the
    start of a bent route can be "closer" to its last piece than to its first).
    """

    def __init__(self, knots: np.ndarray, *, off_route_weight: float = 3.0) -> None:
        if off_route_weight < 1.0:
            raise ValueError(f"off_route_weight must be at least 1, got {off_route_weight}.")
        self.off_route_weight = float(off_route_weight)
        k = np.asarray(knots, dtype=float)
        if k.ndim != 2 or k.shape[0] < 1:
            raise ValueError(f"knots must be an (n, dof) array with n >= 1, got shape {k.shape}.")
        if k.shape[0] == 1:
            k = np.vstack([k, k])
        self.knots = k
        self._a = k[:-1]
        self._ab = k[1:] - k[:-1]
        lengths = np.linalg.norm(self._ab, axis=1)
        self._len2 = np.maximum(lengths**2, 1e-18)
        # Route length left after the end of each piece.
        self._after = np.concatenate([np.cumsum(lengths[::-1])[::-1][1:], [0.0]])
        self._lengths = lengths

    @property
    def length(self) -> float:
        """Total length (rad)."""
        return float(self._lengths.sum())

    def distance_to_go(self, q: np.ndarray) -> float:
        """Weighted distance (rad) from ``q`` to the route plus the route length left from there."""
        d = q - self._a
        t = np.minimum(np.maximum((d * self._ab).sum(axis=1) / self._len2, 0.0), 1.0)
        off = d - t[:, None] * self._ab
        off = np.sqrt((off * off).sum(axis=1))
        return float((self.off_route_weight * off + (1.0 - t) * self._lengths + self._after).min())
