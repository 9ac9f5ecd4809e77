"""Jerk-limited smoothing of a timed trajectory with Ruckig (``--timing ruckig``).

TOPP-RA's trajectories are time-optimal with bang-bang path acceleration: the joint
accelerations jump, so the jerk is unbounded. This module turns one into a jerk-limited
trajectory the way MoveIt's Ruckig smoothing does: the TOPP-RA trajectory is sampled every
:data:`TARGET_INTERVAL` seconds, and Ruckig moves state to state through those samples, each
sample's position, velocity and acceleration being the next target to reach in that interval,
within the same velocity and acceleration limits and the cell's jerk limits (``jerk_limits``
in ``cell.yaml``). Where a target cannot be reached in time, the whole reference is slowed
down and the chain built again. The motion starts and ends at rest. Between targets Ruckig's time-optimal motion leaves TOPP-RA's
path a little; the harness re-checks the result like every other trajectory (collisions,
limits, jerk, goal).

Only Ruckig's free, offline state-to-state calculation is used: its intermediate-waypoint mode
sends the problem to a cloud service, which these machines (and a cell's controller) cannot
reach.

Units: s, rad, rad/s, rad/s^2, rad/s^3.
"""

from __future__ import annotations

import numpy as np
from ruckig import InputParameter, Result, Ruckig, RuckigError
from ruckig import Trajectory as RuckigTrajectory

from planning.pipeline.timing import CHECK_RATE, TimedPath, TimingError

#: Seconds of the TOPP-RA trajectory between two Ruckig targets.
TARGET_INTERVAL = 0.1
#: Factor by which the reference is slowed down when Ruckig cannot reach a target in time.
SLOWDOWN = 1.1
#: Slow-downs tried before giving up (1.1^24 ~ 10x slower).
MAX_ATTEMPTS = 24
#: Longest piece (s) of the speed bounds of a jerk-limited trajectory.
SPEED_BOUND_PIECE = 0.01
#: Targets are kept this far inside the limits: Ruckig rejects a target exactly on one.
_INSIDE = 1.0 - 1e-6


