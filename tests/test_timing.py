"""TOPP-RA time parameterisation: limits hold on the sampled trajectory, not only on the grid."""

import numpy as np
import pytest

from planning.pipeline.timing import RAMP_INTERVALS, TimingError, densify, limit_ratios, straight_line_trajectory, time_parameterize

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


@pytest.mark.parametrize("length", [0.05, 0.6, 2.5, 6.0])
def test_a_straight_path_is_timed_in_closed_form_as_toppra_times_it(length, monkeypatch):
    """Waypoints on one segment (densified or not) get the closed-form trapezoid or triangle:
    the duration TOPP-RA's grid gives for the same path (forced through TOPP-RA here), the
    limits held at every sample, the ends at rest on the waypoints, the speed bounds sound."""
    import planning.pipeline.timing as timing

    rng = np.random.default_rng(int(length * 100))
    a = rng.normal(size=6)
    b = a + length * rng.normal(size=6) / np.sqrt(6)
    for wp in (np.array([a, b]), densify(np.array([a, b]), 0.1)):
        traj = time_parameterize(wp, V, A)
        assert len(traj.s_grid) in (2 * RAMP_INTERVALS + 1, 2 * RAMP_INTERVALS + 2)  # no TOPP-RA grid
        with monkeypatch.context() as m:
            m.setattr(timing, "_straight", lambda _: False)
            grid = time_parameterize(wp, V, A)
        assert len(grid.s_grid) > 100 and traj.accel_scale == grid.accel_scale
        assert traj.duration == pytest.approx(grid.duration, rel=1e-4)
        ends = traj.positions(np.array([0.0, traj.duration]))
        np.testing.assert_allclose(ends, [a, b], atol=1e-12)
        np.testing.assert_allclose(traj.velocities(np.array([0.0, traj.duration])), 0.0, atol=1e-12)
        rv, ra = _dense_ratios(traj, rate=20000.0)
        assert rv.max() <= 1.0 + 1e-9 and ra.max() <= traj.accel_scale + 1e-9
        assert max(rv.max(), ra.max() / traj.accel_scale) == pytest.approx(1.0)  # on a limit: time-optimal
        exact = limit_ratios(traj, V, A)  # at the grid points too: the peaks themselves
        assert rv.max() <= exact[0] <= 1.0 + 1e-9 and ra.max() <= exact[1] + 1e-12
        times, bounds = traj.speed_bounds()
        t = np.linspace(0.0, traj.duration, 20001)
        piece = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(bounds) - 1)
        assert np.all(np.abs(traj.velocities(t)) <= bounds[piece] + 1e-12)


def test_a_path_that_turns_is_not_timed_as_straight():
    wp = np.array([[0.0] * 6, [1.0] + [0.0] * 5, [2.0, 1e-6] + [0.0] * 4])  # a 1e-6 rad kink
    assert len(time_parameterize(wp, V, A).s_grid) == 101
    back = np.array([[0.0] * 6, [1.0] + [0.0] * 5, [0.5] + [0.0] * 5])  # on the line, but turning back
    assert len(time_parameterize(back, V, A).s_grid) == 101
    with pytest.raises(ValueError, match="no straight segment"):
        straight_line_trajectory(np.zeros(6), np.zeros(6), V, A)
