"""How far any point of a robot body can move per unit of joint motion: the ``r_jk`` bounds of
the collision certificate (:mod:`planning.pipeline.certificate`).

For a serial chain of revolute (and prismatic) joints, the velocity of a point ``p`` fixed in
body ``k`` is, in the world frame W,

    v_p = sum_j qd_j * (w_j x (p - o_j))      (revolute j: unit axis w_j through o_j)
        + sum_j qd_j * u_j                     (prismatic j: unit axis u_j)

over the joints ``j`` between the world and ``k``; so

    |v_p| <= sum_j |qd_j| * r_jk,   r_jk >= dist(p, axis_j) for every p of body k (revolute),
                                    r_jk = 1 (prismatic), r_jk = 0 (j does not move k),

and a joint motion that changes joint ``j`` by at most ``|dq_j|`` moves no point of body ``k``
farther than ``sum_j r_jk |dq_j|`` (m): the displacement is at most the path length, the
integral of ``|v_p|``. Distances from a point to an axis of a joint that is not ``k``'s nearest
depend on the joints in between; ``r_jk`` bounds them with constants by the triangle inequality
along the chain: for ``k``'s nearest moving joint ``L`` (``k`` is rigid with its child),

    r_Lk = max_p dist(p, axis_L)                                   (exact, a constant)
    r_mk = max_p |p - o_L| + sum_{i=m+1}^{L-1} |o_{i+1} - o_i| + dist(o_{m+1}, axis_m)   (m < L)

where ``o_i`` is joint ``i``'s origin (on its axis) and the moving joints of the chain are
``m < m+1 < ... < L`` (measured at home; a prismatic joint between ``m`` and the body adds its
largest travel from home within its limits, the most it can change these distances):
``|o_{i+1} - o_i|`` and ``dist(o_{m+1}, axis_m)`` are constants, both
points being fixed in the body between the two joints. The points ``p`` are a body's collision
geometry, enclosed by the vertices of a convex polytope and a radius: a box's 8 corners, a
cylinder's or an ellipsoid's enclosing box, a capsule's two segment ends plus its radius, a
sphere's centre plus its radius, a mesh's convex hull. The maximum of a distance (a convex
function) over a convex set lies at its vertices, so the bound is over the whole shape.

Units: m per rad (revolute), m per m (prismatic). Computed once per cell and attached object.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere

from planning.cell.model import Cell
from planning.cell.query import AttachedObject

#: Extra relative and absolute slack (m) on every bound: round-off of the frames' products.
BOUND_SLACK = (1e-9, 1e-9)


class UnboundedGeometryError(ValueError):
    """A robot body's collision shape has no bound (a half space): no motion bound exists."""


@dataclass(frozen=True)
class MotionBounds:
    """Per-joint, per-body motion bounds of a cell (with one attached object, or none).

    Attributes:
        body_indices: the robot bodies with collision geometry (Drake ``BodyIndex`` values, as
            ints), in the column order of ``r``; the attached object counts as part of the body
            of the TCP frame.
        r: (joints, bodies) ``r_jk``: m of point motion of body ``k`` per rad of joint ``j``.
        moves: (joints, bodies) bool, joint ``j`` lies between the world and body ``k``.
        lookup: (plant bodies,) int, the column of each of the plant's bodies (-1: not the
            robot's).
    """

    body_indices: tuple[int, ...]
    r: np.ndarray
    moves: np.ndarray
    lookup: np.ndarray

    def columns(self, body_indices: np.ndarray) -> np.ndarray:
        """The columns of ``r`` of Drake ``BodyIndex`` values (ints); -1 for a body that is not
        the robot's (the environment, which does not move)."""
        return self.lookup[body_indices]

    @property
    def coefficient_table(self) -> np.ndarray:
        """(bodies, bodies + 1, joints): :meth:`pair_coefficients` of (column ``k``, column
        ``o``) at ``[k, o + 1]`` (``[k, 0]`` against the environment)."""
        table = self.__dict__.get("_table")
        if table is None:
            n = len(self.body_indices)
            table = np.array([[self.pair_coefficients(k, o) for o in range(-1, n)] for k in range(n)]).reshape(n, n + 1, len(self.r))
            object.__setattr__(self, "_table", table)
        return table

    def pair_coefficients(self, body: int, other: int) -> np.ndarray:
        """Per joint (m/rad), how fast the distance between robot body column ``body`` and
        ``other`` (a column, or -1 for the environment, which does not move) can shrink per
        rad/s of that joint: ``r_j,body`` against the environment; for a self pair, only the
        joints that move one of the two and not the other count (a joint that moves both moves
        them as one rigid body, which keeps their distance),
        ``r_jk [j does not move l] + r_jl [j does not move k]``."""
        if other < 0:
            return self.r[:, body]
        return self.r[:, body] * ~self.moves[:, other] + self.r[:, other] * ~self.moves[:, body]

    def displacement_bound(self, dq: np.ndarray) -> np.ndarray:
        """Largest displacement (m) of any point of each body (column order) for a joint motion
        that changes joint ``j`` by at most ``|dq_j|`` (rad): ``sum_j r_jk |dq_j|``."""
        return np.abs(np.asarray(dq, dtype=float)) @ self.r


