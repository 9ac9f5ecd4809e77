"""Lower bounds on the distances between the cell's collision geometries that hold whatever the
accuracy of the distance library: the certificate's queries (:mod:`planning.pipeline.certificate`).

Drake's signed distance between two shapes that are not both boxes or spheres comes from FCL's
GJK, which stops when its steps get small, not when it has found the closest points: measured
against closed forms (``tests/test_distance_bounds.py``), a cube corner a micrometre from a
cylinder's rim reads up to ~1 mm apart, from a convex prism's edge up to ~1.5 mm, from a
capsule up to ~0.15 mm. A proof cannot rest on such a number. It rests instead on the support
function ``h_S(n) = max_{s in S} n . s`` of each shape, exact in closed form for Drake's
primitives and a vertex maximum for a convex hull: for convex sets A and B and any unit vector
``n`` (W),

    distance(A, B) >= -h_A(-n) - h_B(n)                                            (3)

(the two sets lie on either side of a slab of that width across ``n``; for overlapping sets the
right side is at most minus their penetration along ``n``, so it bounds the signed distance
too). Drake's answer supplies the direction: its normal from B to A, close to the best one, so
(3) is close to the true distance (for the rim cases of the tests, a median of 0.1 um below it;
at worst a few mm below, which costs the certificate queries, never soundness); Drake's distance
itself is not used.

Which pairs are asked. A pair whose world-aligned bounding boxes (each shape's enclosing box in
its frame, turned into W: they contain the shapes) are at least the influence distance apart is
at least that far apart; every other pair is asked on its own, so no pair closer than the
influence distance can be missed, whatever the library's broad phase would have left out. A
bound proven at one configuration is reused at the next, less the most the pair can have
closed between them (:class:`DistanceBounds`).

Shapes: boxes, spheres, cylinders, capsules, ellipsoids, convex meshes and meshes (the proximity
engine uses a mesh's convex hull), half spaces. Units: m; directions in W.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, HalfSpace, Mesh, Role, Sphere

from planning.errors import CellModelError


class Support:
    """The support function of one shape in its own frame G: ``h(n) = max_{s in shape} n . s``
    (m per unit of ``n``; G), and a box in G that encloses the shape (:attr:`centre`,
    :attr:`half`, m; infinite for a half space)."""

    def __init__(self, shape) -> None:
        self.unbounded = isinstance(shape, HalfSpace)  # the half space z <= 0 of its frame
        self._vertices = np.zeros((0, 3))
        self.centre = np.zeros(3)
        self._size: tuple[float, ...]
        self.half: np.ndarray
        if isinstance(shape, Box):
            self._kind, self._size = "box", (shape.width() / 2.0, shape.depth() / 2.0, shape.height() / 2.0)
            self.half = np.array(self._size)
        elif isinstance(shape, Sphere):
            self._kind, self._size = "sphere", (shape.radius(),)
            self.half = np.full(3, shape.radius())
        elif isinstance(shape, Cylinder):
            self._kind, self._size = "cylinder", (shape.radius(), shape.length() / 2.0)
            self.half = np.array([shape.radius(), shape.radius(), shape.length() / 2.0])
        elif isinstance(shape, Capsule):
            self._kind, self._size = "capsule", (shape.radius(), shape.length() / 2.0)
            self.half = np.array([shape.radius(), shape.radius(), shape.radius() + shape.length() / 2.0])
        elif isinstance(shape, Ellipsoid):
            self._kind, self._size = "ellipsoid", (shape.a(), shape.b(), shape.c())
            self.half = np.array(self._size)
        elif isinstance(shape, (Convex, Mesh)):
            hull = shape.GetConvexHull()  # scaled as the shape is
            self._kind, self._size = "hull", ()
            self._vertices = np.array([hull.vertex(i) for i in range(hull.num_vertices())], dtype=float)
            low, high = self._vertices.min(axis=0), self._vertices.max(axis=0)
            self.centre, self.half = (low + high) / 2.0, (high - low) / 2.0
        elif self.unbounded:
            self._kind, self._size = "halfspace", ()
            self.half = np.full(3, np.inf)
        else:
            raise CellModelError(
                f"the certificate has no support function for a {type(shape).__name__} collision shape; model it as a box, "
                f"sphere, cylinder, capsule, ellipsoid, convex mesh or half space."
            )

    def __call__(self, n) -> float:
        """``h(n)`` for one direction ``n`` (3 numbers, G)."""
        x, y, z = n
        kind, s = self._kind, self._size
        if kind == "box":
            return abs(x) * s[0] + abs(y) * s[1] + abs(z) * s[2]
        if kind == "sphere":
            return s[0] * math.sqrt(x * x + y * y + z * z)
        if kind == "cylinder":
            return s[0] * math.hypot(x, y) + s[1] * abs(z)
        if kind == "capsule":
            return s[0] * math.sqrt(x * x + y * y + z * z) + s[1] * abs(z)
        if kind == "ellipsoid":
            return math.sqrt((s[0] * x) ** 2 + (s[1] * y) ** 2 + (s[2] * z) ** 2)
        if kind == "hull":
            return float((self._vertices @ np.array([x, y, z])).max())
        return 0.0 if abs(x) <= 1e-12 and abs(y) <= 1e-12 and z >= 0.0 else math.inf  # z <= 0: bounded only along +z


@dataclass(frozen=True)
class PairBounds:
    """One query's lower bounds, one entry per body pair within the influence distance.

    Attributes:
        robot: (pairs,) the robot body of each pair (Drake ``BodyIndex`` values).
        other: (pairs,) the other body (the environment's, or another robot body's).
        lower: (pairs,) the least lower bound (3) over the pair's geometries (m).
        contact: (pairs,) Drake's query found two of the pair's geometries touching or
            penetrating (its distance <= 0).
    """

    robot: np.ndarray
    other: np.ndarray
    lower: np.ndarray
    contact: np.ndarray


_NOTHING_NEAR = PairBounds(np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0), np.zeros(0, dtype=bool))


class DistanceBounds:
    """The bounds (3) of every unfiltered geometry pair of a collision checker with at least one
    robot side, at configurations of its robot. Made inside :meth:`planning.cell.model.Cell.
    checker_for` (the geometry of one query, the attached and fixed objects included) and used
    only inside that block, with the checker it was made from.

    Successive queries reuse what earlier ones proved, by the motion bounds ``motion`` (the
    certificate's, :mod:`planning.pipeline.motion_bounds`): a pair's bound at ``q'`` less the most its
    distance can close between ``q'`` and ``q`` (``sum_j c_j |q_j - q'_j|``, ``c`` the pair's
    closing coefficients per rad) bounds it at ``q``. A pair is looked at again only when that
    falls under the influence distance: first by its bounding boxes at ``q`` (which contain the
    shapes), and when those are closer than the influence distance too, by (3)."""

    def __init__(self, checker, motion) -> None:
        self._checker = checker
        query = checker.model_context().GetQueryObject()
        static = _static_part(checker, query, motion)
        self._ids, self._supports, self._moving, self._body = static.ids, static.supports, static.moving, static.body
        self._first, self._second, self._closing = static.first, static.second, static.closing
        self._centre, self._half = static.centre, static.half
        self._X, self._low, self._high = static.X.copy(), static.low.copy(), static.high.copy()  # poses, bounding boxes (W, m)
        self._known = np.full(len(self._first), -np.inf)  # each pair's proven bound (m) at its reference configuration
        self._ref = np.zeros((len(self._first), len(motion.r)))  # (rad) those configurations

    @property
    def num_pairs(self) -> int:
        """The geometry pairs a query may ask (unfiltered, a robot geometry in each)."""
        return len(self._first)

    def at(self, q: np.ndarray, influence: float) -> PairBounds:
        """The lower bounds of every body pair whose geometries may be closer than ``influence``
        (m) at configuration ``q`` (rad); a pair not listed is at least ``influence`` apart."""
        q = np.asarray(q, dtype=float)
        checker = self._checker
        checker.UpdatePositions(q)
        query = checker.model_context().GetQueryObject()
        reused = self._known - np.einsum("kj,kj->k", np.abs(q[None, :] - self._ref), self._closing)
        stale = np.flatnonzero(reused < influence)
        best: dict[tuple[int, int], tuple[float, bool]] = {}
        if not len(stale):
            return _NOTHING_NEAR
        _place(query, self._ids, self._centre, self._half, self._moving, self._X, self._low, self._high)  # the robot's boxes at q
        first, second = self._first[stale], self._second[stale]
        gap = np.maximum(np.maximum(self._low[second] - self._high[first], self._low[first] - self._high[second]), 0.0)
        gap = np.sqrt(np.einsum("ki,ki->k", gap, gap))
        self._known[stale], self._ref[stale] = gap, q
        for k in stale[gap < influence].tolist():
            i, j = int(self._first[k]), int(self._second[k])
            lower, touching = self._pair(query, i, j)
            self._known[k] = lower  # its reference is q already
            if lower >= influence:
                continue
            key = (self._body[i], self._body[j])
            have = best.get(key, (math.inf, False))
            best[key] = (min(have[0], lower), have[1] or touching)
        keys = list(best)
        return PairBounds(
            robot=np.array([k[0] for k in keys], dtype=int),
            other=np.array([k[1] for k in keys], dtype=int),
            lower=np.array([best[k][0] for k in keys], dtype=float),
            contact=np.array([best[k][1] for k in keys], dtype=bool),
        )

    def _pair(self, query, i: int, j: int) -> tuple[float, bool]:
        """The bound (3) of geometries ``i`` and ``j`` (m), with the direction of Drake's normal
        (a half space's own normal when one is a half space), and whether Drake found them in
        contact."""
        si, sj = self._supports[i], self._supports[j]
        if si.unbounded or sj.unbounded:
            plane, solid = (i, j) if si.unbounded else (j, i)
            Xp, Xs = self._X[plane], self._X[solid]
            n = Xp[:, 2]  # the half space's outward normal (W)
            lower = float(n @ (Xs[:, 3] - Xp[:, 3])) - self._supports[solid](-(Xs[:, :3].T @ n))
            return lower, lower <= 0.0
        pair = query.ComputeSignedDistancePairClosestPoints(self._ids[i], self._ids[j])
        a, b = (i, j) if pair.id_A == self._ids[i] else (j, i)
        return _slab34(self._supports[a], self._X[a], self._supports[b], self._X[b], pair.nhat_BA_W), bool(pair.distance <= 0.0)


def slab_bound(support_A: Support, X_WA, support_B: Support, X_WB, n_BA_W: np.ndarray) -> float:
    """The bound (3): the width (m) of the slab across the unit direction ``n_BA_W`` (W, from B
    to A) that separates shape A (support function ``support_A``, pose ``X_WA``) from shape B;
    a lower bound on their signed distance for any direction, -inf for one that is not finite."""
    RA, RB = X_WA.rotation().matrix(), X_WB.rotation().matrix()
    return _slab(support_A, RA, X_WA.translation(), support_B, RB, X_WB.translation(), np.asarray(n_BA_W, dtype=float))


def _slab(
    support_A: Support, R_A: np.ndarray, p_A: np.ndarray, support_B: Support, R_B: np.ndarray, p_B: np.ndarray, n: np.ndarray
) -> float:
    """:func:`slab_bound` with the poses as rotation matrices and positions (W)."""
    return _slab34(support_A, np.column_stack([R_A, p_A]), support_B, np.column_stack([R_B, p_B]), n)


def _slab34(support_A: Support, X_A: np.ndarray, support_B: Support, X_B: np.ndarray, n) -> float:
    """:func:`slab_bound` with the poses as 3x4 matrices ``[R | p]`` (W)."""
    if np.shape(n) != (3,):
        return -math.inf
    nx, ny, nz = (float(v) for v in n)
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    if not (math.isfinite(length) and length > 0.0):
        return -math.inf
    (a0, a1, a2, a3), (b0, b1, b2, b3) = ((nx * r0 + ny * r1 + nz * r2 for r0, r1, r2 in zip(*X.tolist())) for X in (X_A, X_B))
    low_A = a3 - support_A((-a0, -a1, -a2))  # min over A of n . a  (a0..a2: R_A^T n; a3: n . p_A)
    high_B = b3 + support_B((b0, b1, b2))  # max over B of n . b
    return (low_A - high_B) / length  # support functions are positively homogeneous


@dataclass
class _Static:
    """What :class:`DistanceBounds` reads once per collision geometry (one checker, one state of
    its added shapes) and motion bounds: the geometries, their support functions, the pairs
    and their closing coefficients, the environment's poses and bounding boxes."""

    ids: list
    supports: list[Support]
    moving: np.ndarray
    body: list[int]
    first: np.ndarray
    second: np.ndarray
    closing: np.ndarray
    centre: np.ndarray
    half: np.ndarray
    X: np.ndarray
    low: np.ndarray
    high: np.ndarray


#: The static parts made last, by checker: (checker, its geometry version, motion bounds, part).
_STATIC: dict[int, tuple] = {}


def _static_part(checker, query, motion) -> _Static:
    """The :class:`_Static` of ``checker``'s geometry as it is now (made again when its
    proximity geometry changed: another query's objects) and of ``motion``."""
    inspector = query.inspector()
    version = copy.copy(inspector.geometry_version())  # the inspector's own changes with the geometry
    have = _STATIC.get(id(checker))
    if have is not None and have[0] is checker and have[2] is motion and have[1].IsSameAs(version, Role.kProximity):
        return have[3]
    plant = checker.plant()
    ids = list(inspector.GetAllGeometryIds(Role.kProximity))
    bodies = [plant.GetBodyFromFrameId(inspector.GetFrameId(g)) for g in ids]
    robot = [bool(checker.IsPartOfRobot(b)) for b in bodies]
    supports = [Support(inspector.GetShape(g)) for g in ids]
    pairs = [
        (i, j) if robot[i] else (j, i)  # the robot side first (both robot: in id order)
        for i in range(len(ids))
        for j in range(i + 1, len(ids))
        if (robot[i] or robot[j]) and not inspector.CollisionFiltered(ids[i], ids[j])
    ]
    body = [int(b.index()) for b in bodies]
    first = np.array([p[0] for p in pairs], dtype=int)
    second = np.array([p[1] for p in pairs], dtype=int)
    column = motion.lookup[body]  # robot body column of each geometry (-1: the environment)
    closing = motion.coefficient_table[column[first], column[second] + 1].reshape(-1, len(motion.r))
    n = len(ids)
    static = _Static(
        ids=ids,
        supports=supports,
        moving=np.array([i for i, r in enumerate(robot) if r], dtype=int),
        body=body,
        first=first,
        second=second,
        closing=closing,
        centre=np.array([sup.centre for sup in supports]).reshape(-1, 3),
        half=np.array([sup.half for sup in supports]).reshape(-1, 3),
        X=np.zeros((n, 3, 4)),
        low=np.zeros((n, 3)),
        high=np.zeros((n, 3)),
    )
    # the environment's poses and boxes (the robot's are read at each query)
    _place(query, ids, static.centre, static.half, np.arange(n), static.X, static.low, static.high)
    if len(_STATIC) > 8:
        _STATIC.clear()
    _STATIC[id(checker)] = (checker, version, motion, static)
    return static


def _place(
    query, ids: list, centre: np.ndarray, half: np.ndarray, which: np.ndarray, X: np.ndarray, low: np.ndarray, high: np.ndarray
) -> None:
    """Read the poses of geometries ``which`` (W) into ``X`` and their world bounding boxes
    into ``low`` / ``high``: each one's enclosing box in G (``centre``, ``half``), turned into W
    (``p + R c +- |R| e``; infinite for a half space)."""
    placed = np.array([query.GetPoseInWorld(ids[i]).GetAsMatrix34() for i in which.tolist()]).reshape(-1, 3, 4)
    R = placed[:, :, :3]
    with np.errstate(invalid="ignore"):  # a half space: inf * 0
        extent = (np.abs(R) @ half[which][:, :, None])[:, :, 0]
    middle = placed[:, :, 3] + (R @ centre[which][:, :, None])[:, :, 0]
    lower, upper = middle - extent, middle + extent
    if np.isnan(extent).any():
        lower, upper = np.nan_to_num(lower, nan=-np.inf), np.nan_to_num(upper, nan=np.inf)
    X[which], low[which], high[which] = placed, lower, upper
