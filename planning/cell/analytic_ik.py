"""Closed-form inverse kinematics of a UR5 arm (the ``ur-analytic-ik`` package).

``ur_analytic_ik.ur5`` solves the UR5's flange pose (its DH frame 6) for all up to eight
branches (shoulder left/right, elbow up/down, wrist flipped or not) in microseconds. A cell
uses it when its arm *is* a UR5: :func:`ur5_tcp_offset` compares the package's forward
kinematics with the cell's own at a few configurations and returns the fixed flange-to-TCP
transform (0.13 m along the tool's z for the shipped claw) only if they agree everywhere, so
an arm with other link lengths never gets a wrong answer; it falls back to numeric IK
(:func:`planning.cell.ik.solve_ik`).

Frames: W is the arm's base frame (the DH base of the UR5, as ``cell.yaml`` defines it);
poses are X_WT of the cell's TCP frame, in metres.
"""

from __future__ import annotations

import weakref

import numpy as np
from pydrake.math import RigidTransform

from planning.cell.model import Cell

try:  # an optional speed-up: without the package every arm uses numeric IK
    from ur_analytic_ik import ur5 as _ur5
except ImportError:  # pragma: no cover - the package is a declared dependency
    _ur5 = None

#: Largest difference (m, and rotation-matrix entries) between the package's FK and the cell's
#: for the arm to count as a UR5.
FK_MATCH_TOLERANCE = 1e-9
#: How many configurations the FKs are compared at: the first the UR5's upright posture (the
#: flange-to-TCP transform is taken there), clipped into the arm's limits, the others drawn
#: (seeded) inside them, so an arm with narrower limits is compared, never refused.
PROBES = 6
_FIRST_PROBE = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])

_OFFSETS: weakref.WeakKeyDictionary[Cell, np.ndarray | None] = weakref.WeakKeyDictionary()


def ur5_tcp_offset(cell: Cell) -> np.ndarray | None:
    """The flange-to-TCP transform (4x4, m) if ``cell``'s arm has the UR5's kinematics, else None.

    Computed once per cell: X_FT = X_WF(q)^-1 X_WT(q) at one configuration, then the cell's TCP
    pose and the package's ``X_WF(q) X_FT`` must agree within :data:`FK_MATCH_TOLERANCE` at
    :data:`PROBES` configurations drawn inside the arm's joint limits. Any arm may be asked: one
    that is not a UR5 gets None (and the numeric IK)."""
    if cell in _OFFSETS:
        return _OFFSETS[cell]
    offset = None
    if _ur5 is not None and cell.num_joints == 6:
        lo = np.maximum(cell.lower_limits, -np.pi)
        hi = np.minimum(cell.upper_limits, np.pi)
        probes = np.vstack([np.clip(_FIRST_PROBE, lo, hi), np.random.default_rng(0).uniform(lo, hi, size=(PROBES - 1, 6))])
        flange = [np.asarray(_ur5.forward_kinematics(*q), dtype=float) for q in probes]
        tcp = [cell.tcp_pose(q).GetAsMatrix4() for q in probes]
        candidate = np.linalg.inv(flange[0]) @ tcp[0]
        if all(np.max(np.abs(f @ candidate - t)) < FK_MATCH_TOLERANCE for f, t in zip(flange, tcp)):
            offset = candidate
    _OFFSETS[cell] = offset
    return offset


def ur5_ik_branches(cell: Cell, X_WT: RigidTransform, q_nominal: np.ndarray) -> list[np.ndarray]:
    """Every closed-form solution (rad) of TCP pose ``X_WT`` within the cell's joint limits, with
    each joint moved by whole turns to lie closest to ``q_nominal`` (joints of range above 2 pi
    reach the same pose at several angles); collisions are not checked. Empty when the pose is
    out of reach.

    Raises:
        ValueError: the cell's arm is not a UR5 (:func:`ur5_tcp_offset` is None).
    """
    offset = ur5_tcp_offset(cell)
    if offset is None:
        raise ValueError("the cell's arm does not have the UR5's kinematics: use planning.cell.ik.solve_ik's numeric IK.")
    lo, hi = cell.lower_limits, cell.upper_limits
    branches = []
    for q in _ur5.inverse_kinematics_with_tcp(X_WT.GetAsMatrix4(), offset):
        q = np.asarray(q, dtype=float)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            continue
        q = q + 2 * np.pi * np.round((q_nominal - q) / (2 * np.pi))  # the turn closest to the nominal posture
        q = np.where(q > hi, q - 2 * np.pi, q)
        q = np.where(q < lo, q + 2 * np.pi, q)
        if np.all(q >= lo) and np.all(q <= hi):
            branches.append(q)
    return branches
