"""Conservative sphere coverings of collision shapes: every point of the shape lies inside a sphere.

A shape becomes a convex polytope that contains it (a box its corners, a cylinder a circumscribed
prism, a mesh its convex hull: what Drake's point queries use for a mesh), which is then cut into
pieces: the piece whose ball (around its vertices) sticks out furthest past the polytope's face
planes is halved along its longest extent (in the shape's principal axes), until none sticks
out more than the tolerance or the cap on spheres is reached. A link (long and round) becomes a
chain of spheres along it, as hand-made robot sphere models are. Each piece's ball holds all of
its vertices, centred where it sticks out least past the polytope's faces (:func:`deep_ball`: a
piece of a flat face gets a large ball centred deep inside). A ball around all of a convex
piece's vertices holds the piece, and the pieces together are the polytope, so the covering is
conservative by construction (``tests/test_spheres.py`` also checks it against Drake on random
configurations); how far it sticks out is the price, and what the tolerance bounds.

A sphere is covered by itself, a capsule by spheres along its axis. Units: m; points in the
shape's frame.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import minimize
from scipy.spatial import ConvexHull, QhullError

#: Sides of the prism that stands in for a cylinder (circumscribed: its faces touch the cylinder).
PRISM_SIDES = 16


def enclosing_ball(points: np.ndarray) -> tuple[np.ndarray, float]:
    """A ball holding every point of ``points`` (k, 3): the bounding box's centre and the
    largest distance from it (m)."""
    points = np.asarray(points, dtype=float)
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    return centre, float(np.max(np.linalg.norm(points - centre, axis=1)))


def deep_ball(points: np.ndarray, facets: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The ball holding every point of ``points`` (k, 3) (a piece of a convex polytope) that
    sticks out least past the polytope's face planes ``facets`` (rows n, offset; n . x + offset
    <= 0 inside). Its excess, max over the faces of n . c + offset, plus its radius, is convex in
    the centre c; minimised from :func:`enclosing_ball`'s centre (Nelder-Mead), which moves the
    centre of a piece on the polytope's surface inwards: a larger ball whose cap barely clears
    the face, as hand-made sphere models place them. Returns (centre, radius, excess) (m)."""
    points = np.asarray(points, dtype=float)
    centre0, radius0 = enclosing_ball(points)
    normals, offsets = facets[:, :3], facets[:, 3]

    def excess(c: np.ndarray) -> float:
        return float(np.max(normals @ c + offsets) + np.max(np.linalg.norm(points - c, axis=1)))

    simplex = np.vstack([centre0, centre0 + 0.5 * radius0 * np.eye(3)])  # steps of the piece's size
    found = minimize(
        excess, centre0, method="Nelder-Mead", options={"initial_simplex": simplex, "xatol": 1e-4, "fatol": 1e-5, "maxiter": 300}
    )
    centre = found.x if found.fun < excess(centre0) else centre0
    return centre, float(np.max(np.linalg.norm(points - centre, axis=1))), excess(centre)


def _hull_vertices(points: np.ndarray) -> np.ndarray:
    """The vertices of the convex hull of ``points`` (all of them where the hull is flat)."""
    if len(points) <= 4:
        return points
    try:
        return points[ConvexHull(points).vertices]
    except QhullError:  # flat or degenerate: every point stays (still a superset of the vertices)
        return points


def _facets(points: np.ndarray) -> np.ndarray:
    """The supporting planes of the convex hull of ``points``: rows (n, offset) with n . x +
    offset <= 0 inside (a flat set is thickened by a micrometre first)."""
    try:
        return ConvexHull(points).equations
    except QhullError:
        return ConvexHull(np.vstack([points + 1e-6 * d for d in np.vstack([np.eye(3), -np.eye(3)])])).equations


def _clip(points: np.ndarray, axis: np.ndarray, cut: float) -> tuple[np.ndarray, np.ndarray]:
    """The two halves of the convex hull of ``points`` cut by the plane ``axis . x = cut``, each
    as points whose hull it is: the points on its side and where every segment between two
    points on opposite sides crosses the plane (the hull's edges among them)."""
    s = points @ axis - cut
    below, above = points[s <= 0.0], points[s >= 0.0]
    lo, hi = np.nonzero(s < 0.0)[0], np.nonzero(s > 0.0)[0]
    if len(lo) and len(hi):
        a, b = points[lo][:, None, :], points[hi][None, :, :]
        sa, sb = s[lo][:, None, None], s[hi][None, :, None]
        crossing = (a + (b - a) * (sa / (sa - sb))).reshape(-1, 3)
        below, above = np.vstack([below, crossing]), np.vstack([above, crossing])
    return _hull_vertices(below), _hull_vertices(above)


def _axes(points: np.ndarray) -> np.ndarray:
    """Principal axes (rows) of ``points``: the directions a piece is cut along."""
    _, _, vt = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)
    if vt.shape[0] < 3:  # fewer than 3 independent directions: complete to a frame
        vt = np.linalg.qr(np.vstack([vt, np.eye(3)]).T)[0].T[:3]
    return vt


