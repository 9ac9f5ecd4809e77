"""Pose arithmetic shared by tasks, planners, metrics and the RL environment (W frame, m, rad)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix


def rotation_angle(R_a: RotationMatrix, R_b: RotationMatrix) -> float:
    """Angle (rad, in [0, pi]) of the rotation that takes orientation ``R_a`` to ``R_b``."""
    return matrix_rotation_angle(R_a.matrix(), R_b.matrix())


def matrix_rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """:func:`rotation_angle` for 3x3 numpy rotation matrices (trace(Ra^T Rb) = sum(Ra * Rb))."""
    c = (float((Ra * Rb).sum()) - 1.0) / 2.0
    return math.acos(min(1.0, max(-1.0, c)))


def matrix_rpy(R: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw (rad) of a rotation matrix R = Rz(yaw) Ry(pitch) Rx(roll), Drake's convention."""
    return np.array([math.atan2(R[2, 1], R[2, 2]), math.asin(min(1.0, max(-1.0, -R[2, 0]))), math.atan2(R[1, 0], R[0, 0])])


def pose_error(X_actual: RigidTransform, X_goal: RigidTransform) -> tuple[float, float]:
    """(position error in m, orientation error in rad) between two poses expressed in W."""
    d = X_goal.translation() - X_actual.translation()
    return math.sqrt(float(d @ d)), rotation_angle(X_actual.rotation(), X_goal.rotation())


def pose_offset(X_actual: RigidTransform, X_goal: RigidTransform) -> np.ndarray:
    """The paper's pose offset S = [dx, dy, dz, d_alpha, d_beta, d_gamma] from actual to goal.

    Position part: goal minus actual, in W (m). Orientation part: roll-pitch-yaw (rad) of the
    rotation R_actual^T R_goal, i.e. the rotation still to be made, expressed in the current TCP
    frame; it is zero exactly when the orientations agree and avoids the wrap-around of
    differencing two absolute RPY triples.
    """
    dp = X_goal.translation() - X_actual.translation()
    drpy = matrix_rpy(X_actual.rotation().matrix().T @ X_goal.rotation().matrix())
    return np.concatenate([dp, drpy])


def pose_to_dict(X: RigidTransform) -> dict[str, list[float]]:
    """JSON-friendly form of a pose: position (m) and rotation matrix rows."""
    return {"position": X.translation().tolist(), "rotation": X.rotation().matrix().tolist()}


def pose_from_dict(d: dict) -> RigidTransform:
    """Inverse of :func:`pose_to_dict`."""
    return RigidTransform(RotationMatrix(np.asarray(d["rotation"], dtype=float)), np.asarray(d["position"], dtype=float))
