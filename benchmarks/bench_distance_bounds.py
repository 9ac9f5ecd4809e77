"""How far Drake's signed distance, and the certificate's lower bound (:mod:`planning.pipeline.distance_bounds`),
are from the true distance, shape by shape, and what each costs.

A cube's corner is put at a known gap from a feature of the shape (a cylinder's rim, a capsule, a
convex prism's vertex or face, a box, a sphere): the corner at ``p + gap * u`` with ``u`` in the
shape's normal cone at ``p`` and the cube's body diagonal along ``u``, so the true distance is
``gap``. Prints, per shape, Drake's largest overestimate, the bound's largest overestimate (must
be 0: it is a lower bound) and its largest and median shortfall (the bound along Drake's normal,
as the certificate takes it), and the microseconds of Drake's query and of the bound.

    python benchmarks/bench_distance_bounds.py [--cases 1000] [--seed 0] [--gaps-mm 0.001 1]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pydrake.geometry import Box, Capsule, Convex, Cylinder, ProximityProperties, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial import ConvexHull

from planning.pipeline.distance_bounds import Support, slab_bound

CUBE = 0.1  # m
#: The true gaps drawn (m, log-uniform): set by --gaps-mm.
GAPS = [1e-6, 1e-3]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _cube_pose(corner: np.ndarray, u: np.ndarray, rng: np.random.Generator) -> RigidTransform:
    """A cube (centred frame) with its corner at ``corner`` and its body diagonal along ``u``."""
    diagonal = np.ones(3) / np.sqrt(3)
    v, c = np.cross(diagonal, u), float(diagonal @ u)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    R = np.eye(3) + k + k @ k / (1 + c) if c > -1 + 1e-9 else -np.eye(3)
    spin = RotationMatrix.MakeFromOneVector(u, 2).matrix()
    turn = RotationMatrix.MakeZRotation(rng.uniform(0, 2 * np.pi)).matrix()
    R = spin @ turn @ spin.T @ R
    return RigidTransform(RotationMatrix(R), corner - R @ np.full(3, -CUBE / 2))


def _rim(R: float, L: float):
    def sample(rng):
        a, top = rng.uniform(0, 2 * np.pi), rng.choice([-1.0, 1.0])
        radial = np.array([np.cos(a), np.sin(a), 0.0])
        w = rng.uniform(0, 1)
        return R * radial + np.array([0, 0, top * L / 2]), _unit((1 - w) * radial + w * np.array([0, 0, top]))

    return sample


def _hull(points: np.ndarray):
    hull = ConvexHull(points)

    def sample(rng):
        if rng.random() < 0.5:
            f = rng.integers(len(hull.simplices))
            return rng.dirichlet([1, 1, 1]) @ points[hull.simplices[f]], hull.equations[f, :3]
        v = rng.integers(len(points))
        faces = [i for i, s in enumerate(hull.simplices) if v in s]
        return points[v], _unit(rng.dirichlet(np.ones(len(faces))) @ hull.equations[faces, :3])

    return sample


def _sphere(R: float):
    def sample(rng):
        u = _unit(rng.normal(size=3))
        return R * u, u

    return sample


def _capsule(R: float, L: float):
    def sample(rng):
        u = _unit(rng.normal(size=3))
        if rng.random() < 0.5:
            u = _unit(np.r_[u[:2], 0.0])
            return np.array([0, 0, rng.uniform(-L / 2, L / 2)]) + R * u, u
        return np.array([0, 0, np.sign(u[2]) * L / 2]) + R * u, u

    return sample


def _prism(R: float, L: float, sides: int) -> np.ndarray:
    a = (np.arange(sides) + 0.5) * 2 * np.pi / sides
    ring = np.c_[R * np.cos(a), R * np.sin(a)]
    return np.vstack([np.c_[ring, np.full(sides, -L / 2)], np.c_[ring, np.full(sides, L / 2)]])


def measure(name: str, shape, sample, cases: int, rng: np.random.Generator) -> str:
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    body = plant.AddRigidBody("cube", SpatialInertia.SolidBoxWithMass(1.0, CUBE, CUBE, CUBE))
    plant.RegisterCollisionGeometry(body, RigidTransform(), Box(CUBE, CUBE, CUBE), "cube", ProximityProperties())
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), shape, "shape", ProximityProperties())
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    supports = {"cube": Support(Box(CUBE, CUBE, CUBE)), "shape": Support(shape)}
    drake_err, bound_err, t_drake, t_bound = [], [], 0.0, 0.0
    for _ in range(cases):
        p, u = sample(rng)
        gap = 10 ** rng.uniform(np.log10(GAPS[0]), np.log10(GAPS[1]))
        plant.SetFreeBodyPose(plant.GetMyContextFromRoot(context), body, _cube_pose(p + gap * u, u, rng))
        query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
        t0 = time.perf_counter()
        pair = query.ComputeSignedDistancePairwiseClosestPoints(1.0)[0]
        t1 = time.perf_counter()
        name_of = query.inspector().GetName
        A, B = (name_of(pair.id_A).split("::")[-1], name_of(pair.id_B).split("::")[-1])
        X_A, X_B = query.GetPoseInWorld(pair.id_A), query.GetPoseInWorld(pair.id_B)
        bound = slab_bound(supports[A], X_A, supports[B], X_B, pair.nhat_BA_W)  # as the certificate asks for it
        t2 = time.perf_counter()
        t_drake, t_bound = t_drake + t1 - t0, t_bound + t2 - t1
        drake_err.append(pair.distance - gap)
        bound_err.append(bound - gap)
    d, b = np.array(drake_err) * 1e6, np.array(bound_err) * 1e6
    return (
        f"{name:19s} {cases:6d} {d.max():11.3f} {b.max():11.3f} {-b.min():11.1f} {np.median(-b):10.3f} "
        f"{t_drake / cases * 1e6:9.1f} {t_bound / cases * 1e6:9.1f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gaps-mm", type=float, nargs=2, default=[0.001, 1.0], help="the range of true gaps (mm), log-uniform")
    args = parser.parse_args()
    GAPS[:] = [g / 1000.0 for g in args.gaps_mm]
    rng = np.random.default_rng(args.seed)
    prism = _prism(0.06, 0.15, 48)
    box = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.2, 0.2) for z in (-0.05, 0.05)])
    shapes = [
        ("cylinder rim 60 mm", Cylinder(0.06, 0.15), _rim(0.06, 0.15)),
        ("cylinder rim 300 mm", Cylinder(0.3, 0.62), _rim(0.3, 0.62)),
        ("capsule 170 mm", Capsule(0.17, 0.36), _capsule(0.17, 0.36)),
        ("prism, 96 vertices", Convex(prism.T.copy(), "prism"), _hull(prism)),
        ("box", Box(0.2, 0.4, 0.1), _hull(box)),
        ("sphere 110 mm", Sphere(0.11), _sphere(0.11)),
    ]
    print(f"a cube corner {args.gaps_mm[0]:g}-{args.gaps_mm[1]:g} mm from each shape; errors in um (distance read - true distance)")
    print(
        f"{'shape':19s} {'cases':>6s} {'Drake over':>11s} {'bound over':>11s} {'bound short':>11s} {'short med':>10s} "
        f"{'Drake us':>9s} {'bound us':>9s}"
    )
    for name, shape, sample in shapes:
        print(measure(name, shape, sample, args.cases, rng))


if __name__ == "__main__":
    main()
