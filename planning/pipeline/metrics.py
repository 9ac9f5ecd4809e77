"""Metrics of a planned, time-parameterised motion, the same for every planner.

Definitions (units):
- success: a path was found, TOPP-RA timed it within the joint velocity and acceleration
  limits, the trajectory sampled densely is collision-free, and its final TCP pose is within
  ``POSITION_TOLERANCE`` (m) and ``ORIENTATION_TOLERANCE`` (rad) of the task's goal pose.
- planning time (s): the planner's own wall-clock time, simplification excluded.
- joint path length (rad): sum over the densely sampled trajectory of the Euclidean norm of
  consecutive joint-vector differences.
- TCP path length (m): the same for the TCP position in W.
- duration (s): the trajectory's duration under TOPP-RA.
- minimum clearance (m): the smallest signed distance between the arm (with a held bobbin) and
  anything else along the trajectory; distances beyond ``CLEARANCE_INFLUENCE`` are reported as
  that value.
- RMS jerk (rad/s^3): sqrt of (1/T) * integral of |d3q/dt3|^2 dt, with the jerk taken by finite
  differences of the acceleration sampled at ``JERK_RATE``; lower is smoother.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.cell.model import Cell
from planning.cell.poses import pose_error
from planning.cell.query import CellQuery
from planning.pipeline.timing import TimedPath, limit_ratios
from planning.tasks import ORIENTATION_TOLERANCE, POSITION_TOLERANCE, Task

#: Clearance queries look this far (m); farther is reported as this value.
CLEARANCE_INFLUENCE = 0.25
#: Sampling rate (Hz) of the acceleration used for the jerk estimate.
JERK_RATE = 200.0
#: The raw-path check samples edges this much finer than the cell's edge step.
RAW_CHECK_FACTOR = 0.25
#: At most this many configurations are used for the clearance of one trajectory.
CLEARANCE_SAMPLES = 150


@dataclass
class TrajectoryCheck:
    """Dense re-check of a trajectory. ``reason`` says what failed (empty when ``ok``)."""

    ok: bool
    reason: str
    samples: np.ndarray  # configurations checked (rad)
    collides: bool  # a sample is in collision or outside the position limits
    exceeds_limits: bool  # velocity or acceleration above the limits
    misses_goal: bool  # the final TCP pose is outside the goal tolerances
    velocity_ratio: float  # peak |qd| / limit
    acceleration_ratio: float  # peak |qdd| / limit
    final_position_error: float  # m
    final_orientation_error: float  # rad
    outside_limits: bool = False  # a sample is outside the joint position limits (``collides`` is set too)


@dataclass
class MotionMetrics:
    """Metrics of a successful motion (see the module docstring for definitions)."""

    joint_path_length: float
    tcp_path_length: float
    duration: float
    min_clearance: float
    rms_jerk: float


def dense_samples(cell: Cell, traj: TimedPath, resolution: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and configurations of ``traj`` no more than ``resolution`` rad apart (L2).

    Uses the velocity-limit bound: at most |v_max|_2 rad/s of joint-space speed, so a time step
    of resolution / |v_max|_2 is always fine enough.
    """
    step = float(resolution or cell.edge_step)
    dt = step / float(np.linalg.norm(cell.velocity_limits))
    n = max(2, int(np.ceil(traj.duration / dt)) + 1)
    t = np.linspace(0.0, traj.duration, n)
    return t, traj.positions(t)


def jerk_ratio(traj: TimedPath, jerk_limits: np.ndarray, rate: float = JERK_RATE) -> float:
    """Largest |d3q/dt3| / j_max, by finite differences of accelerations sampled at ``rate`` Hz
    (exact for a piecewise-constant jerk, as Ruckig's)."""
    t = traj.sample_times(rate)
    if len(t) < 2:
        return 0.0
    jerk = np.diff(traj.accelerations(t), axis=0) / np.diff(t)[:, None]
    return float(np.max(np.abs(jerk) / np.asarray(jerk_limits, dtype=float)))


def check_trajectory(
    cell: Cell, traj: TimedPath, task: Task, *, resolution: float | None = None, jerk_limits: np.ndarray | None = None
) -> TrajectoryCheck:
    """Re-check a trajectory densely: limits (velocity, acceleration, and jerk when
    ``jerk_limits``, rad/s^3, are given), collisions (task's bobbin state) and the goal."""
    t, qs = dense_samples(cell, traj, resolution)
    rv, ra = limit_ratios(traj, cell.velocity_limits, cell.acceleration_limits)
    rj = jerk_ratio(traj, jerk_limits) if jerk_limits is not None else 0.0
    dp, dr = pose_error(cell.tcp_pose(qs[-1]), task.goal_pose)
    reasons = []
    exceeds = rv > 1.0 + 1e-3 or ra > 1.0 + 1e-3 or rj > 1.0 + 1e-3
    if rv > 1.0 + 1e-3:
        reasons.append(f"velocity {rv:.3f}x the limit")
    if ra > 1.0 + 1e-3:
        reasons.append(f"acceleration {ra:.3f}x the limit")
    if rj > 1.0 + 1e-3:
        reasons.append(f"jerk {rj:.3f}x the limit")
    collides = outside = False
    if not within_position_limits(cell, qs):
        reasons.append("leaves the joint position limits")
        collides = outside = True
    else:
        query = task.query(cell)
        hits = np.flatnonzero(cell.in_collision_batch(qs, query))
        pairs = cell.colliding_pairs(qs[int(hits[0])], query) if hits.size else []
        if hits.size:
            k = int(hits[0])
            what = ", ".join(f"{a}-{b}" for a, b in pairs[:2]) or "contact"
            reasons.append(f"collides at t={t[k]:.3f} s ({what})")
            collides = True
    misses = dp > POSITION_TOLERANCE or dr > ORIENTATION_TOLERANCE
    if misses:
        reasons.append(f"ends {dp * 1000:.1f} mm / {np.degrees(dr):.2f} deg from the goal pose")
    return TrajectoryCheck(not reasons, "; ".join(reasons), qs, collides, exceeds, misses, rv, ra, dp, dr, outside)


