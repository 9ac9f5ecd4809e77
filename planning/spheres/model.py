"""The sphere model of a cell's robot: a conservative covering of its collision geometry, its
kinematic chain as arrays, and the scene it is checked against, ready for compiled checks.

:func:`sphere_model` builds a :class:`SphereModel` from a :class:`planning.cell.model.Cell`
(cached in the cell folder's ``.cache/spheres/``, named by the cell's fingerprint, so a model of
an edited cell is never read); :meth:`SphereModel.scene` adds a task's query (its standing
objects, the carried object's spheres on the TCP body, the margin) and gives the
:class:`SphereScene` that :mod:`planning.spheres.kernels` checks.

Semantics follow the cell's Drake collision checker: a robot body is tested against the
environment and against other robot bodies exactly where the checker's filtered-collision
matrix does not filter the pair; the query's margin is kept from the environment and its self
margin between robot pairs (0, contact, unless the cell sets ``planning_self_margin``). The environment's shapes are kept exact (box, cylinder, sphere, capsule,
half space; a mesh as a box around its convex hull), so the model is conservative as long as the
robot's spheres are: a configuration it calls free is free for Drake (tested in
``tests/test_spheres.py``). Units: m, rad; poses as 4x4 homogeneous transforms.
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, HalfSpace, Mesh, Role, Sphere
from pydrake.multibody.tree import BodyIndex

from planning.cell.model import Cell
from planning.cell.query import EMPTY_QUERY, AttachedObject, CellQuery, Shape
from planning.files import atomic_path
from planning.spheres import covering
from planning.spheres.covering import box_corners, cover_capsule, cover_convex, prism_corners, sphere_tree
from planning.spheres.kernels import body_poses, workspace

#: The default covering tolerance (m): how far a sphere may stick out past its piece of a link.
DEFAULT_TOLERANCE = 0.001
#: The most spheres a single collision shape gets.
DEFAULT_MAX_SPHERES = 256
#: A digest of the code that builds a model (this module and the covering's): part of a cached
#: model's name and content, so a model another version of the code made is never read.
BUILD_CODE = hashlib.sha256(Path(__file__).read_bytes() + Path(covering.__file__).read_bytes()).hexdigest()[:12]

#: How many carried objects' robot sides a model keeps (a move carries one object).
MAX_ROBOT_PARTS = 16

#: Obstacle kinds in :attr:`SphereScene.obstacle_kind` (the kernels' switch).
BOX, CYLINDER, SPHERE, CAPSULE, HALFSPACE = 0, 1, 2, 3, 4

#: Joint kinds in :attr:`SphereModel.joint_kind`.
WELD, REVOLUTE, PRISMATIC = 0, 1, 2


class SphereModelError(ValueError):
    """The cell's robot has a joint or a shape the sphere model cannot represent; says which."""


def _transform(X) -> np.ndarray:
    return np.asarray(X.GetAsMatrix4(), dtype=float)