def _shape_vertices(shape) -> tuple[np.ndarray, float]:
    """Points (in the geometry's frame, m) whose convex hull, inflated by the returned radius
    (m), encloses the shape."""
    if isinstance(shape, Box):
        h = np.array([shape.width(), shape.depth(), shape.height()]) / 2.0
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h, 0.0
    if isinstance(shape, Cylinder):
        h = np.array([shape.radius(), shape.radius(), shape.length() / 2.0])
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h, 0.0
    if isinstance(shape, Ellipsoid):
        h = np.array([shape.a(), shape.b(), shape.c()])
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h, 0.0
    if isinstance(shape, Capsule):
        return np.array([[0.0, 0.0, -shape.length() / 2.0], [0.0, 0.0, shape.length() / 2.0]]), float(shape.radius())
    if isinstance(shape, Sphere):
        return np.zeros((1, 3)), float(shape.radius())
    if isinstance(shape, (Mesh, Convex)):
        hull = shape.GetConvexHull()
        return np.array([hull.vertex(i) for i in range(hull.num_vertices())]), 0.0
    raise UnboundedGeometryError(f"a robot body has a {type(shape).__name__} collision shape: no bound on how far its points move.")


def _point_axis_distance(points: np.ndarray, origin: np.ndarray, axis: np.ndarray) -> np.ndarray:
    rel = points - origin
    return np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def motion_bounds(cell: Cell, attached: AttachedObject | None = None) -> MotionBounds:
    """The ``r_jk`` bounds of ``cell``'s arm (see the module docstring), with ``attached``
    carried by the TCP frame's body; computed from the model at the home configuration (any
    configuration gives the same constants), cached per cell and attached object.

    Raises:
        UnboundedGeometryError: a robot body has a half-space collision shape.
    """
    per_cell = _CACHE.setdefault(cell, {})
    if attached not in per_cell:
        per_cell[attached] = _compute(cell, attached)
    return per_cell[attached]


def _compute(cell: Cell, attached: AttachedObject | None) -> MotionBounds:
    plant = cell.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, cell.home)
    inspector = cell.inspector
    world = plant.world_frame()
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(cell.arm_instance)]
    inboard = {int(j.child_body().index()): j for j in joints}
    n = cell.num_joints

    # Each body's enclosing points (W, at home) and radii.
    geometry: dict[int, list[tuple[np.ndarray, float]]] = {}
    for b in plant.GetBodyIndices(cell.arm_instance):
        body = plant.get_body(b)
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        for g in plant.GetCollisionGeometriesForBody(body):
            verts, radius = _shape_vertices(inspector.GetShape(g))
            X_BG = inspector.GetPoseInFrame(g)
            geometry.setdefault(int(b), []).append(((X_WB @ X_BG).multiply(verts.T).T, radius))
    if attached is not None:
        tcp = cell.plant.GetFrameByName(cell.config.tcp_frame, cell.arm_instance)
        X_WT = plant.CalcRelativeTransform(context, world, tcp)
        verts, radius = _shape_vertices(attached.shape.drake())
        pts = (X_WT @ attached.X_TO.transform()).multiply(verts.T).T
        geometry.setdefault(int(tcp.body().index()), []).append((pts, radius))

    bodies = tuple(sorted(geometry))
    r = np.zeros((n, len(bodies)))
    moves = np.zeros((n, len(bodies)), dtype=bool)
    for col, b in enumerate(bodies):
        chain = []  # the moving joints from the body towards the world, nearest first
        body_index = b
        while body_index in inboard:
            joint = inboard[body_index]
            if joint.num_positions() == 1:
                chain.append(joint)
            body_index = int(joint.parent_body().index())
        if not chain:
            continue  # welded to the world: it does not move
        frames = [j.frame_on_child().CalcPoseInWorld(context) for j in chain]
        origins = [X.translation() for X in frames]
        axes = [
            X.rotation().multiply(np.asarray(j.revolute_axis() if j.type_name() == "revolute" else j.translation_axis(), dtype=float))
            for j, X in zip(chain, frames)
        ]
        shapes = geometry[b]
        reach = max(float(np.max(np.linalg.norm(pts - origins[0], axis=1))) + rad for pts, rad in shapes)
        along = 0.0  # sum of |o_{i+1} - o_i| from the nearest joint outwards
        slide = 0.0  # how far the prismatic joints nearer the body can move it from where it is at home (m)
        for i, joint in enumerate(chain):
            j = joint.position_start()
            moves[j, col] = True
            if joint.type_name() == "prismatic":
                bound = 1.0
                travel = max(float(cell.upper_limits[j] - cell.home[j]), float(cell.home[j] - cell.lower_limits[j]))
                if not np.isfinite(travel):
                    raise UnboundedGeometryError(f"prismatic joint {joint.name()} has no finite limits: its travel bounds no motion.")
                slide += travel
            elif joint.type_name() != "revolute":
                raise UnboundedGeometryError(
                    f"joint {joint.name()} is a {joint.type_name()} joint: only revolute and prismatic have bounds."
                )
            elif i == 0:
                bound = max(float(np.max(_point_axis_distance(pts, origins[0], axes[0]))) + rad for pts, rad in shapes)
            else:
                if i >= 2:
                    along += float(np.linalg.norm(origins[i - 1] - origins[i - 2]))
                # The distances above are at home; a slide nearer the body changes them by at most its travel.
                bound = reach + along + float(_point_axis_distance(origins[i - 1][None, :], origins[i], axes[i])[0]) + slide
            r[j, col] = bound * (1.0 + BOUND_SLACK[0]) + BOUND_SLACK[1]
    lookup = np.full(plant.num_bodies(), -1, dtype=int)
    lookup[list(bodies)] = np.arange(len(bodies))
    return MotionBounds(bodies, r, moves, lookup)
