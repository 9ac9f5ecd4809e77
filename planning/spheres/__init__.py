"""A conservative sphere model of a cell's robot, for fast compiled collision checks (search
only: every success is still proven by the Drake certificate on the cell's own geometry)."""

from planning.spheres.model import SphereModel, SphereModelError, SphereScene, build_sphere_model, sphere_model

__all__ = ["SphereModel", "SphereModelError", "SphereScene", "build_sphere_model", "sphere_model"]
