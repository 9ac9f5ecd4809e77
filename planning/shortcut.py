"""One path shortcutter for every planner: greedy line-of-sight over the cell's edge checks.

From each kept waypoint the shortcutter jumps to the farthest later waypoint that a straight,
collision-free joint-space edge reaches, trying the path's end first and then halving the gap.
New edges are checked at a quarter of the cell's edge step (:data:`SHORTCUT_RESOLUTION_FACTOR`),
in the task's query (:class:`planning.query.CellQuery`) with a margin scaled from the cell's planning margin
(:func:`shortcut_margin`, 2.5 mm): a long new edge that only grazes an obstacle can pass a check whose
samples straddle the contact (seen on segment 2: the held bobbin and the tall obstacle, free
at 0.02 rad, in contact at 0.005 rad), and the timed trajectory's dense re-check, sampled at
other points, then finds it. No random choice and no
clock: the same path gives the same shortcut on any machine. The result never has more
waypoints than the input, keeps its start and goal, and every edge of it is collision-free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.cell import TextileCell
from planning.query import CellQuery

#: New edges are checked at this fraction of the cell's edge step.
SHORTCUT_RESOLUTION_FACTOR = 0.25


@dataclass
class Shortcut:
    """A shortcut path (rad) and the edge checks it took."""

    path: np.ndarray
    edge_checks: int


def shortcut_path(cell: TextileCell, path: np.ndarray, query: CellQuery) -> Shortcut:
    """Greedy line-of-sight shortcut of a piecewise-linear joint path (n, joints) whose new
    edges are free in ``query`` (the task's; its margin replaced by :func:`shortcut_margin`)."""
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


def polyline_free(cell: TextileCell, path: np.ndarray, query: CellQuery) -> bool:
    """Whether every straight edge of ``path`` (n, joints; rad) passes the shortcutter's check:
    free in ``query``'s objects with :func:`shortcut_margin` at a quarter of the cell's edge
    step."""
    return cell.path_collision_free(path, query.with_margin(shortcut_margin(cell)), resolution=cell.edge_step * SHORTCUT_RESOLUTION_FACTOR)


def shortcut_margin(cell: TextileCell) -> float:
    """The clearance (m) the shortcutter's edges keep: the cell's planning margin scaled like
    the check step. Between two checked configurations ``step`` rad apart, no point of the
    arm moves more than about ``step / 2`` x 1 m, so a margin of half a step's worth (10 mm
    for OMPL's 0.02 rad, 2.5 mm for the shortcutter's 0.005 rad) keeps the whole edge free."""
    return cell.config.planning_margin * SHORTCUT_RESOLUTION_FACTOR
