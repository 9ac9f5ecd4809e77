"""Time parameterisation with TOPP-RA, identical for every planner.

A joint path (waypoints, rad) becomes a trajectory q(t) that respects the model's joint
velocity and acceleration limits. TOPP-RA enforces the limits at its grid points only; sampled
densely, the acceleration overshoots between them (1.03-1.10x with ``ParametrizeConstAccel``,
1.12-1.35x with the default parametrizer, measured here). So the acceleration limit handed to TOPP-RA is scaled by
``accel_margin`` and the sampled trajectory is checked against the true limits; if it still
exceeds them the margin is tightened and TOPP-RA run again, a few times at most. A trajectory
that cannot be made to fit is reported as such, never silently accepted. A straight path is
timed in closed form (:func:`straight_line_trajectory`): the same optimum, without the grid.
"""

from __future__ import annotations

import bisect
import functools
import logging
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
from scipy.interpolate import PPoly
from toppra.algorithm.algorithm import ParameterizationReturnCode

logging.getLogger("toppra").setLevel(logging.WARNING)

#: Default sampling rate (Hz) of :meth:`Trajectory.sample_times`.
CHECK_RATE = 1000.0
#: Relative slack for round-off when comparing sampled peaks with the limits (TOPP-RA puts the
#: velocity exactly on its limit at grid points).
NUMERICAL_SLACK = 1e-6
#: Samples per TOPP-RA grid interval when checking velocities and accelerations.
CHECK_SAMPLES_PER_INTERVAL = 12


class TimingError(RuntimeError):
    """TOPP-RA found no feasible parameterisation, or the result breaks the limits."""


class TimedPath(Protocol):
    """What the checks, the metrics and the viewer read of a timed joint trajectory: TOPP-RA's
    :class:`Trajectory` and Ruckig's :class:`planning.pipeline.jerk_timing.JerkLimitedTrajectory` both
    have it (t in s, q in rad)."""

    waypoints: np.ndarray

    @property
    def duration(self) -> float: ...

    def positions(self, t: np.ndarray) -> np.ndarray: ...

    def velocities(self, t: np.ndarray) -> np.ndarray: ...

    def accelerations(self, t: np.ndarray) -> np.ndarray: ...

    def interval_end_accelerations(self) -> np.ndarray: ...

    def limit_check_times(self) -> np.ndarray: ...

    def sample_times(self, rate: float = ...) -> np.ndarray: ...

    def speed_bounds(self) -> tuple[np.ndarray, np.ndarray]: ...

    def position_at(self, t: float) -> np.ndarray: ...