@dataclass(frozen=True)
class SphereModel:
    """A cell's robot as spheres on a kinematic chain, and its fixed environment as primitives.

    Attributes:
        fingerprint: the cell's fingerprint this model was made for.
        tolerance: the covering tolerance (m).
        body_names: the robot's bodies, parents before children.
        parent: each body's parent in ``body_names`` (-1: the world).
        joint_kind: each body's inboard joint (:data:`WELD`, :data:`REVOLUTE`, :data:`PRISMATIC`).
        X_PF: (nb, 4, 4) the inboard joint's frame F in the parent body (the world for roots).
        X_MC: (nb, 4, 4) the body's frame in the joint's frame M (the inverse of M in the body).
        X_FM0: (nb, 4, 4) a weld's fixed X_FM (identity for moving joints).
        axis: (nb, 3) a moving joint's unit axis, in F.
        q_index: (nb,) the joint's position in q (-1 for welds).
        sphere_geom: (ns,) each sphere's collision shape (an index into ``geom_body``).
        centres: (ns, 3) sphere centres in their body's frame (m).
        radii: (ns,) sphere radii (m).
        geom_body: (ng,) each robot collision shape's body.
        geom_names: each shape's name, as the cell names it (body and geometry).
        node_start: (ng + 1,) each shape's run of bounding-ball tree nodes (its root first).
        node_centres, node_radii: (nn, 3) (nn,) the tree nodes' balls, in their body's frame (m).
        node_children: (nn, 2) each node's children as offsets from its shape's root (-1: a
            leaf, one sphere); :func:`planning.spheres.covering.sphere_tree`.
        self_pairs: (npairs, 2) robot shape pairs the checker tests (their bodies unfiltered).
        env_kind, env_pose, env_size: (ne,) (ne, 4, 4) (ne, 3) the environment's shapes: kind,
            pose in W, and sizes (box: half extents; cylinder, capsule: radius, half length;
            sphere: radius; half space: none, z <= 0 in its frame).
        env_allowed: (nb, ne) whether a body is tested against an environment shape.
        world_allowed: (nb,) whether a body is tested against objects in the world (a query's).
        env_names: the environment shapes' names.
        tcp_body: the body that carries the TCP frame (and an attached object).
        X_BT: the TCP frame in that body.
        tcp_allowed: (nb,) whether the TCP body (and what it carries) is tested against a body.
    """

    fingerprint: str
    tolerance: float
    body_names: tuple[str, ...]
    parent: np.ndarray
    joint_kind: np.ndarray
    X_PF: np.ndarray
    X_MC: np.ndarray
    X_FM0: np.ndarray
    axis: np.ndarray
    q_index: np.ndarray
    sphere_geom: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    geom_body: np.ndarray
    geom_names: tuple[str, ...]
    node_start: np.ndarray
    node_centres: np.ndarray
    node_radii: np.ndarray
    node_children: np.ndarray
    self_pairs: np.ndarray
    env_kind: np.ndarray
    env_pose: np.ndarray
    env_size: np.ndarray
    env_allowed: np.ndarray
    world_allowed: np.ndarray
    env_names: tuple[str, ...]
    tcp_body: int
    X_BT: np.ndarray
    tcp_allowed: np.ndarray
    max_spheres: int = DEFAULT_MAX_SPHERES
    #: The scene's robot side per carried object (:meth:`_robot_part`); not stored.
    _robot_parts: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def num_spheres(self) -> int:
        """How many spheres cover the robot."""
        return int(len(self.radii))

    def sphere_names(self) -> list[str]:
        """Each sphere's collision shape's name (in sphere order)."""
        return [self.geom_names[g] for g in self.sphere_geom]

    def scene(self, query: CellQuery, tolerance: float | None = None) -> SphereScene:
        """This model with ``query``'s objects and margin: its standing objects as primitives in
        W, its carried object covered by spheres (``tolerance`` m, the model's when None) on the
        TCP body, tested against the bodies and shapes the TCP body is."""
        tol = self.tolerance if tolerance is None else float(tolerance)
        kinds, poses, sizes, names = [self.env_kind], [self.env_pose], [self.env_size], list(self.env_names)
        # What each body is tested against: the environment's shapes, then the query's objects.
        body_allowed = [self.env_allowed]
        for obj in query.fixed:
            k, s = _primitive(obj.shape)
            kinds.append(np.array([k]))
            poses.append(obj.X_WO.matrix()[None])
            sizes.append(s[None])
            body_allowed.append(self.world_allowed[:, None])
            names.append(obj.name)
        part = self._robot_part(query.attached, tol)
        geom_body = part["geom_body"]
        geom_allowed = np.hstack(body_allowed)[geom_body]
        return SphereScene(
            model=self,
            margin=float(query.margin),
            self_margin=float(query.self_margin),
            **part,
            obstacle_kind=np.ascontiguousarray(np.concatenate(kinds), dtype=np.int64),
            obstacle_pose=np.ascontiguousarray(np.concatenate(poses), dtype=float),
            obstacle_size=np.ascontiguousarray(np.concatenate(sizes), dtype=float),
            geom_allowed=np.ascontiguousarray(geom_allowed, dtype=np.bool_),
            obstacle_names=tuple(names),
        )

    def _robot_part(self, held: AttachedObject | None, tolerance: float) -> dict[str, Any]:
        """The scene's robot side (the robot's spheres, trees and pairs, with ``held`` covered
        on the TCP body as one more shape, tested as that body is), made once per carried
        object and kept (a move's tasks all carry the same; the arrays are not to be changed)."""
        key = (held, tolerance)
        part = self._robot_parts.get(key)
        if part is not None:
            return part
        sphere_geom, centres, radii, geom_body = self.sphere_geom, self.centres, self.radii, self.geom_body
        node_start, node_c, node_r, node_ch = self.node_start, self.node_centres, self.node_radii, self.node_children
        geom_names, pairs = list(self.geom_names), self.self_pairs.reshape(-1, 2)
        if held is not None:
            c, r, tc, tr, tch = _cover_shape(held.shape, tolerance, self.max_spheres)
            X_BO = self.X_BT @ held.X_TO.matrix()
            g = len(geom_body)
            sphere_geom = np.concatenate([sphere_geom, np.full(len(r), g)])
            centres = np.vstack([centres, c @ X_BO[:3, :3].T + X_BO[:3, 3]])
            radii = np.concatenate([radii, r])
            node_start = np.append(node_start, node_start[-1] + len(tr))
            node_c = np.vstack([node_c, tc @ X_BO[:3, :3].T + X_BO[:3, 3]])
            node_r = np.concatenate([node_r, tr])
            node_ch = np.vstack([node_ch, tch])
            geom_body = np.append(geom_body, self.tcp_body)
            geom_names.append(held.name)
            others = [h for h in range(g) if self.tcp_allowed[self.geom_body[h]]]
            pairs = np.vstack([pairs, np.array([[h, g] for h in others], dtype=np.int64).reshape(-1, 2)])
        part = {
            "sphere_geom": sphere_geom,
            "centres": centres,
            "radii": radii,
            "geom_body": np.ascontiguousarray(geom_body, dtype=np.int64),
            "geom_names": tuple(geom_names),
            "node_start": np.ascontiguousarray(node_start, dtype=np.int64),
            "node_centres": np.ascontiguousarray(node_c, dtype=float),
            "node_radii": np.ascontiguousarray(node_r, dtype=float),
            "node_children": np.ascontiguousarray(node_ch, dtype=np.int64),
            "pairs": np.ascontiguousarray(pairs.reshape(-1, 2), dtype=np.int64),
        }
        if len(self._robot_parts) >= MAX_ROBOT_PARTS:
            self._robot_parts.clear()
        self._robot_parts[key] = part
        return part

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The model as plain arrays (for ``np.savez``; read back by :meth:`from_arrays`)."""
        out: dict[str, np.ndarray] = {}
        for f in (f.name for f in fields(self) if f.init):
            v = getattr(self, f)
            out[f] = np.array(list(v)) if isinstance(v, tuple) else np.asarray(v)
        out["build_code"] = np.asarray(BUILD_CODE)
        return out

    @classmethod
    def from_arrays(cls, arrays) -> SphereModel:
        """Inverse of :meth:`to_arrays` (numbers and strings only: nothing is unpickled)."""
        kw: dict[str, Any] = {}
        for name in (f.name for f in fields(cls) if f.init):
            v = arrays[name]
            if name in ("body_names", "geom_names", "env_names"):
                kw[name] = tuple(str(s) for s in v.tolist())
            elif name == "fingerprint":
                kw[name] = str(v)
            elif name in ("tolerance",):
                kw[name] = float(v)
            elif name in ("tcp_body", "max_spheres"):
                kw[name] = int(v)
            else:
                kw[name] = np.array(v)
        return cls(**kw)


@dataclass(frozen=True)
class SphereScene:
    """A :class:`SphereModel` with a query's objects and margin: what the kernels check.

    Attributes:
        model: the robot's sphere model.
        margin: clearance (m) kept from the environment.
        self_margin: clearance (m) kept between the robot's tested shape pairs.
        sphere_geom, centres, radii, geom_body, geom_names: the robot's spheres, the carried
            object's appended (as one more shape on the TCP body).
        node_start, node_centres, node_radii, node_children: the shapes' bounding-ball trees
            (see :class:`SphereModel`), the carried object's appended: what the kernels test.
        pairs: (npairs, 2) shape pairs tested against each other.
        obstacle_kind, obstacle_pose, obstacle_size, obstacle_names: the environment's shapes
            and the query's standing objects (see :class:`SphereModel`).
        geom_allowed: (ng, no) whether a robot shape is tested against an obstacle.
    """

    model: SphereModel
    margin: float
    self_margin: float
    sphere_geom: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    geom_body: np.ndarray
    geom_names: tuple[str, ...]
    node_start: np.ndarray
    node_centres: np.ndarray
    node_radii: np.ndarray
    node_children: np.ndarray
    pairs: np.ndarray
    obstacle_kind: np.ndarray
    obstacle_pose: np.ndarray
    obstacle_size: np.ndarray
    geom_allowed: np.ndarray
    obstacle_names: tuple[str, ...]
    arrays: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        m = self.model
        object.__setattr__(
            self,
            "arrays",
            (
                m.parent.astype(np.int64),
                m.joint_kind.astype(np.int64),
                m.X_PF,
                m.X_MC,
                m.X_FM0,
                m.axis,
                m.q_index.astype(np.int64),
                self.geom_body,
                self.node_start,
                self.node_centres,
                self.node_radii,
                self.node_children,
                self.pairs,
                self.obstacle_kind,
                self.obstacle_pose,
                self.obstacle_size,
                _obstacle_balls(self.obstacle_kind, self.obstacle_pose, self.obstacle_size),
                self.geom_allowed,
                float(self.margin),
                float(self.self_margin),
            ),
        )

    def touching_pairs(self, q: np.ndarray) -> list[tuple[str, str]]:
        """The robot shape pairs whose spheres touch at configuration ``q`` (rad), by name."""
        poses = workspace(self.arrays)[0]
        body_poses(np.asarray(q, dtype=float), self.arrays, poses)
        X = poses[self.geom_body[self.sphere_geom]]
        world = np.einsum("kij,kj->ki", X[:, :3, :3], self.centres) + X[:, :3, 3]
        out = []
        for g, h in self.pairs:
            a, b = self.sphere_geom == g, self.sphere_geom == h
            gap = np.linalg.norm(world[a][:, None] - world[b][None], axis=2) - self.radii[a][:, None] - self.radii[b][None]
            if gap.min() <= 0.0:
                out.append((self.geom_names[g], self.geom_names[h]))
        return out


def _obstacle_balls(kind: np.ndarray, pose: np.ndarray, size: np.ndarray) -> np.ndarray:
    """A ball around each obstacle (rows: centre in W, radius; m), tested before its shape (a
    half space's is infinite)."""
    radius = np.full(len(kind), np.inf)
    radius[kind == BOX] = np.linalg.norm(size[kind == BOX], axis=1)
    for k in (CYLINDER, CAPSULE):
        s = size[kind == k]
        radius[kind == k] = np.hypot(s[:, 0], s[:, 1]) if k == CYLINDER else s[:, 0] + s[:, 1]
    radius[kind == SPHERE] = size[kind == SPHERE, 0]
    return np.ascontiguousarray(np.column_stack([pose[:, :3, 3], radius]).reshape(-1, 4))


def _primitive(shape: Shape) -> tuple[int, np.ndarray]:
    """A query object's shape as an obstacle kind and its sizes (see :class:`SphereModel`)."""
    s = shape.size
    if shape.kind == "box":
        return BOX, 0.5 * np.array(s, dtype=float)
    if shape.kind == "cylinder":
        return CYLINDER, np.array([s[0], 0.5 * s[1], 0.0])
    if shape.kind == "capsule":
        return CAPSULE, np.array([s[0], 0.5 * s[1], 0.0])
    return SPHERE, np.array([s[0], 0.0, 0.0])


@functools.lru_cache(maxsize=64)
def _cover_shape(shape: Shape, tolerance: float, max_spheres: int) -> tuple[np.ndarray, ...]:
    """Spheres covering a query object's primitive shape (in its frame) and their tree
    (:func:`~planning.spheres.covering.sphere_tree`); remembered, as a carried object is the same
    in every task of a move (the arrays are not to be changed)."""
    s = shape.size
    if shape.kind == "sphere":
        c, r = np.zeros((1, 3)), np.array([s[0]])
    elif shape.kind == "capsule":
        c, r = cover_capsule(s[0], s[1], tolerance)
    else:
        c, r = cover_convex(box_corners(s) if shape.kind == "box" else prism_corners(s[0], s[1]), tolerance, max_spheres)
    return (c, r, *sphere_tree(c, r))


def _cover_drake(shape, tolerance: float, max_spheres: int, where: str) -> tuple[np.ndarray, np.ndarray]:
    """Spheres covering a Drake shape of the robot (in the shape's frame)."""
    if isinstance(shape, Sphere):
        return np.zeros((1, 3)), np.array([shape.radius()])
    if isinstance(shape, Capsule):
        return cover_capsule(shape.radius(), shape.length(), tolerance)
    if isinstance(shape, Box):
        points = box_corners((shape.width(), shape.depth(), shape.height()))
    elif isinstance(shape, Cylinder):
        points = prism_corners(shape.radius(), shape.length())
    elif isinstance(shape, Ellipsoid):
        points = box_corners((2 * shape.a(), 2 * shape.b(), 2 * shape.c()))
    elif isinstance(shape, (Mesh, Convex)):
        hull = shape.GetConvexHull()
        points = np.array([hull.vertex(i) for i in range(hull.num_vertices())], dtype=float)
    else:
        raise SphereModelError(f"{where}: a {type(shape).__name__} has no sphere covering; use a box, cylinder, capsule, sphere or mesh.")
    c, r = _cover_points(points.tobytes(), tolerance, max_spheres)
    return c.copy(), r.copy()


@functools.lru_cache(maxsize=256)
def _cover_points(points: bytes, tolerance: float, max_spheres: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~planning.spheres.covering.cover_convex` of a polytope's vertices (as the bytes of an
    (n, 3) float array), remembered in this process: a copy of a cell (another folder, an edited
    scene: another fingerprint, so another cached model) has the same links, and their covering
    is the build's cost (a Nelder-Mead per piece)."""
    return cover_convex(np.frombuffer(points, dtype=float).reshape(-1, 3), tolerance, max_spheres)


def _env_primitive(shape, where: str) -> tuple[int, np.ndarray, np.ndarray]:
    """An environment shape as an obstacle kind, its sizes and its pose in the shape's frame
    (a mesh becomes the box around its convex hull, in the hull's principal axes)."""
    eye = np.eye(4)
    if isinstance(shape, Box):
        return BOX, 0.5 * np.array([shape.width(), shape.depth(), shape.height()]), eye
    if isinstance(shape, Cylinder):
        return CYLINDER, np.array([shape.radius(), 0.5 * shape.length(), 0.0]), eye
    if isinstance(shape, Capsule):
        return CAPSULE, np.array([shape.radius(), 0.5 * shape.length(), 0.0]), eye
    if isinstance(shape, Sphere):
        return SPHERE, np.array([shape.radius(), 0.0, 0.0]), eye
    if isinstance(shape, HalfSpace):
        return HALFSPACE, np.zeros(3), eye
    if isinstance(shape, Ellipsoid):
        return BOX, np.array([shape.a(), shape.b(), shape.c()]), eye
    if isinstance(shape, (Mesh, Convex)):
        hull = shape.GetConvexHull()
        p = np.array([hull.vertex(i) for i in range(hull.num_vertices())], dtype=float)
        mean = p.mean(axis=0)
        _, _, vt = np.linalg.svd(p - mean, full_matrices=False)
        R = vt.T if np.linalg.det(vt.T) > 0 else vt.T * np.array([1.0, 1.0, -1.0])
        local = (p - mean) @ R
        lo, hi = local.min(axis=0), local.max(axis=0)
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = R, mean + R @ (0.5 * (lo + hi))
        return BOX, 0.5 * (hi - lo), X
    raise SphereModelError(f"{where}: a {type(shape).__name__} in the environment has no primitive form.")


def _inboard_joints(cell: Cell) -> dict:
    """Each body's inboard joint, by the body's index."""
    plant = cell.plant
    return {int(plant.get_joint(j).child_body().index()): plant.get_joint(j) for j in plant.GetJointIndices()}


def _chain(cell: Cell, robot: list) -> dict:
    """The robot's kinematic chain as arrays, parents first."""
    plant = cell.plant
    index = {int(b): i for i, b in enumerate(robot)}
    world = int(plant.world_body().index())
    n = len(robot)
    out = {
        "parent": np.full(n, -1, dtype=np.int64),
        "joint_kind": np.zeros(n, dtype=np.int64),
        "X_PF": np.tile(np.eye(4), (n, 1, 1)),
        "X_MC": np.tile(np.eye(4), (n, 1, 1)),
        "X_FM0": np.tile(np.eye(4), (n, 1, 1)),
        "axis": np.zeros((n, 3)),
        "q_index": np.full(n, -1, dtype=np.int64),
    }
    joints = _inboard_joints(cell)
    for i, b in enumerate(robot):
        joint = joints.get(int(b))
        if joint is None:
            raise SphereModelError(f"robot body '{plant.get_body(b).name()}' has no inboard joint.")
        p = int(joint.parent_body().index())
        out["parent"][i] = -1 if p == world else index[p]
        out["X_PF"][i] = _transform(joint.frame_on_parent().GetFixedPoseInBodyFrame())
        out["X_MC"][i] = _transform(joint.frame_on_child().GetFixedPoseInBodyFrame().inverse())
        kind = joint.type_name()
        if kind == "weld":
            out["joint_kind"][i] = WELD
            out["X_FM0"][i] = _transform(joint.X_FM())
        elif kind in ("revolute", "prismatic"):
            out["joint_kind"][i] = REVOLUTE if kind == "revolute" else PRISMATIC
            axis = joint.revolute_axis() if kind == "revolute" else joint.translation_axis()
            out["axis"][i] = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
            out["q_index"][i] = joint.position_start()
        else:
            raise SphereModelError(
                f"joint '{joint.name()}' is a {kind} joint; the sphere model's kinematics take revolute, prismatic and weld joints."
            )
    return out


def _ordered_robot_bodies(cell: Cell) -> list:
    """The robot's body indices, every parent before its children."""
    plant = cell.plant
    bodies = list(plant.GetBodyIndices(cell.arm_instance))
    joints = {b: int(joint.parent_body().index()) for b, joint in _inboard_joints(cell).items()}
    done: set[int] = set()
    ordered = []
    pending = [int(b) for b in bodies]
    while pending:
        progressed = False
        for b in list(pending):
            p = joints.get(b)
            if p is None or p not in pending:
                ordered.append(b)
                done.add(b)
                pending.remove(b)
                progressed = True
        if not progressed:
            raise SphereModelError("the robot's joints form a loop; the sphere model needs a tree.")
    return [BodyIndex(b) for b in ordered]


def build_sphere_model(cell: Cell, *, tolerance: float = DEFAULT_TOLERANCE, max_spheres: int = DEFAULT_MAX_SPHERES) -> SphereModel:
    """Cover ``cell``'s robot collision geometry with spheres (``tolerance`` m, at most
    ``max_spheres`` per shape) and read its chain, its environment and the checker's filters.

    Raises:
        SphereModelError: a joint or shape the model cannot represent (it names it).
    """
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"the covering tolerance must be a positive distance in m, got {tolerance!r}.")
    plant, inspector = cell.plant, cell.inspector
    robot = _ordered_robot_bodies(cell)
    index = {int(b): i for i, b in enumerate(robot)}
    chain = _chain(cell, robot)
    with cell.checker_for(EMPTY_QUERY) as checker:
        filtered = np.asarray(checker.GetFilteredCollisionMatrix())
    context = plant.CreateDefaultContext()

    geom_body: list[int] = []
    geom_names: list[str] = []
    sphere_geom: list[int] = []
    centres: list[np.ndarray] = []
    radii: list[np.ndarray] = []
    trees: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    env_kind: list[int] = []
    env_pose: list[np.ndarray] = []
    env_size: list[np.ndarray] = []
    env_body: list[int] = []
    env_names: list[str] = []
    for gid in inspector.GetAllGeometryIds(Role.kProximity):
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
        name = f"{plant.get_body(body.index()).name() if body is not None else 'world'}/{inspector.GetName(gid).split('::')[-1]}"
        shape = inspector.GetShape(gid)
        X_BG = _transform(inspector.GetPoseInFrame(gid))
        if body is not None and int(body.index()) in index:
            c, r = _cover_drake(shape, tolerance, max_spheres, name)
            c = c @ X_BG[:3, :3].T + X_BG[:3, 3]
            g = len(geom_body)
            geom_body.append(index[int(body.index())])
            geom_names.append(name)
            sphere_geom.extend([g] * len(r))
            centres.append(c)
            radii.append(r)
            trees.append(sphere_tree(c, r))
        else:
            kind, size, X_GS = _env_primitive(shape, name)
            X_WB = _transform(plant.EvalBodyPoseInWorld(context, body)) if body is not None else np.eye(4)
            env_kind.append(kind)
            env_pose.append(X_WB @ X_BG @ X_GS)
            env_size.append(size)
            env_body.append(int(body.index()) if body is not None else int(plant.world_body().index()))
            env_names.append(name)
    world = int(plant.world_body().index())
    nb = len(robot)
    rb = [int(b) for b in robot]
    env_allowed = np.array([[filtered[b, e] == 0 for e in env_body] for b in rb], dtype=bool).reshape(nb, len(env_body))
    world_allowed = np.array([filtered[b, world] == 0 for b in rb], dtype=bool)
    geom_body_a = np.array(geom_body, dtype=np.int64)
    pairs = [
        (g, h)
        for g in range(len(geom_body))
        for h in range(g + 1, len(geom_body))
        if geom_body[g] != geom_body[h] and filtered[rb[geom_body[g]], rb[geom_body[h]]] == 0
    ]
    tcp = cell.plant.GetFrameByName(cell.config.tcp_frame, cell.arm_instance)
    tcp_body = index[int(tcp.body().index())]
    return SphereModel(
        fingerprint=cell.fingerprint,
        tolerance=float(tolerance),
        body_names=tuple(plant.get_body(b).name() for b in robot),
        **chain,
        sphere_geom=np.array(sphere_geom, dtype=np.int64),
        centres=np.vstack(centres) if centres else np.zeros((0, 3)),
        radii=np.concatenate(radii) if radii else np.zeros(0),
        geom_body=geom_body_a,
        geom_names=tuple(geom_names),
        node_start=np.cumsum([0] + [len(t[1]) for t in trees]).astype(np.int64),
        node_centres=np.vstack([t[0] for t in trees]) if trees else np.zeros((0, 3)),
        node_radii=np.concatenate([t[1] for t in trees]) if trees else np.zeros(0),
        node_children=np.vstack([t[2] for t in trees]).astype(np.int64) if trees else np.zeros((0, 2), dtype=np.int64),
        self_pairs=np.array(pairs, dtype=np.int64).reshape(-1, 2),
        env_kind=np.array(env_kind, dtype=np.int64),
        env_pose=np.array(env_pose, dtype=float).reshape(-1, 4, 4),
        env_size=np.array(env_size, dtype=float).reshape(-1, 3),
        env_allowed=env_allowed,
        world_allowed=world_allowed,
        env_names=tuple(env_names),
        tcp_body=tcp_body,
        X_BT=_transform(tcp.GetFixedPoseInBodyFrame()),
        tcp_allowed=np.array([filtered[rb[tcp_body], b] == 0 for b in rb], dtype=bool),
        max_spheres=int(max_spheres),
    )


def cache_path(cell: Cell, tolerance: float, max_spheres: int) -> Path:
    """Where the sphere model of ``cell`` at these settings is cached: the cell folder's
    ``.cache/spheres/``, named by the cell's fingerprint and :data:`BUILD_CODE` (an edited cell,
    or another version of the covering code, names another file)."""
    return cell.config.model_dir / ".cache" / "spheres" / f"{cell.fingerprint}-{tolerance * 1000:g}mm-{max_spheres}-{BUILD_CODE}.npz"


def sphere_model(cell: Cell, *, tolerance: float = DEFAULT_TOLERANCE, max_spheres: int = DEFAULT_MAX_SPHERES) -> SphereModel:
    """The sphere model of ``cell`` (:func:`build_sphere_model`), read from the cell folder's
    cache when one was made for this cell's fingerprint, else built and cached (a folder that
    cannot be written to is not an error: the model is then built each time). Building one
    removes the cached files of the same cell and settings that other code versions made (they
    are never read)."""
    path = cache_path(cell, tolerance, max_spheres)
    if path.is_file():
        with np.load(path, allow_pickle=False) as data:
            if "build_code" in data and str(data["build_code"]) == BUILD_CODE and str(data["fingerprint"]) == cell.fingerprint:
                return SphereModel.from_arrays(data)
    model = build_sphere_model(cell, tolerance=tolerance, max_spheres=max_spheres)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **model.to_arrays())  # type: ignore[arg-type]
        for stale in path.parent.glob(f"{cell.fingerprint}-{tolerance * 1000:g}mm-{max_spheres}-*.npz"):
            if stale != path:
                stale.unlink(missing_ok=True)
    except OSError:
        pass
    return model