class JerkLimitedTrajectory:
    """A chain of Ruckig state-to-state motions: positions, velocities and accelerations of
    q(t), t in [0, duration] (s), with the interface of :class:`planning.pipeline.timing.Trajectory`
    that the harness's checks and metrics use."""

    def __init__(
        self,
        waypoints: np.ndarray,
        segments: list[RuckigTrajectory],
        source_duration: float,
        slowdown: float,
        inputs: list[tuple],
        limits: tuple,
    ) -> None:
        self.waypoints = waypoints  # the geometric path's knots (rad), as TOPP-RA's trajectory had them
        self.segments = segments
        self.source_duration = float(source_duration)  # the TOPP-RA trajectory's duration (s)
        self.slowdown = float(slowdown)  # how many times slower than TOPP-RA's the reference was
        self._inputs, self._limits = inputs, limits  # what made the segments: to rebuild them when unpickled
        self._starts = np.concatenate([[0.0], np.cumsum([seg.duration for seg in segments])])

    def __getstate__(self) -> dict:
        """Ruckig's trajectories do not pickle (worker processes send trajectories back): the
        inputs that made them do, and Ruckig recomputes the same motions from them."""
        state = dict(self.__dict__)
        state.pop("segments")
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        otg, inp = _planner(*self._limits)
        self.segments = [_motion(otg, inp, *x)[1] for x in self._inputs]

    @property
    def duration(self) -> float:
        """Duration (s)."""
        return float(self._starts[-1])

    def _states(self, t: np.ndarray, which: int) -> np.ndarray:
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        idx = np.clip(np.searchsorted(self._starts, t, side="right") - 1, 0, len(self.segments) - 1)
        out = np.empty((len(t), len(self.waypoints[0])))
        for k, (i, tk) in enumerate(zip(idx, t)):
            out[k] = self.segments[i].at_time(float(tk - self._starts[i]))[which]
        return out

    def position_at(self, t: float) -> np.ndarray:
        """q(t) in rad at one time ``t`` (s, clipped to [0, duration])."""
        return self._states(np.array([t]), 0)[0]

    def positions(self, t: np.ndarray) -> np.ndarray:
        """q(t) in rad, shape (len(t), joints)."""
        return self._states(t, 0)

    def velocities(self, t: np.ndarray) -> np.ndarray:
        """dq/dt in rad/s."""
        return self._states(t, 1)

    def accelerations(self, t: np.ndarray) -> np.ndarray:
        """d2q/dt2 in rad/s^2 (continuous: the jerk is bounded)."""
        return self._states(t, 2)

    def sample_times(self, rate: float = CHECK_RATE) -> np.ndarray:
        """Evenly spaced times (s) covering [0, duration] at ``rate`` Hz, both ends included."""
        n = max(2, int(np.ceil(self.duration * rate)) + 1)
        return np.linspace(0.0, self.duration, n)

    def limit_check_times(self) -> np.ndarray:
        """1 kHz samples and every segment's ends (s)."""
        return np.unique(np.concatenate([self.sample_times(), self._starts]))

    def speed_bounds(self, piece: float = SPEED_BOUND_PIECE) -> tuple[np.ndarray, np.ndarray]:
        """Sound bounds on every joint's speed, piece by piece: ``(times, bounds)`` as
        :meth:`planning.pipeline.timing.Trajectory.speed_bounds`. Each Ruckig motion is cut into pieces of
        at most ``piece`` s; on a piece ``[a, b]`` with ``|qdd_j| <= A_j`` (the acceleration limit
        Ruckig's profiles keep), ``qd_j(t) <= qd_j(a) + A_j (t - a)`` and
        ``qd_j(t) <= qd_j(b) + A_j (b - t)``, so ``|qd_j| <= |qd_j(a) + qd_j(b)| / 2 + A_j (b - a) / 2``."""
        cuts = [np.linspace(a, b, max(2, int(np.ceil((b - a) / piece)) + 1)) for a, b in zip(self._starts[:-1], self._starts[1:])]
        times = np.unique(np.concatenate(cuts)) if cuts else np.array([0.0, self.duration])
        v = self.velocities(times)
        a_max = np.asarray(self._limits[1], dtype=float)
        bounds = np.abs(v[:-1] + v[1:]) / 2.0 + a_max * (np.diff(times) / 2.0)[:, None]
        return times, bounds * (1.0 + 1e-9)

    def interval_end_accelerations(self) -> np.ndarray:
        """No jumps to check: the acceleration is continuous (an empty (0, joints) array)."""
        return np.empty((0, len(self.waypoints[0])))


