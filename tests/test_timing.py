"""TOPP-RA time parameterisation: limits hold on the sampled trajectory, not only on the grid."""

import numpy as np
import pytest

from planning.timing import TimingError, densify, time_parameterize

V = np.full(6, np.pi)
A = np.array([4.0, 4.0, 4.0, 8.0, 8.0, 8.0])


def _dense_ratios(traj, rate=5000.0):
    t = traj.sample_times(rate)
    return np.abs(traj.velocities(t)).max(axis=0) / V, np.abs(traj.accelerations(t)).max(axis=0) / A


@pytest.mark.parametrize("n", [2, 4, 12, 40])
def test_rest_to_rest_within_limits(n):
    rng = np.random.default_rng(n)
    wp = np.cumsum(rng.normal(0.0, 0.4, (n, 6)), axis=0)
    traj = time_parameterize(wp, V, A)
    q = traj.positions(np.array([0.0, traj.duration]))
    np.testing.assert_allclose(q[0], wp[0], atol=1e-9)
    np.testing.assert_allclose(q[1], wp[-1], atol=1e-9)
    qd = traj.velocities(np.array([0.0, traj.duration]))
    np.testing.assert_allclose(qd, 0.0, atol=1e-6)
    rv, ra = _dense_ratios(traj)
    assert rv.max() <= 1.0 + 1e-3 and ra.max() <= 1.0 + 1e-3
    assert rv.max() > 0.3 or ra.max() > 0.5  # it actually uses the limits (time-optimal)


def test_longer_path_takes_longer():
    wp = np.zeros((2, 6))
    wp[1, 0] = 0.5
    short = time_parameterize(wp, V, A)
    wp[1, 0] = 2.0
    long = time_parameterize(wp, V, A)
    # A straight move of joint 1 is bang-bang: t = 2 sqrt(d / a) below the velocity limit, with
    # a the acceleration TOPP-RA was given.
    assert short.duration == pytest.approx(2 * np.sqrt(0.5 / (short.accel_scale * 4.0)), rel=0.02)
    # 2 rad: accelerate to pi rad/s, cruise, decelerate.
    a = long.accel_scale * 4.0
    t_ramp = np.pi / a
    assert long.duration == pytest.approx(2 * t_ramp + (2.0 - a * t_ramp**2) / np.pi, rel=0.02)


def test_degenerate_and_malformed_paths():
    with pytest.raises(TimingError, match="fewer than two distinct"):
        time_parameterize(np.zeros((3, 6)), V, A)
    with pytest.raises(ValueError, match=r"\(n, 6\)"):
        time_parameterize(np.zeros((3, 5)), V, A)


def test_densify_keeps_the_path_and_bounds_the_step():
    wp = np.array([[0.0] * 6, [1.0] + [0.0] * 5, [1.0, 0.7] + [0.0] * 4])
    d = densify(wp, 0.1)
    assert np.linalg.norm(np.diff(d, axis=0), axis=1).max() <= 0.1 + 1e-12
    for p in wp:
        assert np.min(np.linalg.norm(d - p, axis=1)) < 1e-12


# --------------------------------------------------------------------------- bad input and faults


def test_timing_rejects_nan_waypoints_instead_of_dropping_them(cell):
    h = cell.home
    with pytest.raises(ValueError, match="waypoint 2 is not finite"):
        time_parameterize(np.array([h, h + 0.2, np.full(6, np.nan), h + 0.5]), cell.velocity_limits, cell.acceleration_limits)
