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
    if len(w) == 0:
        raise ValueError("the trajectory has no pieces to certify (its speed bounds are empty).")
    geometric = query.with_margin(0.0)
    with cell.checker_for(geometric) as checker:
        return _advance(cell, checker, traj, bounds, times, w, spans, geometric, floor, influence, max_queries)


def _advance(cell, checker, traj, bounds, times, w, spans, geometric, floor, influence, max_queries) -> Certificate:
    """The advancement of :func:`certify_trajectory`, with ``checker`` holding the query.

    A query at ``t_q`` proves an interval around it, backwards as well as forwards: the bound
    (1) holds for ``[t, t_q]`` as for ``[t_q, t]``. The proven intervals must cover
    ``[0, duration]`` from 0 on: each query after the first is placed ahead of the covered part,
    by 0.9 of the previous query's forward reach, so that its backward reach meets the cover
    (about twice the time per query of a forward-only advancement); when it does not, the next
    query is made at the cover's end, whose interval always extends it, and the missed query's
    interval is kept for when the cover reaches it."""
    unlisted = bounds.any_pair_coefficients
    slack = floor / 2.0
    excursion = np.vstack([np.zeros(w.shape[1]), np.cumsum(w * spans[:, None], axis=0)])  # (pieces + 1, joints), rad
    duration = float(times[-1])
    covered, t_q, queries, closest, ahead = 0.0, 0.0, 0, float(influence), 0.0
    island: tuple[float, float] | None = None
    while True:
        c = checker.CalcRobotClearance(traj.position_at(t_q), influence)
        dist = c.distances()
        robot = np.fromiter(map(int, c.robot_indices()), dtype=int, count=len(dist))
        other = np.fromiter(map(int, c.other_indices()), dtype=int, count=len(dist))
        queries += 1
        if dist.size and float(dist.min()) < floor:
            i = int(np.argmin(dist))
            pair = cell.body_pair_names(int(robot[i]), int(other[i]), geometric)
            d = float(dist[i])
            what = "in contact" if d <= 0 else f"{d * 1000:.3f} mm apart, under the {floor * 1000:g} mm floor"
            return Certificate(False, d, queries, t_q, pair, f"at t={t_q:.4f} s {pair[0]} and {pair[1]} are {what}")
        closest = min(closest, float(dist.min())) if dist.size else closest
        coeff, budget = _pair_rates(bounds, robot, other, dist, unlisted, influence)
        budget -= slack
        piece = min(max(int(np.searchsorted(times, t_q, side="right")) - 1, 0), len(w) - 1)
        at_q = excursion[piece] + w[piece] * (t_q - times[piece])
        back = _reach_back(times, w, excursion, piece, t_q, at_q, coeff, budget) if t_q > covered else t_q
        if back <= covered:
            forward = _reach_forward(times, w, excursion, piece, t_q, at_q, coeff, budget)
            ahead = forward - t_q
            covered = forward
            if island is not None and island[0] <= covered:
                covered, island = max(covered, island[1]), None
            if covered >= duration:
                return Certificate(True, closest, queries, duration, None, "")
            t_q = min(covered + 0.9 * ahead, duration)
        else:  # a gap before it: prove forwards from the cover's end, keep this interval
            forward = _reach_forward(times, w, excursion, piece, t_q, at_q, coeff, budget)
            island = (back, forward) if island is None or back < island[0] else island
            t_q = covered
        if queries >= max_queries:
            return Certificate(
                False, closest, queries, covered, None, f"not proven within {max_queries} distance queries (proven up to t={covered:.4f} s)"
            )


#: Piece boundaries examined per vectorised step of a reach.
_WINDOW = 32


def _reach_forward(times, w, excursion, piece, t_q, at_q, coeff, budget) -> float:
    """The latest time (s) up to which, from ``t_q`` on, no pair's bound (1) uses up its budget."""
    pieces = len(w)
    b = piece + 1
    while b <= pieces:
        rows = slice(b, min(b + _WINDOW, pieces + 1))
        used = (excursion[rows] - at_q) @ coeff.T  # (boundaries, pairs): m of closing
        over = np.flatnonzero((used > budget).any(axis=1))
        if over.size == 0:
            b = rows.stop
            continue
        end = b + int(over[0])  # the budget runs out inside piece end - 1
        start_t = max(float(times[end - 1]), t_q)
        start_used = coeff @ (excursion[end - 1] - at_q) if end - 1 > piece else np.zeros(len(budget))
        rate = coeff @ w[end - 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            step = float(np.min(np.where(rate > 0, (budget - start_used) / rate, np.inf)))
        return min(start_t + max(step, 0.0), float(times[end]))
    return float(times[-1])


def _reach_back(times, w, excursion, piece, t_q, at_q, coeff, budget) -> float:
    """The earliest time (s) down from which, to ``t_q``, no pair's bound (1) uses up its budget."""
    b = piece
    while b >= 0:
        rows = np.arange(b, max(b - _WINDOW, -1), -1)
        used = (at_q - excursion[rows]) @ coeff.T
        over = np.flatnonzero((used > budget).any(axis=1))
        if over.size == 0:
            b = int(rows[-1]) - 1
            continue
        first = int(rows[over[0]])  # the budget runs out inside piece first
        end_t = min(float(times[first + 1]), t_q)
        end_used = coeff @ (at_q - excursion[first + 1]) if first < piece else np.zeros(len(budget))
        rate = coeff @ w[first]
        with np.errstate(divide="ignore", invalid="ignore"):
            step = float(np.min(np.where(rate > 0, (budget - end_used) / rate, np.inf)))
        return max(end_t - max(step, 0.0), float(times[first]))
    return 0.0


def _pair_rates(bounds, robot: np.ndarray, other: np.ndarray, dist: np.ndarray, unlisted: np.ndarray, influence: float):
    """Per listed geometry pair and one row for every unlisted pair: the closing-rate
    coefficients (pairs, joints; m/rad) and the distances (m)."""
    rk, ok = bounds.columns(robot), bounds.columns(other)
    coeff = np.vstack([bounds.coefficient_table[rk, ok + 1], unlisted[None, :]])
    return coeff, np.append(dist, influence)
