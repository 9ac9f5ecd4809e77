"""The certificate's distance bounds against closed forms (#38 item 8, first counterexample).

A cube's corner is put at a known gap from a feature of a shape (a cylinder's rim, a capsule, a
convex prism's vertex, edge or face, a box, a sphere, an ellipsoid, a half space): the corner
at ``p + gap * u`` with ``u`` in the shape's normal cone at ``p`` and the cube's body diagonal
along ``u``, so the two lie on either side of a slab of width ``gap`` and their distance is
exactly ``gap``. The bound along Drake's normal must never exceed it (Drake's own distance does,
by up to ~1 mm at a cylinder's rim). Then the counterexample itself, on every shipped cell: a
robot cylinder's rim (the held bobbin's, an arm link's) starting 1-20 um from a cube's corner
and driven into it is never certified, and a randomised search of such moves (gaps 1 um to
2 mm, pushed short of or past the corner) finds no certified move whose closed-form truth
collides.
"""

import numpy as np
import pytest
from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, HalfSpace, ProximityProperties, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from planning.cell.config import shipped_cell
from planning.cell.model import Cell
from planning.cell.query import EMPTY_QUERY, CellQuery, FixedObject, ObjectPose, Shape
from planning.pipeline.certificate import FLOOR, certify_segment, certify_trajectory
from planning.pipeline.distance_bounds import Support, slab_bound
from planning.pipeline.timing import straight_line_trajectory

CUBE = 0.01  # m, the cube's edge


def _unit(v):
    return v / np.linalg.norm(v)


def _rotation_taking(a, b):
    """A rotation matrix that takes unit vector ``a`` to unit vector ``b``."""
    v, c = np.cross(a, b), float(a @ b)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else RotationMatrix(RollPitchYaw(np.pi, 0, 0)).matrix() @ np.diag([1, 1, 1])
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


def _cube_at(corner, u, rng, edge=CUBE) -> RigidTransform:
    """The pose of a cube (edge ``edge``, centred frame) whose corner is at ``corner`` (W) and
    whose body diagonal from that corner points along ``u``: the cube lies in ``u . x >= u . corner``."""
    R = RotationMatrix(_rotation_taking(np.ones(3) / np.sqrt(3), u))
    R = (
        RotationMatrix.MakeFromOneVector(u, 2)
        .multiply(RotationMatrix(RollPitchYaw(0, 0, rng.uniform(0, 2 * np.pi))))
        .multiply(RotationMatrix.MakeFromOneVector(u, 2).inverse())
        .multiply(R)
    )
    h = edge / 2
    return RigidTransform(R, corner - R.matrix() @ np.array([-h, -h, -h]))


def _rim_feature(R, L, rng):
    """A point of a cylinder's rim (its frame, axis z) and a direction of its normal cone there."""
    a, top = rng.uniform(0, 2 * np.pi), rng.choice([-1.0, 1.0])
    radial = np.array([np.cos(a), np.sin(a), 0.0])
    w = rng.uniform(0, 1)
    return R * radial + np.array([0, 0, top * L / 2]), _unit((1 - w) * radial + w * np.array([0, 0, top]))


def _hull_feature(points, rng):
    """A vertex or face point of the convex hull of ``points`` and a direction of its normal cone."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(points)
    if rng.random() < 0.5:
        f = rng.integers(len(hull.simplices))
        return rng.dirichlet([1, 1, 1]) @ points[hull.simplices[f]], hull.equations[f, :3]
    v = rng.integers(len(points))
    faces = [i for i, s in enumerate(hull.simplices) if v in s]
    return points[v], _unit(rng.dirichlet(np.ones(len(faces))) @ hull.equations[faces, :3])


def _prism(R, L, sides):
    a = (np.arange(sides) + 0.5) * 2 * np.pi / sides
    ring = np.c_[R * np.cos(a), R * np.sin(a)]
    return np.vstack([np.c_[ring, np.full(sides, -L / 2)], np.c_[ring, np.full(sides, L / 2)]])


def _features(kind, rng):
    """(Drake shape, feature sampler) of each shape kind: the sampler gives a surface point and
    a unit direction of the normal cone there, both in the shape's frame."""
    if kind.startswith("cylinder"):
        R = {"cylinder-5mm": 0.005, "cylinder-60mm": 0.06, "cylinder-300mm": 0.3}[kind]
        return Cylinder(R, 2 * R + 0.02), lambda: _rim_feature(R, 2 * R + 0.02, rng)
    if kind == "capsule":

        def capsule():
            u = _unit(rng.normal(size=3))
            if rng.random() < 0.5:
                u = _unit(np.r_[u[:2], 0.0])
                return np.array([0, 0, rng.uniform(-0.18, 0.18)]) + 0.17 * u, u
            end = np.sign(u[2]) * 0.18
            return np.array([0, 0, end]) + 0.17 * u, u

        return Capsule(0.17, 0.36), capsule
    if kind == "prism":
        P = _prism(0.06, 0.15, 48)
        return Convex(P.T.copy(), "prism"), lambda: _hull_feature(P, rng)
    if kind == "box":
        P = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.2, 0.2) for z in (-0.05, 0.05)])
        return Box(0.2, 0.4, 0.1), lambda: _hull_feature(P, rng)
    if kind == "sphere":

        def sphere():
            u = _unit(rng.normal(size=3))
            return 0.11 * u, u

        return Sphere(0.11), sphere
    if kind == "ellipsoid":
        axes = np.array([0.05, 0.08, 0.12])

        def ellipsoid():
            x = axes * _unit(rng.normal(size=3))  # a surface point; its normal is grad(x^2/a^2)
            return x, _unit(x / axes**2)

        return Ellipsoid(*axes), ellipsoid
    raise ValueError(kind)


