"""A collision-free certificate for a timed trajectory: conservative advancement along time.

What it proves, and with respect to what: that no point of the arm's collision geometry (and
of the object it carries) touches the cell's collision geometry (the scene and the query's
fixed objects) or another link of the arm that the cell checks against it, at any time of
``[0, duration]``: the geometry as modelled in ``models/``, not the real cell. It does not use
the planning margin: contact is the line.

How. At a time ``t_i`` :class:`planning.pipeline.distance_bounds.DistanceBounds` gives, for every body
pair ``p = (k, o)`` that may be within the influence distance ``D`` (m), a lower bound
``d_p(t_i)`` on its distance that holds whatever the accuracy of Drake's distance library
(support functions along Drake's normal); every other pair is at least ``D`` apart. Between ``t_i`` and ``t``, no point of
robot body ``k`` moves farther than

    delta_k(t_i, t) = sum_j r_jk * integral_{t_i}^{t} |qd_j| dt
                   <= sum_j r_jk * sum_pieces w_mj * |piece_m  n  [t_i, t]|          (1)

(``r_jk``: :mod:`planning.pipeline.motion_bounds`; ``w_mj``: the trajectory's speed bound on its piece
``m``, :meth:`planning.pipeline.timing.Trajectory.speed_bounds`), and the environment does not move, so
pair ``p``'s distance at ``t`` is at least

    d_p(t) >= d_p(t_i) - delta_k(t_i, t) - delta_o(t_i, t)      (delta_o = 0 for the scene)  (2)

and a pair beyond ``D`` at least ``D`` less the largest right-side closing of any pair (the
bound summed with, in each piece, the fastest pair's rate). The step rule: from ``t_i`` advance to
the first ``t`` where, for some pair, the right side of (2) falls to ``FLOOR / 2``, and query
again there; every time in between keeps every pair at least ``FLOOR / 2`` apart. The bound (1)
is summed piece by piece, so a step that ends in a later piece costs no query. The certificate
ends as not proven when a pair's bound is under :data:`FLOOR` at a query (with where and how
close; when Drake finds the pair touching or penetrating, a collision), or when more than
``max_queries`` queries would be needed.

Assumptions, each met: the shapes are convex (Drake's proximity engine uses a mesh's convex
hull); the bounds (1) hold for the cell's joints (:mod:`planning.pipeline.motion_bounds`: revolute and
prismatic, others refused by name); a query's bound is a true lower bound (3) of
:mod:`planning.pipeline.distance_bounds` (exact support functions; no error allowance is needed).

The same advancement proves a straight joint-space segment (:func:`certify_segment`, along its
length in place of time, with a margin): the shortcutter's edge check.

Units: s, m, rad.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from planning.cell.model import Cell
from planning.cell.query import CellQuery
from planning.pipeline.distance_bounds import DistanceBounds, PairBounds
from planning.pipeline.motion_bounds import motion_bounds
from planning.pipeline.timing import TimedPath

#: Closest distance (m) a certified trajectory may come to anything; closer at a query ends the
#: certificate as not proven.
FLOOR = 1e-4
#: Influence distance (m) of the distance queries; pairs farther apart are not listed.
INFLUENCE = 0.05
#: Most distance queries one certificate may make.
MAX_QUERIES = 20_000


@dataclass(frozen=True)
class Certificate:
    """The outcome of :func:`certify_trajectory`.

    Attributes:
        proven: every time of the trajectory is collision-free (see the module docstring).
        clearance: the smallest lower bound on a signed distance (m) met at a query
            (``INFLUENCE`` when nothing came nearer); on failure, the bound that ended it.
        queries: distance queries made.
        time: where it ended when not proven (s into the trajectory; rad along a segment),
            else the duration (the segment's length).
        pair: the closest body pair there (robot body, other), or None.
        reason: why it is not proven ("" when it is).
        contact: the query that ended it found the pair touching or penetrating.
    """

    proven: bool
    clearance: float
    queries: int
    time: float
    pair: tuple[str, str] | None
    reason: str
    contact: bool = False

    @property
    def collides(self) -> bool:
        """A query found two bodies in contact or penetration (Drake's distance <= 0)."""
        return not self.proven and self.contact


def certify_trajectory(
    cell: Cell,
    traj: TimedPath,
    query: CellQuery,
    *,
    floor: float | None = None,
    influence: float = INFLUENCE,
    max_queries: int = MAX_QUERIES,
) -> Certificate:
    """Prove ``traj`` collision-free in ``query``'s objects (its margin is not used), by
    conservative advancement (module docstring). Never samples: a ``proven`` certificate holds
    for every time in ``[0, traj.duration]``, with respect to the collision geometry as modelled.

    ``floor`` (m) defaults to :func:`end_floor`: :data:`FLOOR`, or less where the trajectory
    starts or ends closer than that to something (a benchmark's grasp beside its object).

    Raises:
        ValueError: ``floor`` or ``influence`` not positive, or ``floor >= influence``.
    """
    if floor is None:
        floor = end_floor(cell, traj.position_at(0.0), traj.position_at(traj.duration), query)
        if floor <= 0.0:
            return Certificate(False, floor, 1, 0.0, None, "an end of the trajectory touches or penetrates", contact=True)
    return _certify(cell, traj, query, 0.0, floor, influence, max_queries)


def end_floor(cell: Cell, start: np.ndarray, end: np.ndarray, query: CellQuery) -> float:
    """The certificate's floor (m) for a motion from ``start`` to ``end`` (rad): :data:`FLOOR`,
    or half the smaller clearance of the two ends where that is less. A motion must reach its
    ends, so an end 0.09 mm from an object (MotionBenchMaker's UR5 grasps) could never be
    proven at a 0.1 mm floor; half its clearance still proves a positive distance everywhere.
    An end in contact gives its signed distance (<= 0): no floor, the motion collides there."""
    ends = cell.clearance_batch([start, end], query.with_margin(0.0), influence_distance=FLOOR)
    return float(min(FLOOR, 0.5 * float(np.min(ends))))


@dataclass(frozen=True)
class StraightSegment:
    """The straight joint-space segment ``start -> goal`` (rad) as a motion along its own
    length ``s`` (rad, 0 to :attr:`duration`): what the advancement reads of a timed path,
    with ``s`` in place of the time. Its speed bound is exact: ``|dq_j/ds| = |u_j|``."""

    start: np.ndarray
    goal: np.ndarray

    @property
    def duration(self) -> float:
        """The segment's length (rad, joint-space L2)."""
        return float(np.linalg.norm(self.goal - self.start))

    def speed_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """One piece, ``[0, length]``, with ``|dq_j/ds|`` (rad per rad of ``s``)."""
        length = self.duration
        rate = np.abs(self.goal - self.start) / length if length > 0 else np.zeros_like(self.start)
        return np.array([0.0, length]), rate[None, :]

    def position_at(self, s: float) -> np.ndarray:
        """The configuration (rad) at ``s`` rad along the segment (clipped to its ends)."""
        length = self.duration
        return self.start + (self.goal - self.start) * (min(max(float(s), 0.0), length) / length if length > 0 else 0.0)


def certify_segment(
    cell: Cell,
    start: np.ndarray,
    goal: np.ndarray,
    query: CellQuery,
    *,
    margin: float = 0.0,
    floor: float = FLOOR,
    influence: float | None = None,
    max_queries: int = MAX_QUERIES,
    distances: str = "bounds",
) -> Certificate:
    """Prove that every configuration of the straight joint-space segment ``start -> goal``
    (rad) keeps at least ``margin`` (m) from everything in ``query``'s objects (its own margin
    is not used), by the same advancement as :func:`certify_trajectory`, along the segment's
    length instead of time (:class:`StraightSegment`): a query closer than ``margin + floor``
    ends it as not proven. The certificate's :attr:`Certificate.time` is then the length (rad)
    along the segment where it ended. ``influence`` (m) defaults to :data:`INFLUENCE` beyond
    the margin.

    ``distances="drake"`` advances on Drake's distances as they are (``CalcRobotClearance``)
    instead of the bounds of :mod:`planning.pipeline.distance_bounds`: about 3x faster, and not a proof
    (near a curved shape Drake's distance can read up to ~1.5 mm too far). The shortcutter uses
    it for its edges, whose margin exceeds that error, and whose trajectory is then proven by
    :func:`certify_trajectory`.

    Raises:
        ConfigurationError: ``start`` or ``goal`` is not a configuration of the cell.
        ValueError: ``margin`` negative, ``floor`` or ``influence`` not positive, or
            ``margin + floor >= influence``.
    """
    a, b = cell.check_configuration(start, name="start"), cell.check_configuration(goal, name="goal")
    if not (np.isfinite(margin) and margin >= 0.0):
        raise ValueError(f"margin must be a distance >= 0 in m, got {margin!r}.")
    if distances not in ("bounds", "drake"):
        raise ValueError(f"distances must be 'bounds' or 'drake', got {distances!r}.")
    reach = INFLUENCE + float(margin) if influence is None else influence
    return _certify(cell, StraightSegment(a, b), query, float(margin), floor, reach, max_queries, distances)


class _DrakeDistances:
    """Drake's distances by body pair as :class:`planning.pipeline.distance_bounds.PairBounds` (not lower
    bounds: see :func:`certify_segment`'s ``distances``)."""

    def __init__(self, checker) -> None:
        self._checker = checker

    def at(self, q: np.ndarray, influence: float) -> PairBounds:
        c = self._checker.CalcRobotClearance(q, influence)
        d = np.asarray(c.distances(), dtype=float)
        return PairBounds(np.asarray(c.robot_indices(), dtype=int), np.asarray(c.other_indices(), dtype=int), d, d <= 0.0)


def _certify(
    cell: Cell, motion, query: CellQuery, margin: float, floor: float, influence: float, max_queries: int, distances: str = "bounds"
) -> Certificate:
    """The advancement of a timed path or a :class:`StraightSegment` (``motion``), each pair
    kept at least ``margin + floor`` (m) apart at the queries."""
    if not (0.0 < floor and margin + floor < influence and np.isfinite(influence)):
        raise ValueError(
            f"need 0 < floor and margin + floor < influence (m), got floor={floor!r}, margin={margin!r}, influence={influence!r}."
        )
    bounds = motion_bounds(cell, query.attached)
    times, w = motion.speed_bounds()
    if len(w) == 0:
        raise ValueError("the trajectory has no pieces to certify (its speed bounds are empty).")
    closing = _ClosingBounds(bounds, times, w, influence)
    geometric = query.with_margin(0.0)
    with cell.checker_for(geometric) as checker:
        source = DistanceBounds(checker, bounds) if distances == "bounds" else _DrakeDistances(checker)
        return _advance(cell, source, motion, closing, geometric, margin, floor, influence, max_queries)


def _advance(
    cell, bounds: DistanceBounds | _DrakeDistances, traj, closing: _ClosingBounds, geometric, margin, floor, influence, max_queries
) -> Certificate:
    """The advancement of :func:`certify_trajectory`, with ``bounds`` made in the query.

    A query at ``t_q`` proves an interval around it, backwards as well as forwards: the bound
    (1) holds for ``[t, t_q]`` as for ``[t_q, t]``. The proven intervals must cover
    ``[0, duration]`` from 0 on: each query after the first is placed ahead of the covered part,
    by 0.9 of the previous query's forward reach, so that its backward reach meets the cover
    (about twice the time per query of a forward-only advancement); when it does not, the next
    query is made at the cover's end, whose interval always extends it, and the missed query's
    interval is kept for when the cover reaches it."""
    least, slack = margin + floor, margin + floor / 2.0
    duration = closing.duration
    lookup, stride, unlisted = closing.lookup, closing.stride, closing.unlisted
    covered, t_q, queries, closest, ahead = 0.0, 0.0, 0, float(influence), 0.0
    island: tuple[float, float] | None = None
    while True:
        c = bounds.at(traj.position_at(t_q), influence)
        queries += 1
        budget = {unlisted: influence - slack}  # per pair type, its smallest distance less the slack (m)
        if len(c.lower):
            i = int(np.argmin(c.lower))
            d = float(c.lower[i])
            if d < least:
                pair = cell.body_pair_names(int(c.robot[i]), int(c.other[i]), geometric, traj.position_at(t_q))
                touching = bool(c.contact[i])
                what = "in contact" if touching else f"not proven {least * 1000:g} mm apart (at least {max(d, 0.0) * 1000:.3f} mm)"
                return Certificate(False, d, queries, t_q, pair, f"at {_where(traj, t_q)} {pair[0]} and {pair[1]} are {what}", touching)
            closest = min(closest, d)
            for r, o, d in zip(c.robot.tolist(), c.other.tolist(), c.lower.tolist()):
                kind = lookup[r] * stride + lookup[o] + 1
                budget[kind] = min(budget.get(kind, np.inf), d - slack)
        back = closing.reach_back(t_q, budget) if t_q > covered else t_q
        forward = closing.reach_forward(t_q, budget)
        if back <= covered:
            ahead = forward - t_q
            covered = forward
            if island is not None and island[0] <= covered:
                covered, island = max(covered, island[1]), None
            if covered >= duration:
                return Certificate(True, closest, queries, duration, None, "")
            t_q = min(covered + 0.9 * ahead, duration)
        else:  # a gap before it: prove forwards from the cover's end, keep this interval
            island = (back, forward) if island is None or back < island[0] else island
            t_q = covered
        if queries >= max_queries:
            return Certificate(
                False,
                closest,
                queries,
                covered,
                None,
                f"not proven within {max_queries} distance queries (proven up to {_where(traj, covered)})",
            )


def _where(motion, x: float) -> str:
    """A place on a trajectory (``x`` s) or along a :class:`StraightSegment` (``x`` rad)."""
    return f"s={x:.4f} rad along the segment" if isinstance(motion, StraightSegment) else f"t={x:.4f} s"


class _ClosingBounds:
    """For every body-pair type and the trajectory's speed-bound pieces, the bound (1) on how
    far the pair's distance can have closed since t = 0: ``closed[p][b]`` (m) at piece
    boundary ``b``, growing at ``rates[p][b]`` (m/s) through piece ``b``, so that the closing
    between two times is the difference of the piecewise-linear, non-decreasing ``closed[p]``
    at them.

    Pair type ``k * stride + o + 1`` is robot body column ``k`` against column ``o`` (-1: the
    environment); the last type, :attr:`unlisted`, grows at the largest rate of any type in
    each piece and stands for the pairs a query does not list. A query lists a few types, so
    their rows are made (as Python lists, searched with :mod:`bisect`) when first asked for."""

    def __init__(self, bounds, times: np.ndarray, w: np.ndarray, influence: float) -> None:
        n = len(bounds.body_indices)
        self._table = bounds.coefficient_table.reshape(n * (n + 1), -1)  # (types, joints), m/rad
        self._w, self._spans = w, np.diff(times)
        self.times = np.asarray(times, dtype=float).tolist()
        self.duration, self.pieces = self.times[-1], len(w)
        self.lookup = bounds.lookup.tolist()
        self.stride, self.unlisted = n + 1, len(self._table)
        self._rows: dict[int, tuple[list[float], list[float]]] = {}

    def _row(self, kind: int) -> tuple[list[float], list[float]]:
        row = self._rows.get(kind)
        if row is None:
            if kind == self.unlisted:
                rates = (self._table @ self._w.T).max(axis=0) if len(self._table) else np.zeros(self.pieces)
            else:
                rates = self._w @ self._table[kind]
            closed = np.concatenate([[0.0], np.cumsum(rates * self._spans)])
            row = self._rows[kind] = (closed.tolist(), rates.tolist())
        return row

    def _piece(self, t_q: float) -> int:
        return min(max(bisect.bisect_right(self.times, t_q) - 1, 0), self.pieces - 1)

    def reach_forward(self, t_q: float, budget: dict[int, float]) -> float:
        """The latest time (s) up to which, from ``t_q`` (s) on, no pair type closes by its
        ``budget`` (m, by type)."""
        times, piece, reach = self.times, self._piece(t_q), self.duration
        for kind, room in budget.items():
            closed, rates = self._row(kind)
            at_q = closed[piece] + rates[piece] * (t_q - times[piece])
            limit = at_q + room
            first = bisect.bisect_right(closed, limit)  # the first boundary past the limit
            if first > self.pieces:
                continue
            e = first - 1  # crossed in piece e >= piece
            start_t, start = (t_q, at_q) if e == piece else (times[e], closed[e])
            reach = min(reach, start_t + max(limit - start, 0.0) / rates[e], times[first])
        return reach

    def reach_back(self, t_q: float, budget: dict[int, float]) -> float:
        """The earliest time (s) down from which, to ``t_q`` (s), no pair type closes by its
        ``budget`` (m, by type)."""
        times, piece, reach = self.times, self._piece(t_q), 0.0
        for kind, room in budget.items():
            closed, rates = self._row(kind)
            at_q = closed[piece] + rates[piece] * (t_q - times[piece])
            limit = at_q - room
            b = bisect.bisect_left(closed, limit) - 1  # the last boundary before the limit
            if b < 0:
                continue
            end_t, end = (t_q, at_q) if b == piece else (times[b + 1], closed[b + 1])  # crossed in piece b <= piece
            reach = max(reach, end_t - max(end - limit, 0.0) / rates[b], times[b])
        return reach