def within_position_limits(cell: Cell, qs: np.ndarray) -> bool:
    """Whether every configuration of ``qs`` (n, joints; rad) lies within the joint position
    limits (a cubic fit through a path near a limit can overshoot it)."""
    return cell.within_limits(qs.min(axis=0)) and cell.within_limits(qs.max(axis=0))


def path_collision_free(cell: Cell, path: np.ndarray, kind: str, task: Task) -> tuple[bool, str]:
    """Whether a planner's path is collision-free as the planner meant it, in the task's
    query, with no margin: a ``"linear"`` path edge by edge, a ``"spline"`` path (knots
    of a natural cubic spline in arc length, as :func:`planning.pipeline.timing.time_parameterize` fits
    it) sampled along the spline, both at :data:`RAW_CHECK_FACTOR` x the cell's edge step.

    Finer than the edge step the planners check with: an edge free at its 0.02 rad samples can
    touch an obstacle between them (the learned rollouts' did, with the held bobbin and the tall
    obstacle), and the timed trajectory's re-check, sampled elsewhere, would then report a
    collision that the timing never made. Returns (ok, where it collides)."""
    path = np.asarray(path, dtype=float)
    step = cell.edge_step * RAW_CHECK_FACTOR
    if kind == "linear":
        free = cell.edges_collision_free(list(zip(path[:-1], path[1:])), task.query(cell), resolution=step)
        bad = np.flatnonzero(~free)
        return (True, "") if bad.size == 0 else (False, f"edge {int(bad[0])} of {len(path) - 1} collides")
    from planning.pipeline.timing import spline_through

    spline, length = spline_through(path)
    qs = spline(np.linspace(0.0, length, max(2, int(np.ceil(length / step)) + 1)))
    outside = ~((qs >= cell.lower_limits - 1e-9) & (qs <= cell.upper_limits + 1e-9)).all(axis=1)
    if outside.any():
        return False, "the spline through the knots leaves the joint limits"
    hits = np.flatnonzero(cell.in_collision_batch(qs, task.query(cell)))
    return (True, "") if hits.size == 0 else (False, f"the spline through the knots collides at s={int(hits[0]) * step:.3f} rad")


def joint_path_length(qs: np.ndarray) -> float:
    """Sum of Euclidean joint-space steps along a sampled path (rad)."""
    return float(np.linalg.norm(np.diff(qs, axis=0), axis=1).sum()) if len(qs) > 1 else 0.0


def tcp_path_length(cell: Cell, qs: np.ndarray) -> float:
    """Length of the TCP's polyline in W over a sampled path (m)."""
    p = np.array([cell.tcp_position(q) for q in qs])
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def rms_jerk(traj: TimedPath, rate: float = JERK_RATE) -> float:
    """Root-mean-square jerk (rad/s^3) by finite differences of sampled accelerations."""
    t = traj.sample_times(rate)
    if len(t) < 3 or traj.duration <= 0:
        return 0.0
    jerk = np.diff(traj.accelerations(t), axis=0) / np.diff(t)[:, None]
    return float(np.sqrt(np.mean(np.sum(jerk**2, axis=1))))


def min_clearance(cell: Cell, qs: np.ndarray, query: CellQuery, max_samples: int = CLEARANCE_SAMPLES) -> float:
    """Smallest signed distance (m) over (a uniform subset of) the sampled configurations, in
    ``query``'s objects (e.g. ``task.query(cell)``)."""
    idx = np.unique(np.linspace(0, len(qs) - 1, min(len(qs), max_samples)).round().astype(int))
    d = float(np.min(cell.clearance_batch(qs[idx], query, influence_distance=CLEARANCE_INFLUENCE)))
    return float(min(d, CLEARANCE_INFLUENCE))


def motion_metrics(cell: Cell, traj: TimedPath, check: TrajectoryCheck, task: Task) -> MotionMetrics:
    """All metrics of ``task``'s checked trajectory; the clearance in the task's bobbin state."""
    qs = check.samples
    clearance = min_clearance(cell, qs, task.query(cell))
    return MotionMetrics(
        joint_path_length=joint_path_length(qs),
        tcp_path_length=tcp_path_length(cell, qs),
        duration=traj.duration,
        min_clearance=clearance,
        rms_jerk=rms_jerk(traj),
    )
