"""Jerk-limited timing with Ruckig (``--timing ruckig``), on real planner paths."""

import numpy as np
import pytest

from planning.compare import run_comparison
from planning.pipeline.jerk_timing import smooth_with_ruckig
from planning.pipeline.metrics import jerk_ratio
from planning.pipeline.timing import limit_ratios, time_parameterize


def test_smoothing_keeps_the_limits_the_path_and_the_ends(cell):
    cmp = run_comparison(cell, ["rrtconnect"], segment=2, trials=3, seed=4, time_limit=5.0, simplify=True, progress=False)
    for traj in cmp.trajectories.values():
        smooth = smooth_with_ruckig(traj, cell.velocity_limits, cell.acceleration_limits, cell.jerk_limits)
        rv, ra = limit_ratios(smooth, cell.velocity_limits, cell.acceleration_limits)
        assert rv <= 1.0 + 1e-6 and ra <= 1.0 + 1e-6
        assert jerk_ratio(smooth, cell.jerk_limits) <= 1.0 + 1e-6 < jerk_ratio(traj, cell.jerk_limits)  # TOPP-RA's jumps
        assert smooth.duration >= traj.duration and smooth.slowdown >= 1.0
        ends = smooth.positions([0.0, smooth.duration])
        assert np.allclose(ends, traj.positions([0.0, traj.duration]), atol=1e-9)
        assert np.allclose(smooth.velocities([0.0, smooth.duration]), 0.0, atol=1e-9)
        # it follows the path: every sample lies within 10 mrad of TOPP-RA's path
        ref = traj.positions(np.linspace(0.0, traj.duration, 2000))
        for q in smooth.positions(np.linspace(0.0, smooth.duration, 200)):
            assert np.min(np.linalg.norm(ref - q, axis=1)) < 0.01


@pytest.mark.slow  # seconds of planning or rollouts: make test runs it
def test_ruckig_timing_in_the_harness(cell):
    cmp = run_comparison(
        cell, ["rrtconnect", "hm-ddpg"], segment=1, trials=2, seed=4, time_limit=5.0, simplify=True, progress=False, timing="ruckig"
    )
    assert cmp.timing == "ruckig"
    for r in cmp.records:
        assert r.success and r.timing == "ruckig", r.failure
        assert r.duration >= r.toppra_duration > 0 and r.peak_jerk_ratio <= 1.0 + 1e-6
    plain = run_comparison(cell, ["rrtconnect"], segment=1, trials=2, seed=4, time_limit=5.0, simplify=True, progress=False)
    assert all(r.timing == "toppra" and r.duration == r.toppra_duration and r.peak_jerk_ratio > 1 for r in plain.records)
    with pytest.raises(ValueError, match="unknown timing"):
        run_comparison(cell, ["rrtconnect"], segment=1, trials=1, seed=4, time_limit=5.0, simplify=True, progress=False, timing="spline")


def test_bad_limits_are_refused(cell):
    traj = time_parameterize(np.array([cell.home, cell.home + 0.2]), cell.velocity_limits, cell.acceleration_limits)
    with pytest.raises(ValueError, match="jerk limits must be positive"):
        smooth_with_ruckig(traj, cell.velocity_limits, cell.acceleration_limits, np.zeros(6))
    with pytest.raises(ValueError, match="target_interval"):
        smooth_with_ruckig(traj, cell.velocity_limits, cell.acceleration_limits, cell.jerk_limits, target_interval=0.0)


@pytest.mark.slow  # worker processes
def test_ruckig_timing_with_two_workers_gives_the_serial_records(cell):
    """A jerk-limited trajectory travels back from a worker process (Ruckig's own objects do not
    pickle: the trajectory is rebuilt from the inputs that made it) and is the same motion."""
    import pickle

    serial = run_comparison(
        cell, ["rrtconnect", "spline"], segment=2, trials=2, seed=0, time_limit=5.0, simplify=True, progress=False, timing="ruckig"
    )
    parallel = run_comparison(
        cell,
        ["rrtconnect", "spline"],
        segment=2,
        trials=2,
        seed=0,
        time_limit=5.0,
        simplify=True,
        progress=False,
        timing="ruckig",
        workers=2,
    )
    assert [(r.planner, r.success, r.duration, r.path) for r in serial.records] == [
        (r.planner, r.success, r.duration, r.path) for r in parallel.records
    ]
    traj = serial.trajectories[("rrtconnect", 0)]
    again = pickle.loads(pickle.dumps(traj))
    t = traj.sample_times(200.0)
    assert np.array_equal(again.positions(t), traj.positions(t)) and again.duration == traj.duration
