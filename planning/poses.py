"""Pose arithmetic shared by tasks, planners, metrics and the RL environment (W frame, m, rad)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix


def rotation_angle(R_a: RotationMatrix, R_b: RotationMatrix) -> float:
    """Angle (rad, in [0, pi]) of the rotation that takes orientation ``R_a`` to ``R_b``."""
    R = (R_a.inverse() @ R_b).matrix()
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.arccos(c))


def pose_error(X_actual: RigidTransform, X_goal: RigidTransform) -> tuple[float, float]:
    """(position error in m, orientation error in rad) between two poses expressed in W."""
    dp = float(np.linalg.norm(X_goal.translation() - X_actual.translation()))
    return dp, rotation_angle(X_actual.rotation(), X_goal.rotation())


def pose_offset(X_actual: RigidTransform, X_goal: RigidTransform) -> np.ndarray:
    """The paper's pose offset S = [dx, dy, dz, d_alpha, d_beta, d_gamma] from actual to goal.

    Position part: goal minus actual, in W (m). Orientation part: roll-pitch-yaw (rad) of the
    rotation R_actual^T R_goal, i.e. the rotation still to be made, expressed in the current TCP
    frame; it is zero exactly when the orientations agree and avoids the wrap-around of
    differencing two absolute RPY triples.
    """
    dp = X_goal.translation() - X_actual.translation()
    drpy = RollPitchYaw(X_actual.rotation().inverse() @ X_goal.rotation()).vector()
    return np.concatenate([dp, drpy])


def pose_to_dict(X: RigidTransform) -> dict[str, list[float]]:
    """JSON-friendly form of a pose: position (m) and rotation matrix rows."""
    return {"position": X.translation().tolist(), "rotation": X.rotation().matrix().tolist()}


def pose_from_dict(d: dict) -> RigidTransform:
    """Inverse of :func:`pose_to_dict`."""
    return RigidTransform(RotationMatrix(np.asarray(d["rotation"], dtype=float)), np.asarray(d["position"], dtype=float))
