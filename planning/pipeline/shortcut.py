"""One path shortcutter for every planner: greedy line-of-sight over edges that keep a margin.

From each kept waypoint the shortcutter jumps to the farthest later waypoint that a straight
joint-space edge reaches, trying the path's end first and then halving the gap. A new edge is
kept only if it keeps :func:`shortcut_margin` (2.5 mm) from everything in the task's query
(:class:`planning.cell.query.CellQuery`) at every configuration along it, by conservative advancement
(:func:`planning.pipeline.certificate.certify_segment`: distance queries and the arm's motion bounds, not
samples; on Drake's distances, whose error near curved shapes, up to ~1.5 mm, the margin
covers; the timed trajectory is then proven on sound bounds). A check at samples is not enough for a long new edge that only grazes an obstacle
(seen on segment 2: the held bobbin and the tall obstacle, free at 0.02 rad samples, in contact
at 0.005 rad), and on the straight edges of segment 2 the proof takes fewer distance queries
than a 0.005 rad sampled check takes collision checks. No random choice and no clock: the same
path gives the same shortcut on any machine. The result never has more waypoints than the
input, keeps its start and goal, and every new edge of it keeps the margin by Drake's distances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.cell.model import Cell
from planning.cell.query import CellQuery
from planning.pipeline.certificate import certify_segment

#: The shortcutter's edges keep this fraction of the cell's planning margin (10 mm -> 2.5 mm).
SHORTCUT_MARGIN_FACTOR = 0.25


@dataclass
class Shortcut:
    """A shortcut path (rad) and the edges it tried (each one proof)."""

    path: np.ndarray
    edge_checks: int


def shortcut_path(cell: Cell, path: np.ndarray, query: CellQuery) -> Shortcut:
    """Greedy line-of-sight shortcut of a piecewise-linear joint path (n, joints; rad) whose
    new edges keep :func:`shortcut_margin` in ``query``'s objects (:func:`polyline_free`)."""
    path = np.asarray(path, dtype=float)
    n = len(path)
    if n <= 2:
        return Shortcut(path.copy(), 0)
    keep, checks, i = [0], 0, 0
    while i < n - 1:
        gap = n - 1 - i
        nxt = i + 1
        while gap > 1:
            j = i + gap
            checks += 1
            if polyline_free(cell, path[[i, j]], query):
                nxt = j
                break
            gap //= 2
        keep.append(nxt)
        i = nxt
    return Shortcut(path[keep], checks)


def polyline_free(cell: Cell, path: np.ndarray, query: CellQuery) -> bool:
    """Whether every straight edge of ``path`` (n >= 2, joints; rad) keeps
    :func:`shortcut_margin` from everything in ``query``'s objects (its own margin is not used):
    :func:`planning.pipeline.certificate.certify_segment` on Drake's distances (``distances="drake"``;
    their error near curved shapes, up to ~1.5 mm, is within the margin: the trajectory made
    from the path is then proven at zero margin on sound bounds)."""
    margin = shortcut_margin(cell)
    return all(certify_segment(cell, a, b, query, margin=margin, distances="drake").proven for a, b in zip(path[:-1], path[1:]))


def shortcut_margin(cell: Cell) -> float:
    """The clearance (m) every new edge of a shortcut keeps: a quarter of the cell's planning
    margin (2.5 mm of the textile cell's 10 mm), room for the timing's spline to depart a
    little from the polyline (its trajectory is certified at zero margin)."""
    return cell.config.planning_margin * SHORTCUT_MARGIN_FACTOR