@dataclass
class Trajectory:
    """A time-parameterised joint trajectory q(t), t in [0, duration] (s), q in rad.

    The path is a cubic spline q(s) in the arc-length parameter s (rad); TOPP-RA's
    parameterisation is kept as path velocities ``sd`` at grid points ``s_grid`` with constant
    path acceleration in between (toppra's ``ParametrizeConstAccel`` model), evaluated here
    vectorised.
    """

    waypoints: np.ndarray  # the geometric path's knots (rad), shape (n, 6)
    path: PPoly  # q(s), a piecewise cubic in s (rad); path(s, k) is its k-th derivative
    s_grid: np.ndarray  # grid of path positions (rad)
    sd_grid: np.ndarray  # path velocity at the grid points (rad/s)
    accel_scale: float  # fraction of the acceleration limit handed to TOPP-RA

    def __post_init__(self) -> None:
        ds = np.diff(self.s_grid)
        self._t_grid = np.concatenate([[0.0], np.cumsum(2.0 * ds / (self.sd_grid[:-1] + self.sd_grid[1:]))])
        self._sdd = 0.5 * np.diff(self.sd_grid**2) / ds
        self._knots, self._coef = np.asarray(self.path.x), np.asarray(self.path.c)  # q(s) = sum_k c[k] (s - x_i)^(3 - k)
        # position_at's lookups, as Python floats and per-piece (4, joints) coefficient blocks
        self._lists = (self._t_grid.tolist(), self.s_grid.tolist(), self.sd_grid.tolist(), self._sdd.tolist(), self._knots.tolist())
        self._blocks = np.ascontiguousarray(np.moveaxis(self._coef, 1, 0))

    @property
    def duration(self) -> float:
        """Duration (s)."""
        return float(self._t_grid[-1])

    def _params(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        i = np.clip(np.searchsorted(self._t_grid, t, side="right") - 1, 0, len(self._sdd) - 1)
        dt = t - self._t_grid[i]
        u = self._sdd[i]
        return self.s_grid[i] + self.sd_grid[i] * dt + 0.5 * u * dt**2, self.sd_grid[i] + u * dt, u

    def positions(self, t: np.ndarray) -> np.ndarray:
        """q(t) in rad, shape (len(t), 6)."""
        s, _, _ = self._params(t)
        return self.path(np.clip(s, 0.0, self.s_grid[-1]))

    def position_at(self, t: float) -> np.ndarray:
        """q(t) in rad at one time ``t`` (s, clipped to [0, duration]): :meth:`positions` for
        one time, without its array overhead."""
        times, s_grid, sd_grid, sdd, knots = self._lists
        t = min(max(float(t), 0.0), times[-1])
        i = min(max(bisect.bisect_right(times, t) - 1, 0), len(sdd) - 1)
        dt = t - times[i]
        s = min(max(s_grid[i] + sd_grid[i] * dt + 0.5 * sdd[i] * dt * dt, 0.0), s_grid[-1])
        k = min(max(bisect.bisect_right(knots, s) - 1, 0), len(knots) - 2)
        u = s - knots[k]
        return np.array([u * u * u, u * u, u, 1.0]) @ self._blocks[k]

    def velocities(self, t: np.ndarray) -> np.ndarray:
        """dq/dt in rad/s, shape (len(t), 6)."""
        s, v, _ = self._params(t)
        return self.path(s, 1) * v[:, None]

    def accelerations(self, t: np.ndarray) -> np.ndarray:
        """d2q/dt2 in rad/s^2, shape (len(t), 6)."""
        s, v, u = self._params(t)
        return self.path(s, 2) * (v**2)[:, None] + self.path(s, 1) * u[:, None]

    def times_at(self, s: np.ndarray) -> np.ndarray:
        """Times (s) at which the motion passes path positions ``s`` (rad), inverting s(t)."""
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self.s_grid[-1])
        i = np.clip(np.searchsorted(self.s_grid, s, side="right") - 1, 0, len(self._sdd) - 1)
        ds, v, u = s - self.s_grid[i], self.sd_grid[i], self._sdd[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            quad = (np.sqrt(np.maximum(v**2 + 2.0 * u * ds, 0.0)) - v) / u
            lin = ds / v
        dt = np.where(np.abs(u) > 1e-12, quad, lin)
        return self._t_grid[i] + np.nan_to_num(dt, nan=0.0, posinf=0.0)

    def interval_end_accelerations(self) -> np.ndarray:
        """d2q/dt2 (rad/s^2) at the end of each grid interval, with that interval's path
        acceleration: the left limits at the grid points, where the acceleration jumps."""
        s, sd = self.s_grid[1:], self.sd_grid[1:]
        return self.path(s, 2) * (sd**2)[:, None] + self.path(s, 1) * self._sdd[:, None]

    def grid_sample_times(self, per_interval: int = CHECK_SAMPLES_PER_INTERVAL) -> np.ndarray:
        """``per_interval`` evenly spaced times (s) inside every TOPP-RA grid interval, plus the end.

        The acceleration peaks between grid points, wherever they are in time; sampling each
        interval finds them whatever the interval's duration.
        """
        t0, t1 = self._t_grid[:-1, None], self._t_grid[1:, None]
        frac = np.arange(per_interval)[None, :] / per_interval
        return np.concatenate([(t0 + (t1 - t0) * frac).ravel(), [self.duration]])

    def limit_check_times(self) -> np.ndarray:
        """Where the velocity and acceleration peaks can be (s): inside every grid interval, at
        1 kHz, and at the spline's knots (where d3q/ds3 jumps)."""
        knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1))])
        return np.unique(np.concatenate([self.grid_sample_times(), self.sample_times(), self.times_at(knots)]))

    def sample_times(self, rate: float = CHECK_RATE) -> np.ndarray:
        """Evenly spaced times (s) covering [0, duration] at ``rate`` Hz, both ends included."""
        n = max(2, int(np.ceil(self.duration * rate)) + 1)
        return np.linspace(0.0, self.duration, n)

    def speed_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Sound bounds on every joint's speed, piece by piece: ``(times, bounds)``, times (s,
        m + 1 increasing, 0 to the duration) and bounds (m, joints; rad/s) with
        ``|qd_j(t)| <= bounds[i, j]`` for every t in ``[times[i], times[i + 1]]``.

        The pieces are TOPP-RA's grid intervals. On one, ``qd_j = q_j'(s) * sd``: the path
        velocity ``sd`` is monotone (constant path acceleration, so ``sd^2`` is linear in s)
        and at most the larger of its two grid values, and ``|q_j'(s)|``, a quadratic on each
        spline piece, is largest at the interval's ends, at a knot inside it, or at a vertex of
        a piece's quadratic inside it; all of these are evaluated, so the bound is exact up to
        round-off (a relative 1e-9 is added)."""
        knots, c = self._knots, self._coef
        with np.errstate(divide="ignore", invalid="ignore"):
            u = -c[1] / (3.0 * c[0])  # the vertex of q_j' = 3 c0 u^2 + 2 c1 u + c2 in each piece
        width = np.diff(knots)[:, None]
        inside = np.isfinite(u) & (u > 0) & (u < width)
        vertices = (knots[:-1, None] + np.where(inside, u, 0.0))[inside]
        s = np.unique(np.concatenate([self.s_grid, knots, vertices]))
        s = s[(s >= self.s_grid[0]) & (s <= self.s_grid[-1])]
        speed = np.abs(self.path(s, 1))
        starts = np.searchsorted(s, self.s_grid[:-1], side="left")
        ends = np.searchsorted(s, self.s_grid[1:], side="left")
        peak = np.maximum(np.maximum.reduceat(speed, starts, axis=0), speed[ends])
        sd = np.maximum(self.sd_grid[:-1], self.sd_grid[1:])
        return self._t_grid.copy(), peak * sd[:, None] * (1.0 + 1e-9)


def densify(waypoints: np.ndarray, max_step: float) -> np.ndarray:
    """Insert points along each straight segment so consecutive points are <= ``max_step`` rad apart.

    A cubic spline through the densified points hugs the piecewise-linear path, cutting corners
    only near the original waypoints.
    """
    pts = [waypoints[0]]
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / max_step)))
        pts.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    return np.array(pts)


def _dedupe(waypoints: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    keep = [0] + [i for i in range(1, len(waypoints)) if np.linalg.norm(waypoints[i] - waypoints[i - 1]) > eps]
    return waypoints[keep]


def spline_through(waypoints: np.ndarray) -> tuple[toppra.SplineInterpolator, float]:
    """The natural cubic spline q(s) through distinct ``waypoints`` (rad), parameterised by
    cumulative joint-space chord length s (rad), and its total s: the geometric path that
    :func:`time_parameterize` times."""
    wp = _dedupe(np.asarray(waypoints, dtype=float))
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(wp, axis=0), axis=1))])
    return toppra.SplineInterpolator(ss, wp, bc_type="natural"), float(ss[-1])


def time_parameterize(
    waypoints: np.ndarray,
    velocity_limits: np.ndarray,
    acceleration_limits: np.ndarray,
    *,
    gridpoints: int | None = None,
    accel_margin: float = 0.9,
    max_attempts: int = 8,
) -> Trajectory:
    """Fastest trajectory along a cubic spline through ``waypoints`` within the joint limits.

    The spline (natural end conditions, so two waypoints give a straight line) is parameterised
    by cumulative joint-space arc length (rad); the motion starts and ends at rest. Waypoints
    that all lie on one straight segment (a shortcut to two waypoints, densified or not) are
    timed in closed form instead (:func:`straight_line_trajectory`, the optimum TOPP-RA's grid
    approximates), within the same ``accel_margin`` fraction of the acceleration limit as
    TOPP-RA's first attempt, so a straight path is timed as TOPP-RA would, not favoured.

    Args:
        waypoints: (n, 6) joint configurations (rad), n >= 2.
        velocity_limits: per-joint |dq/dt| limits (rad/s).
        acceleration_limits: per-joint |d2q/dt2| limits (rad/s^2).
        gridpoints: TOPP-RA grid intervals; default 4 per waypoint interval, 100 to 1000.
        accel_margin: first fraction of the acceleration limit given to TOPP-RA.
        max_attempts: how many times TOPP-RA is run; after a result that exceeds a limit the
            grid is doubled (up to 4000 intervals) and the limit it exceeds tightened: the
            acceleration margin x0.85, the velocity given to TOPP-RA by the overshoot and 1 %
            more (a cubic spline between grid points peaks above the velocity TOPP-RA set there).

    Raises:
        ValueError: ``waypoints`` is not an (n, joints) array of finite numbers.
        TimingError: no feasible parameterisation, or none within the limits after
            ``max_attempts``.
    """
    raw = np.asarray(waypoints, dtype=float)
    if raw.ndim != 2 or raw.shape[1] != len(velocity_limits):
        raise ValueError(f"waypoints must be (n, {len(velocity_limits)}) joint angles in rad, got {raw.shape}.")
    if not np.all(np.isfinite(raw)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(raw), axis=1))[0])
        raise ValueError(f"waypoint {bad} is not finite ({raw[bad].tolist()}): every waypoint must be finite joint angles in rad.")
    wp = _dedupe(raw)
    if len(wp) < 2:
        raise TimingError("the path has fewer than two distinct waypoints: nothing to time.")
    v = np.asarray(velocity_limits, dtype=float)
    a = np.asarray(acceleration_limits, dtype=float)
    if _straight(wp):
        return straight_line_trajectory(wp[0], wp[-1], v, a * accel_margin, accel_margin)
    path, length = spline_through(wp)
    n_grid = gridpoints if gridpoints is not None else int(np.clip(4 * (len(wp) - 1), 100, 1000))
    scale, v_scale = accel_margin, 1.0
    worst = ""
    for _ in range(max_attempts):
        constraints = _constraints(tuple((v * v_scale).tolist()), tuple((a * scale).tolist()))
        grid = np.linspace(0.0, length, n_grid + 1)
        algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid, solver_wrapper="seidel")
        algo.compute_parameterization(0.0, 0.0)
        data = algo.problem_data
        if data.return_code != ParameterizationReturnCode.Ok or data.sd_vec is None:
            raise TimingError(f"TOPP-RA found no feasible time parameterisation of this path ({data.return_code}).")
        result = Trajectory(wp, path.cspl, np.asarray(data.gridpoints), np.asarray(data.sd_vec), scale)
        ratio_v, ratio_a = limit_ratios(result, v, a)
        if ratio_v <= 1.0 + NUMERICAL_SLACK and ratio_a <= 1.0 + NUMERICAL_SLACK:
            return result
        worst = f"peak velocity {ratio_v:.4f}x, acceleration {ratio_a:.4f}x the limit"
        if ratio_a > 1.0 + NUMERICAL_SLACK:
            scale *= 0.85
        if ratio_v > 1.0 + NUMERICAL_SLACK:
            v_scale *= 0.99 / ratio_v
        n_grid = min(2 * n_grid, 4000)
    raise TimingError(f"TOPP-RA result exceeds the joint limits after {max_attempts} attempts ({worst}).")


#: Largest distance (rad) of a waypoint from the chord of the first and last for the path to
#: count as one straight segment (timed exactly, :func:`straight_line_trajectory`).
STRAIGHT_TOLERANCE = 1e-9
#: Grid intervals of each acceleration ramp of :func:`straight_line_trajectory`, evenly spaced
#: in time: the path velocity grows linearly along a ramp, so each interval's speed bound
#: (its larger end) is within 1/16 of the speed inside it.
RAMP_INTERVALS = 16


def _straight(wp: np.ndarray) -> bool:
    """Whether distinct waypoints (n, joints; rad) run along one straight segment from the
    first to the last, in order."""
    chord = wp[-1] - wp[0]
    length = float(np.linalg.norm(chord))
    along = (wp - wp[0]) @ (chord / length)
    off = wp - wp[0] - along[:, None] * (chord / length)
    return bool(np.all(np.diff(along) > 0.0) and np.abs(off).max() <= STRAIGHT_TOLERANCE)


def straight_line_trajectory(
    start: np.ndarray, goal: np.ndarray, velocity_limits: np.ndarray, acceleration_limits: np.ndarray, accel_scale: float = 1.0
) -> Trajectory:
    """The time-optimal rest-to-rest motion along the straight joint-space segment
    ``start -> goal`` (rad) within per-joint |dq/dt| <= ``velocity_limits`` (rad/s) and
    |d2q/dt2| <= ``acceleration_limits`` (rad/s^2), in closed form.

    Along ``q(s) = start + s u`` (``u`` the unit direction, ``s`` in rad) the limits are
    ``sd <= V = min_j v_j / |u_j|`` and ``|sdd| <= A = min_j a_j / |u_j|``, so the fastest motion
    accelerates at ``A``, cruises at ``V`` and brakes at ``A`` (a triangle when the segment is
    shorter than ``V^2 / A``): the profile TOPP-RA's grid approximates, exact here, and held as
    a :class:`Trajectory` whose grid intervals carry constant path accelerations (each ramp in
    :data:`RAMP_INTERVALS` intervals). Since ``q''(s) = 0`` the joint accelerations are
    ``u sdd`` exactly, with no overshoot between grid points. ``accel_scale`` is recorded as
    the trajectory's :attr:`Trajectory.accel_scale` (the caller scales the limits).

    Raises:
        ValueError: ``start`` and ``goal`` are the same (or not finite).
    """
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    length = float(np.linalg.norm(goal - start))
    if not (np.isfinite(length) and length > 0.0):
        raise ValueError(f"no straight segment from {start.tolist()} to {goal.tolist()}: start and goal must differ (rad).")
    unit = (goal - start) / length
    path = PPoly(np.stack([np.zeros_like(unit), np.zeros_like(unit), unit, start])[:, None, :], np.array([0.0, length]))
    direction = np.abs(unit)
    moving = direction > 0.0
    vmax = float(np.min(np.asarray(velocity_limits, dtype=float)[moving] / direction[moving]))
    amax = float(np.min(np.asarray(acceleration_limits, dtype=float)[moving] / direction[moving]))
    ramp = min(vmax**2 / (2.0 * amax), length / 2.0)  # s covered by each ramp
    peak = float(np.sqrt(2.0 * amax * ramp))
    frac = np.linspace(0.0, 1.0, RAMP_INTERVALS + 1)  # evenly in time: sd = peak * frac
    s_up, sd_up = ramp * frac**2, peak * frac
    cruise = length - 2.0 * ramp > 1e-12 * length
    s_grid = np.concatenate([s_up, (length - s_up[::-1])[0 if cruise else 1 :]])
    sd_grid = np.concatenate([sd_up, sd_up[::-1][0 if cruise else 1 :]])
    s_grid[-1] = length
    return Trajectory(np.array([start, goal]), path, s_grid, sd_grid, accel_scale)


@functools.lru_cache(maxsize=64)
def _constraints(velocity: tuple[float, ...], acceleration: tuple[float, ...]) -> list:
    """TOPP-RA's joint velocity and acceleration constraints for these limits (rad/s, rad/s^2),
    made once: they hold no path state, and making one checks and formats its limits (~1 ms)."""
    v, a = np.asarray(velocity), np.asarray(acceleration)
    return [toppra.constraint.JointVelocityConstraint(np.c_[-v, v]), toppra.constraint.JointAccelerationConstraint(np.c_[-a, a])]


def limit_ratios(traj: TimedPath, velocity_limits: np.ndarray, acceleration_limits: np.ndarray) -> tuple[float, float]:
    """Largest |qd|/v_max and |qdd|/a_max of any timed trajectory (TOPP-RA's :class:`Trajectory`
    or :class:`planning.pipeline.jerk_timing.JerkLimitedTrajectory`), at its
    :meth:`~Trajectory.limit_check_times` and, where the acceleration jumps, at the left limits
    (:meth:`~Trajectory.interval_end_accelerations`)."""
    t = traj.limit_check_times()
    qd = np.abs(traj.velocities(t)) / velocity_limits
    qdd = np.abs(np.vstack([traj.accelerations(t), traj.interval_end_accelerations()])) / acceleration_limits
    return float(qd.max()), float(qdd.max())