def _scene(shape):
    """A free cube body against ``shape`` fixed at the origin, and how to query their distance."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    body = plant.AddRigidBody("cube", SpatialInertia.SolidBoxWithMass(1.0, CUBE, CUBE, CUBE))
    plant.RegisterCollisionGeometry(body, RigidTransform(), Box(CUBE, CUBE, CUBE), "cube", ProximityProperties())
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), shape, "shape", ProximityProperties())
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()

    def query(X_WC):
        plant.SetFreeBodyPose(plant.GetMyContextFromRoot(context), body, X_WC)
        q = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
        return q, q.ComputeSignedDistancePairwiseClosestPoints(1.0)[0]

    return query


@pytest.mark.parametrize("kind", ["cylinder-5mm", "cylinder-60mm", "cylinder-300mm", "capsule", "prism", "box", "sphere", "ellipsoid"])
def test_the_bound_never_exceeds_the_closed_form_distance(kind):
    rng = np.random.default_rng(sum(map(ord, kind)))
    shape, feature = _features(kind, rng)
    query = _scene(shape)
    support_cube, support_shape = Support(Box(CUBE, CUBE, CUBE)), Support(shape)
    bounds = []
    for _ in range(500):
        p, u = feature()
        gap = 10 ** rng.uniform(-6, -1.7)  # 1 um to 2 cm
        X_WC = _cube_at(p + gap * u, u, rng)
        q, pair = query(X_WC)
        inspector = q.inspector()
        X = {pair.id_A: q.GetPoseInWorld(pair.id_A), pair.id_B: q.GetPoseInWorld(pair.id_B)}
        s = {g: support_cube if inspector.GetName(g).endswith("cube") else support_shape for g in X}
        bound = slab_bound(s[pair.id_A], X[pair.id_A], s[pair.id_B], X[pair.id_B], pair.nhat_BA_W)
        bounds.append(bound - gap)
    bounds = np.array(bounds)
    assert bounds.max() <= 1e-9, f"{kind}: the bound exceeds the true distance by {bounds.max() * 1e6:.3f} um"
    if kind in ("box", "sphere"):  # Drake is exact on these, and so is the bound along its normal
        assert np.abs(bounds).max() < 1e-8


def test_a_half_space_bound_is_its_exact_distance():
    rng = np.random.default_rng(5)
    plane, box = Support(HalfSpace()), Support(Box(0.1, 0.2, 0.3))
    for _ in range(200):
        X_WP = RigidTransform(RollPitchYaw(*rng.uniform(-1, 1, 3)), rng.uniform(-1, 1, 3))
        R = RotationMatrix(RollPitchYaw(*rng.uniform(-3, 3, 3)))
        n = X_WP.rotation().matrix()[:, 2]
        lowest = R.matrix() @ (-np.sign(R.matrix().T @ n) * np.array([0.05, 0.1, 0.15]))  # the box's corner deepest along -n
        gap = rng.uniform(-0.01, 0.05)
        X_WB = RigidTransform(R, X_WP.translation() + gap * n - lowest)
        assert slab_bound(box, X_WB, plane, X_WP, n) == pytest.approx(gap, abs=1e-12)
    assert np.isinf(plane(np.array([1.0, 0.0, 0.0]))) and plane(np.array([0.0, 0.0, 1.0])) == 0.0


# ---------------------------------------------------------------- the counterexample, in the cells


@pytest.fixture(scope="module")
def cells():
    return {"textile": Cell(), "machine-tending": Cell(shipped_cell("machine-tending"))}


def _rim_case(cell, rng):
    """A configuration, a cylinder of the robot (the held bobbin in the textile cell, the arm's
    last cylinder link otherwise), that cylinder's pose, radius and half length at the
    configuration, and the query that holds it."""
    if "bobbin" in cell.config.objects:
        query = CellQuery(attached=cell.config.objects["bobbin"].held())
    else:
        query = EMPTY_QUERY
    for _ in range(200):
        q = rng.uniform(cell.lower_limits, cell.upper_limits) * 0.6 + cell.home * 0.4
        if cell.in_collision(q, query) or cell.clearance(q, query, influence_distance=0.03).distance < 0.02:
            continue
        with cell.checker_for(query) as checker:
            checker.UpdatePositions(q)
            qo = checker.model_context().GetQueryObject()
            inspector = qo.inspector()
            cylinders = []
            for g in inspector.GetAllGeometryIds():
                body = cell.plant.GetBodyFromFrameId(inspector.GetFrameId(g))
                shape = inspector.GetShape(g)
                if isinstance(shape, Cylinder) and checker.IsPartOfRobot(body) and inspector.GetProximityProperties(g) is not None:
                    cylinders.append((int(body.index()), body, inspector.GetPoseInFrame(g), shape))
            _, body, X_BG, shape = max(cylinders, key=lambda c: c[0])  # the outermost
        return q, (body, X_BG), _cylinder_pose(cell, (body, X_BG), q), shape, query
    raise AssertionError("no free configuration found")


def _cylinder_pose(cell, g, q):
    """The world pose of the cylinder ``g`` = (its body, its pose there) at ``q`` (rad)."""
    body, X_BG = g
    context = cell.plant.CreateDefaultContext()
    cell.plant.SetPositions(context, q)
    return cell.plant.EvalBodyPoseInWorld(context, body).multiply(X_BG)


def _push(cell, query, g, q0, p_G, u_W, depth):
    """A joint motion from ``q0`` that moves the cylinder's point ``p_G`` by ``depth`` (m) along ``u_W``."""
    X0 = _cylinder_pose(cell, g, q0)
    J = np.zeros((3, cell.num_joints))
    eps = 1e-6
    for j in range(cell.num_joints):
        dq = np.zeros(cell.num_joints)
        dq[j] = eps
        J[:, j] = (_cylinder_pose(cell, g, q0 + dq).multiply(p_G) - X0.multiply(p_G)) / eps
    return q0 + np.linalg.pinv(J) @ (depth * u_W)


