"""A collision-free certificate for a timed trajectory: conservative advancement along time.

What it proves, and with respect to what: that no point of the arm's collision geometry (and
of the object it carries) touches the cell's collision geometry (the scene and the query's
fixed objects) or another link of the arm that the cell checks against it, at any time of
``[0, duration]``: the geometry as modelled in ``models/``, not the real cell. It does not use
the planning margin: contact is the line.

How. At a time ``t_i`` Drake's signed distances (``CalcRobotClearance`` with no padding) give,
for every body pair ``p = (k, o)`` within the influence distance ``D`` (m), its distance
``d_p(t_i)``; pairs beyond ``D`` are at least ``D`` apart. Between ``t_i`` and ``t``, no point of
robot body ``k`` moves farther than

    delta_k(t_i, t) = sum_j r_jk * integral_{t_i}^{t} |qd_j| dt
                   <= sum_j r_jk * sum_pieces w_mj * |piece_m  n  [t_i, t]|          (1)

(``r_jk``: :mod:`planning.motion_bounds`; ``w_mj``: the trajectory's speed bound on its piece
``m``, :meth:`planning.timing.Trajectory.speed_bounds`), and the environment does not move, so
pair ``p``'s distance at ``t`` is at least

    d_p(t) >= d_p(t_i) - delta_k(t_i, t) - delta_o(t_i, t)      (delta_o = 0 for the scene)  (2)

and a pair beyond ``D`` at least ``D - 2 max_k delta_k``. The step rule: from ``t_i`` advance to
the first ``t`` where, for some pair, the right side of (2) falls to ``FLOOR / 2``, and query
again there; every time in between keeps every pair at least ``FLOOR / 2`` apart. The bound (1)
is summed piece by piece, so a step that ends in a later piece costs no query. The certificate
ends as not proven when a pair is closer than :data:`FLOOR` at a query (with where and how
close; a negative distance is a collision), or when more than ``max_queries`` queries would be
needed.

Units: s, m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.cell import TextileCell
from planning.motion_bounds import motion_bounds
from planning.query import CellQuery
from planning.timing import TimedPath

#: Closest distance (m) a certified trajectory may come to anything; closer at a query ends the
#: certificate as not proven.
FLOOR = 1e-4
#: Influence distance (m) of the distance queries; pairs farther apart are not listed.
INFLUENCE = 0.1
#: Most distance queries one certificate may make.
MAX_QUERIES = 20_000


@dataclass(frozen=True)
class Certificate:
    """The outcome of :func:`certify_trajectory`.

    Attributes:
        proven: every time of the trajectory is collision-free (see the module docstring).
        clearance: the smallest signed distance (m) met at a query (``INFLUENCE`` when nothing
            came nearer); on failure, the distance that ended it.
        queries: distance queries made.
        time: where it ended when not proven (s into the trajectory), else the duration.
        pair: the closest body pair there (robot body, other), or None.
        reason: why it is not proven ("" when it is).
    """

    proven: bool
    clearance: float
    queries: int
    time: float
    pair: tuple[str, str] | None
    reason: str

    @property
    def collides(self) -> bool:
        """A query found two bodies in contact or penetration (distance <= 0)."""
        return not self.proven and self.clearance <= 0.0


def certify_trajectory(
    cell: TextileCell,
    traj: TimedPath,
    query: CellQuery,
    *,
    floor: float = FLOOR,
    influence: float = INFLUENCE,
    max_queries: int = MAX_QUERIES,
) -> Certificate:
    """Prove ``traj`` collision-free in ``query``'s objects (its margin is not used), by
    conservative advancement (module docstring). Never samples: a ``proven`` certificate holds
    for every time in ``[0, traj.duration]``, with respect to the collision geometry as modelled.

    Raises:
        ValueError: ``floor`` or ``influence`` not positive, or ``floor >= influence``.
    """
    if not (0.0 < floor < influence and np.isfinite(influence)):
        raise ValueError(f"need 0 < floor < influence (m), got floor={floor!r}, influence={influence!r}.")
    bounds = motion_bounds(cell, query.attached)
    times, w = traj.speed_bounds()
    spans = np.diff(times)
    geometric = query.with_margin(0.0)
    with cell.checker_for(geometric) as checker:
        return _advance(cell, checker, traj, bounds, times, w, spans, geometric, floor, influence, max_queries)


def _advance(cell, checker, traj, bounds, times, w, spans, geometric, floor, influence, max_queries) -> Certificate:
    """The advancement loop of :func:`certify_trajectory`, with ``checker`` holding the query."""
    unlisted = bounds.any_pair_coefficients
    slack = floor / 2.0
    t, piece, queries, closest = 0.0, 0, 0, float(influence)
    duration, pieces = float(times[-1]), len(w)
    while True:
        c = checker.CalcRobotClearance(traj.position_at(t), influence)
        dist = c.distances()
        robot = np.fromiter(map(int, c.robot_indices()), dtype=int, count=len(dist))
        other = np.fromiter(map(int, c.other_indices()), dtype=int, count=len(dist))
        queries += 1
        if dist.size and float(dist.min()) < floor:
            i = int(np.argmin(dist))
            pair = cell.body_pair_names(int(robot[i]), int(other[i]), geometric)
            d = float(dist[i])
            what = "in contact" if d <= 0 else f"{d * 1000:.3f} mm apart, under the {floor * 1000:g} mm floor"
            return Certificate(False, d, queries, t, pair, f"at t={t:.4f} s {pair[0]} and {pair[1]} are {what}")
        closest = min(closest, float(dist.min())) if dist.size else closest
        coeff, budget = _pair_rates(bounds, robot, other, dist, unlisted, influence)
        budget -= slack
        # Spend the budgets over the pieces, a window at a time, until one runs out.
        while True:
            win = slice(piece, min(piece + _WINDOW, pieces))
            span = spans[win].copy()
            span[0] = float(times[piece + 1]) - t
            rate = w[win] @ coeff.T  # (pieces, pairs): m/s at which each pair's distance can shrink
            used = np.cumsum(rate * span[:, None], axis=0)
            out = np.flatnonzero((used >= budget).any(axis=1))
            if out.size == 0:
                budget = budget - used[-1]
                piece = win.stop
                t = float(times[piece])
                if piece >= pieces:
                    return Certificate(True, closest, queries, duration, None, "")
                continue
            m = int(out[0])
            left = budget - (used[m - 1] if m > 0 else 0.0)
            start = t if m == 0 else float(times[piece + m])
            with np.errstate(divide="ignore"):
                step = float(np.min(np.where(rate[m] > 0, left / rate[m], np.inf)))
            piece += m
            t = min(start + step, float(times[piece + 1]))
            break
        if queries >= max_queries:
            return Certificate(
                False, closest, queries, t, None, f"not proven within {max_queries} distance queries (stopped at t={t:.4f} s)"
            )


#: Pieces of the speed bounds spent per vectorised step of the advancement.
_WINDOW = 32


def _pair_rates(bounds, robot: np.ndarray, other: np.ndarray, dist: np.ndarray, unlisted: np.ndarray, influence: float):
    """Per listed geometry pair and one row for every unlisted pair: the closing-rate
    coefficients (pairs, joints; m/rad) and the distances (m)."""
    rk, ok = bounds.columns(robot), bounds.columns(other)
    coeff = np.vstack([bounds.coefficient_table[rk, ok + 1], unlisted[None, :]])
    return coeff, np.append(dist, influence)
