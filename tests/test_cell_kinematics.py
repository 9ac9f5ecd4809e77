"""Forward kinematics of the Drake model against the UR5's published DH parameters."""

import numpy as np
from pydrake.math import RotationMatrix

from planning.cell.poses import rotation_angle

# UR5 standard DH (Universal Robots' published values), written out here independently of the model.
D = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823]
A = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0]
ALPHA = [np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0]
TCP_OFFSET = 0.13  # claw tip along the flange's z (m), as in the claw's description


def dh_flange(q: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    for i in range(6):
        ct, st = np.cos(q[i]), np.sin(q[i])
        ca, sa = np.cos(ALPHA[i]), np.sin(ALPHA[i])
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, A[i] * ct],
                [st, ct * ca, -ct * sa, A[i] * st],
                [0.0, sa, ca, D[i]],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return T


def test_flange_and_tcp_match_closed_form_dh(cell, rng):
    for _ in range(20):
        q = rng.uniform(cell.lower_limits, cell.upper_limits)
        T = dh_flange(q)
        X_flange = cell.frame_pose(q, "tool0")
        assert np.linalg.norm(X_flange.translation() - T[:3, 3]) < 1e-6
        assert rotation_angle(X_flange.rotation(), RotationMatrix(T[:3, :3])) < 1e-6
        X_tcp = cell.tcp_pose(q)
        p_tcp = T[:3, 3] + TCP_OFFSET * T[:3, 2]
        assert np.linalg.norm(X_tcp.translation() - p_tcp) < 1e-6
        assert rotation_angle(X_tcp.rotation(), RotationMatrix(T[:3, :3])) < 1e-6


def test_limits_are_the_documented_ones(cell):
    assert cell.joint_names[0] == "shoulder_pan_joint" and len(cell.joint_names) == 6
    np.testing.assert_allclose(cell.velocity_limits, np.pi, rtol=1e-6)
    np.testing.assert_allclose(cell.lower_limits, -np.pi, rtol=1e-6)
    np.testing.assert_allclose(cell.upper_limits, np.pi, rtol=1e-6)
    assert np.all(cell.acceleration_limits > 0)
