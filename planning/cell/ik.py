"""Collision-free inverse kinematics for TCP goal poses.

Two solvers behind one call, :func:`solve_ik`:

- ``analytic`` (the default for a UR5 arm, as the shipped cell's is): the closed form of
  :mod:`planning.cell.analytic_ik`, every branch at once in microseconds; deterministic.
- ``numeric`` (any arm): Drake's ``InverseKinematics`` from several initial guesses drawn from
  a seeded generator (the first is the nominal configuration), so the same seed gives the same
  solutions; about 9 ms per guess here.

A solution is kept only if it reaches the pose within the tolerances below, lies within the
joint limits and is collision-free in the query it is asked in (a :class:`planning.cell.query.CellQuery`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from planning.cell.analytic_ik import ur5_ik_branches, ur5_tcp_offset
from planning.cell.model import Cell
from planning.cell.poses import pose_error
from planning.cell.query import CellQuery

#: Accepted TCP position error of an IK solution (m).
IK_POSITION_TOLERANCE = 1e-5
#: Accepted TCP orientation error of an IK solution (rad).
IK_ORIENTATION_TOLERANCE = 1e-4

#: Nominal "elbow up, wrist down" posture of a UR5 the solver is pulled towards (rad).
NOMINAL_Q = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])


def nominal_configuration(cell: Cell) -> np.ndarray:
    """The posture (rad) IK is pulled towards: ``cell.yaml``'s ``ik.nominal_deg``; else
    :data:`NOMINAL_Q` for an arm with the UR5's kinematics; else the middle of the joint limits
    (each limit taken at most pi from 0, for joints without one)."""
    if cell.config.ik_nominal is not None:
        return cell.check_configuration(cell.config.ik_nominal, name="ik.nominal_deg")
    if ur5_tcp_offset(cell) is not None:
        return NOMINAL_Q
    return (np.maximum(cell.lower_limits, -np.pi) + np.minimum(cell.upper_limits, np.pi)) / 2


#: The solvers :func:`solve_ik` can use.
IK_METHODS = ("auto", "analytic", "numeric")


@dataclass
class IkResult:
    """Outcome of :func:`solve_ik`. ``q`` is None when no collision-free solution was found."""

    q: np.ndarray | None
    position_error: float = float("inf")
    orientation_error: float = float("inf")
    solver_calls: int = 0
    rejected_in_collision: int = 0
    solutions: list[np.ndarray] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return self.q is not None


def check_pose(X: RigidTransform, *, name: str = "pose") -> RigidTransform:
    """Return ``X`` after checking it is a usable pose: a RigidTransform with a finite
    translation (m) and a finite rotation. (Drake's IK aborts the interpreter on NaN bounds.)

    Raises:
        ValueError: it is not a RigidTransform, or holds NaN or infinite entries.
    """
    if not isinstance(X, RigidTransform):
        raise ValueError(f"{name} must be a pydrake RigidTransform (W frame, m), got {type(X).__name__}.")
    if not np.all(np.isfinite(X.GetAsMatrix4())):
        raise ValueError(
            f"{name} must be finite, got translation {X.translation().tolist()} m and a rotation with NaN or infinite entries."
            if np.all(np.isfinite(X.translation()))
            else f"{name} must be finite, got translation {X.translation().tolist()} m."
        )
    return X


def solve_ik(
    cell: Cell,
    X_WT: RigidTransform,
    query: CellQuery,
    *,
    rng: np.random.Generator | int | None = 0,
    num_seeds: int | None = None,
    q_nominal: np.ndarray | None = None,
    seed_spread: float | None = None,
    stop_at_first: bool = True,
    method: str = "auto",
) -> IkResult:
    """Collision-free joint configurations that put the TCP at pose ``X_WT`` (W frame).

    Args:
        cell: the cell.
        X_WT: goal pose of the TCP in W.
        query: the state a solution must be collision-free in (attached and fixed objects,
            margin), e.g. ``task.query(cell)``.
        rng: generator or integer seed for the initial guesses (deterministic for a given seed).
        num_seeds: how many initial guesses to try at most; default ``cell.yaml``'s ``ik.seeds`` (8).
        q_nominal: posture (rad) the solver is pulled towards and the first guess; default
            :func:`nominal_configuration`.
        seed_spread: standard deviation (rad) of the later guesses around ``q_nominal``; default
            ``cell.yaml``'s ``ik.seed_spread`` (0.6).
        stop_at_first: return after the first accepted solution (numeric; the closed form
            returns every collision-free branch).
        method: ``"analytic"`` (UR5 arms only), ``"numeric"``, or ``"auto"``: analytic when the
            arm is a UR5 (:func:`planning.cell.analytic_ik.ur5_tcp_offset`), else numeric. The
            closed form ignores ``rng``, ``num_seeds`` and ``seed_spread``; it counts as one
            solver call.

    Returns:
        An :class:`IkResult`; ``q`` is the accepted solution closest to ``q_nominal`` (L2, rad).

    Raises:
        ValueError: ``X_WT`` is not a finite pose, ``num_seeds`` < 1, an unknown ``method``,
            or ``"analytic"`` for an arm that is not a UR5.
    """
    check_pose(X_WT, name="X_WT")
    num_seeds = cell.config.ik_seeds if num_seeds is None else num_seeds
    seed_spread = cell.config.ik_seed_spread if seed_spread is None else seed_spread
    if int(num_seeds) < 1:
        raise ValueError(f"num_seeds must be at least 1, got {num_seeds!r}.")
    if method not in IK_METHODS:
        raise ValueError(f"unknown IK method {method!r}; use one of {', '.join(IK_METHODS)}.")
    if method == "analytic" or (method == "auto" and ur5_tcp_offset(cell) is not None):
        q_nom = nominal_configuration(cell) if q_nominal is None else cell.check_configuration(q_nominal, name="q_nominal")
        return _solve_analytic(cell, X_WT, query, q_nom)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    q_nom = nominal_configuration(cell) if q_nominal is None else cell.check_configuration(q_nominal, name="q_nominal")
    plant = cell.plant
    result = IkResult(q=None)
    lo, hi = cell.lower_limits, cell.upper_limits
    guesses = [q_nom] + [np.clip(q_nom + seed_spread * gen.standard_normal(len(q_nom)), lo, hi) for _ in range(num_seeds - 1)]
    for guess in guesses:
        ik = InverseKinematics(plant, plant.CreateDefaultContext(), with_joint_limits=True)
        tcp = plant.GetFrameByName(cell.config.tcp_frame)
        p = X_WT.translation()
        ik.AddPositionConstraint(tcp, np.zeros(3), plant.world_frame(), p, p)
        ik.AddOrientationConstraint(tcp, RotationMatrix(), plant.world_frame(), X_WT.rotation(), 1e-6)
        q = ik.q()
        ik.prog().AddQuadraticErrorCost(0.05 * np.eye(len(q_nom)), q_nom, q)
        ik.prog().SetInitialGuess(q, guess)
        sol = Solve(ik.prog())
        result.solver_calls += 1
        if not sol.is_success():
            continue
        if _accept(cell, result, np.clip(sol.GetSolution(q), lo, hi), X_WT, query) and stop_at_first:
            break
    return _choose(cell, result, X_WT, q_nom)


def _solve_analytic(cell: Cell, X_WT: RigidTransform, query: CellQuery, q_nom: np.ndarray) -> IkResult:
    result = IkResult(q=None, solver_calls=1)
    for q in ur5_ik_branches(cell, X_WT, q_nom):
        _accept(cell, result, q, X_WT, query)
    return _choose(cell, result, X_WT, q_nom)


def _accept(cell: Cell, result: IkResult, q: np.ndarray, X_WT: RigidTransform, query: CellQuery) -> bool:
    """Add ``q`` to ``result.solutions`` if it reaches ``X_WT`` within the tolerances and is
    collision-free in ``query`` (counting it as rejected if it collides); whether it was added."""
    dp, dr = pose_error(cell.tcp_pose(q), X_WT)
    if dp > IK_POSITION_TOLERANCE or dr > IK_ORIENTATION_TOLERANCE:
        return False
    if cell.in_collision(q, query):
        result.rejected_in_collision += 1
        return False
    result.solutions.append(q)
    return True


def _choose(cell: Cell, result: IkResult, X_WT: RigidTransform, q_nom: np.ndarray) -> IkResult:
    """Sort the accepted solutions by distance to ``q_nom`` and take the closest as ``q``."""
    if result.solutions:
        result.solutions.sort(key=lambda s: float(np.linalg.norm(s - q_nom)))
        result.q = result.solutions[0]
        result.position_error, result.orientation_error = pose_error(cell.tcp_pose(result.q), X_WT)
    return result