def _reference(traj: TimedPath, t: float, scale: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """State of ``traj`` slowed down ``scale`` times, at time ``t`` of the slow version."""
    u = t / scale
    at = np.array([u])
    return traj.positions(at)[0], traj.velocities(at)[0] / scale, traj.accelerations(at)[0] / scale**2


def smooth_with_ruckig(
    traj: TimedPath,
    velocity_limits: np.ndarray,
    acceleration_limits: np.ndarray,
    jerk_limits: np.ndarray,
    *,
    target_interval: float = TARGET_INTERVAL,
    max_attempts: int = MAX_ATTEMPTS,
) -> JerkLimitedTrajectory:
    """Jerk-limited version of a TOPP-RA trajectory (see the module docstring).

    Every target is to be reached in its own interval (``target_interval`` s); where Ruckig
    needs longer for one, the whole reference is slowed down by :data:`SLOWDOWN` and the chain
    built again, at most ``max_attempts`` times, as MoveIt's smoother extends the duration.

    Args:
        traj: the timed trajectory to follow, at rest at both ends.
        velocity_limits, acceleration_limits, jerk_limits: per-joint limits (rad/s, rad/s^2,
            rad/s^3).
        target_interval: seconds between Ruckig targets.
        max_attempts: how many slow-downs are tried.

    Raises:
        ValueError: a limit is not positive and finite, or ``target_interval`` is not positive.
        TimingError: no chain within the limits after ``max_attempts`` slow-downs.
    """
    v_max, a_max, j_max = (np.asarray(x, dtype=float) for x in (velocity_limits, acceleration_limits, jerk_limits))
    for name, lim in (("velocity", v_max), ("acceleration", a_max), ("jerk", j_max)):
        if not np.all(np.isfinite(lim) & (lim > 0)):
            raise ValueError(f"{name} limits must be positive and finite, got {lim.tolist()}.")
    if not (np.isfinite(target_interval) and target_interval > 0):
        raise ValueError(f"target_interval must be a positive number of seconds, got {target_interval!r}.")
    limits = (v_max.tolist(), a_max.tolist(), j_max.tolist())
    otg, inp = _planner(*limits)
    scale = 1.0
    for _ in range(max_attempts):
        chain = _chain(otg, inp, traj, scale, target_interval, v_max, a_max)
        if chain is not None:
            return JerkLimitedTrajectory(traj.waypoints, chain[0], traj.duration, scale, chain[1], limits)
        scale *= SLOWDOWN
    raise TimingError(f"Ruckig could not follow the trajectory within the jerk limits, even {scale / SLOWDOWN:.2f}x slower.")


def _planner(v_max: list, a_max: list, j_max: list) -> tuple[Ruckig, InputParameter]:
    """Ruckig's calculator and an input holding the limits (rad/s, rad/s^2, rad/s^3)."""
    otg = Ruckig(len(v_max))
    inp = InputParameter(len(v_max))
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = v_max, a_max, j_max
    return otg, inp


def _motion(otg: Ruckig, inp: InputParameter, current: tuple, target: tuple, dt: float) -> tuple[Result, RuckigTrajectory]:
    """One state-to-state motion from ``current`` to ``target`` ((q, v, a) lists) in at least
    ``dt`` s. Raises RuckigError where Ruckig does."""
    inp.current_position, inp.current_velocity, inp.current_acceleration = current
    inp.target_position, inp.target_velocity, inp.target_acceleration = target
    inp.minimum_duration = dt
    out = RuckigTrajectory(len(current[0]))
    return otg.calculate(inp, out), out


def _chain(
    otg: Ruckig, inp: InputParameter, traj: TimedPath, scale: float, interval: float, v_max: np.ndarray, a_max: np.ndarray
) -> tuple[list[RuckigTrajectory], list[tuple]] | None:
    """Ruckig motions through the slowed reference's states, each in its interval, and the
    inputs of each; None if one needs longer."""
    dofs = len(v_max)
    total = traj.duration * scale
    n = max(1, int(np.ceil(total / interval)))
    times = np.linspace(0.0, total, n + 1)
    q, v, a = traj.positions(np.zeros(1))[0], np.zeros(dofs), np.zeros(dofs)
    segments, inputs = [], []
    for k in range(1, n + 1):
        if k == n:
            tq, tv, ta = traj.positions(np.array([traj.duration]))[0], np.zeros(dofs), np.zeros(dofs)
        else:
            tq, tv, ta = _reference(traj, float(times[k]), scale)
            tv = np.clip(tv, -v_max * _INSIDE, v_max * _INSIDE)
            ta = np.clip(ta, -a_max * _INSIDE, a_max * _INSIDE)
        dt = float(times[k] - times[k - 1])
        motion = ((q.tolist(), v.tolist(), a.tolist()), (tq.tolist(), tv.tolist(), ta.tolist()), dt)
        try:
            result, out = _motion(otg, inp, *motion)
        except RuckigError:
            return None
        if result not in (Result.Working, Result.Finished) or out.duration > dt * (1.0 + 1e-6) + 1e-9:
            return None
        segments.append(out)
        inputs.append(motion)
        q, v, a = (np.asarray(x, dtype=float) for x in out.at_time(out.duration))
    return segments, inputs