def _inside(X_WG, shape, point_W, pad=0.0) -> bool:
    x = X_WG.inverse().multiply(point_W)
    return bool(np.hypot(x[0], x[1]) < shape.radius() - pad and abs(x[2]) < shape.length() / 2 - pad)


def _make(cell, rng, gap, depth):
    """One rim case: a start configuration, a cube corner ``gap`` (m) from the rim of a robot
    cylinder along a direction of its normal cone, and the end configuration of a motion that
    drives that rim point ``depth`` (m) towards the corner. Returns (query with the cube, q0, q1,
    the cylinder's id, shape, the corner in W)."""
    q0, g, X_WG, shape, query = _rim_case(cell, rng)
    p_G, u_G = _rim_feature(shape.radius(), shape.length(), rng)
    u_W = X_WG.rotation().matrix() @ u_G
    corner = X_WG.multiply(p_G) + gap * u_W
    X_WC = _cube_at(corner, u_W, rng)
    cube = FixedObject(
        "cube", Shape("box", (CUBE, CUBE, CUBE)), ObjectPose(tuple(X_WC.translation()), tuple(RollPitchYaw(X_WC.rotation()).vector()))
    )
    return query.with_fixed(cube), q0, _push(cell, query, g, q0, p_G, u_W, depth), g, shape, corner


@pytest.mark.parametrize("name", ["textile", "machine-tending"])
def test_a_rim_driven_into_a_cube_corner_is_never_certified(cells, name):
    cell = cells[name]
    rng = np.random.default_rng(3811 + len(name))
    for _ in range(50):
        gap = rng.uniform(1e-6, 2e-5)
        query, q0, q1, g, shape, corner = _make(cell, rng, gap, gap + rng.uniform(1e-5, 3e-5))  # ends 10-30 um inside
        assert _inside(_cylinder_pose(cell, g, q1), shape, corner), "the motion must end with the corner inside"
        segment = certify_segment(cell, q0, q1, query)
        assert not segment.proven and segment.pair is not None and "cube" in segment.pair[1], segment
        traj = straight_line_trajectory(q0, q1, cell.velocity_limits, cell.acceleration_limits)
        timed = certify_trajectory(cell, traj, query)
        assert not timed.proven and timed.clearance < FLOOR, timed


@pytest.mark.parametrize("name", ["textile", "machine-tending"])
@pytest.mark.slow  # 600 certificates
def test_a_randomised_rim_search_finds_no_certified_collision(cells, name):
    """300 cases a cell (600 in all): gaps 1 um to 2 mm, each pushed from half to three times its gap
    into the corner, or to 0.15-1 mm short of it."""
    cell = cells[name]
    rng = np.random.default_rng(9027 + len(name))
    proven = colliding = 0
    for _ in range(300):
        gap = 10 ** rng.uniform(-6, np.log10(2e-3))
        depth = gap * rng.uniform(0.5, 3.0) if rng.random() < 0.6 else gap - rng.uniform(1.5e-4, 1e-3)  # into it, or short of it
        query, q0, q1, g, shape, corner = _make(cell, rng, gap, depth)
        truth = any(_inside(_cylinder_pose(cell, g, q0 + s * (q1 - q0)), shape, corner) for s in np.linspace(0, 1, 41))
        colliding += truth
        cert = certify_segment(cell, q0, q1, query)
        proven += cert.proven
        assert not (cert.proven and truth), f"certified a colliding motion: gap {gap * 1e6:.2f} um, {cert}"
    assert proven > 20 and colliding > 100, (proven, colliding)  # the search covers both outcomes
