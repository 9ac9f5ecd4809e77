"""Drawing a sphere model in Meshcat, so a person can see what the fast planner searches with."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform

from planning.spheres.kernels import body_poses, workspace
from planning.spheres.model import SphereScene

#: The spheres' colour: translucent, so the links show through.
SPHERE_RGBA = Rgba(0.95, 0.55, 0.1, 0.35)


def draw_spheres(meshcat: Meshcat, scene: SphereScene, q: np.ndarray, path: str = "/spheres", rgba: Rgba = SPHERE_RGBA) -> int:
    """Draw ``scene``'s robot spheres (a carried object's included) at configuration ``q`` (rad)
    under ``path``; returns how many were drawn."""
    S = scene.arrays
    poses = workspace(S)[0]
    body_poses(np.asarray(q, dtype=float), S, poses)
    meshcat.Delete(path)
    for i, (g, c, r) in enumerate(zip(scene.sphere_geom, scene.centres, scene.radii, strict=True)):
        X = poses[scene.geom_body[g]]
        centre = X[:3, :3] @ c + X[:3, 3]
        name = f"{path}/{i:04d}"
        meshcat.SetObject(name, Sphere(float(r)), rgba)
        meshcat.SetTransform(name, RigidTransform(centre))
    return len(scene.radii)