def cover_convex(points: np.ndarray, tolerance: float, max_spheres: int) -> tuple[np.ndarray, np.ndarray]:
    """Spheres covering the convex hull of ``points`` (k, 3): centres (m, the points' frame) and
    radii (m). The piece whose ball sticks out most past the hull's face planes is cut in half
    along its longest extent until no ball sticks out more than ``tolerance`` (m) or there are
    ``max_spheres`` spheres."""
    if tolerance <= 0 or max_spheres < 1:
        raise ValueError(f"a covering needs a positive tolerance (m) and at least one sphere, got {tolerance!r}, {max_spheres!r}.")
    points = _hull_vertices(np.asarray(points, dtype=float).reshape(-1, 3))
    axes, facets = _axes(points), _facets(points)
    heap: list[tuple[float, int, np.ndarray, np.ndarray, float]] = []
    serial = itertools.count()  # ties go to the older piece (never compare arrays)

    def push(piece: np.ndarray) -> None:
        centre, radius, excess = deep_ball(piece, facets)
        heapq.heappush(heap, (-excess, next(serial), piece, centre, radius))

    push(points)
    while len(heap) < max_spheres and -heap[0][0] > tolerance:
        _, _, piece, _, _ = heapq.heappop(heap)
        proj = piece @ axes.T
        longest = int(np.argmax(proj.max(axis=0) - proj.min(axis=0)))
        below, above = _clip(piece, axes[longest], 0.5 * (proj[:, longest].min() + proj[:, longest].max()))
        push(below)
        push(above)
    return np.array([h[3] for h in heap]).reshape(-1, 3), np.array([h[4] for h in heap], dtype=float)


def box_corners(size: Sequence[float]) -> np.ndarray:
    """The 8 corners of a box of full edge lengths ``size`` (m) centred on its frame."""
    h = 0.5 * np.asarray(size, dtype=float)
    return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float) * h


def prism_corners(radius: float, length: float, sides: int = PRISM_SIDES) -> np.ndarray:
    """The corners of a ``sides``-sided prism circumscribing a cylinder of ``radius`` and
    ``length`` (m) along z, centred on its frame (its faces touch the cylinder)."""
    outer = radius / math.cos(math.pi / sides)
    angles = 2 * math.pi * np.arange(sides) / sides
    ring = np.column_stack([outer * np.cos(angles), outer * np.sin(angles)])
    return np.vstack([np.column_stack([ring, np.full(sides, z)]) for z in (-0.5 * length, 0.5 * length)])


def cover_capsule(radius: float, length: float, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Spheres of radius ``radius + tolerance`` (m) along a capsule's axis (z, its cylindrical
    part ``length`` m long) that cover it: spaced so that their circles where two meet hold the
    capsule's cross-section; the end spheres centred on the axis's ends hold its caps."""
    big = radius + tolerance
    spacing = 2.0 * math.sqrt(big * big - radius * radius)
    n = max(2, math.ceil(length / spacing) + 1)
    z = np.linspace(-0.5 * length, 0.5 * length, n)
    return np.column_stack([np.zeros(n), np.zeros(n), z]), np.full(n, big)


def sphere_tree(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A bounding-ball tree over the spheres of one covering: a state check tests a node's ball
    first and its children only where it reaches something, so a shape's spheres cost about
    the log of their number near an obstacle and one test away from it.

    Built top down: a node's spheres are split at the median of their centres along the axis of
    largest spread; a node's ball holds all of its spheres (the midpoint of their extents, the
    largest reach from it), so a node clear of an obstacle clears every sphere below it, and a
    leaf is one sphere of the covering, exactly. Nodes in preorder, the root first.

    Returns:
        (centres (k, 3) m, radii (k,) m, children (k, 2): each node's two children as indices
        into the tree, (-1, -1) for a leaf); k = 2 len(radii) - 1.
    """
    centres = np.asarray(centres, dtype=float).reshape(-1, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if not len(radii):
        return np.zeros((0, 3)), np.zeros(0), np.zeros((0, 2), dtype=np.int64)
    node_c: list[np.ndarray] = []
    node_r: list[float] = []
    children: list[list[int]] = []

    def build(idx: np.ndarray) -> int:
        c, r = centres[idx], radii[idx]
        node = len(node_r)
        if len(idx) == 1:
            node_c.append(c[0])
            node_r.append(float(r[0]))
            children.append([-1, -1])
            return node
        centre = 0.5 * ((c - r[:, None]).min(axis=0) + (c + r[:, None]).max(axis=0))
        node_c.append(centre)
        node_r.append(float(np.max(np.linalg.norm(c - centre, axis=1) + r)))
        children.append([-1, -1])
        axis = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
        order = idx[np.argsort(c[:, axis], kind="stable")]
        half = len(order) // 2
        children[node] = [build(order[:half]), build(order[half:])]
        return node

    build(np.arange(len(radii)))
    return np.array(node_c).reshape(-1, 3), np.array(node_r, dtype=float), np.array(children, dtype=np.int64).reshape(-1, 2)
