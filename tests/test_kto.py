"""Drake's KinematicTrajectoryOptimization as a planner (``kto``, ``kto@hm-ddpg``), on the real cell."""

import subprocess
import sys

import numpy as np
import pytest

from planning.compare import ComparisonSettings, run_comparison, run_trial
from planning.planners.kto import KtoPlanner
from planning.planners.registry import load_planner
from planning.tasks import load_test_set


@pytest.mark.slow  # seconds of planning or rollouts: make test runs it
def test_kto_solves_and_its_path_keeps_the_margin(cell):
    planner = load_planner("kto", cell)
    for task in (load_test_set(1)[0], load_test_set(3)[0]):
        res = planner.plan(task, seed=0, time_limit=10.0, simplify=True)
        assert res.found, res.message
        assert np.allclose(res.path[0], task.start_q) and np.allclose(res.path[-1], task.goal_q)
        assert res.extra["initial_guess"] == "taught route" and res.extra["kto_duration"] > 0
        assert cell.path_collision_free(res.path, task.query(cell, margin=planner.options.margin))
        again = planner.plan(task, seed=0, time_limit=10.0, simplify=True)
        assert np.array_equal(again.path, res.path)  # no random choice
        rec, _ = run_trial(cell, planner, task, 0, ComparisonSettings(1, seed=0, time_limit=10.0, simplify=True))
        assert rec.success and rec.extra["solver"] == "SNOPT", rec.failure


def test_kto_from_the_rollout(cell):
    planner = load_planner("kto@hm-ddpg", cell)
    planner.prepare(1)
    task = load_test_set(1)[0]
    rec, _ = run_trial(cell, planner, task, 0, ComparisonSettings(1, seed=0, time_limit=10.0, simplify=True))
    assert rec.success and rec.extra["initial_guess"].startswith("rollout"), rec.failure


@pytest.mark.slow  # seconds of planning or rollouts: make test runs it
def test_kto_reports_no_path_when_out_of_time(cell):
    """Only its own safety net stops kto on the wall clock: the harness's time limit does not
    decide its outcome (fault round 2, item 13)."""
    res = KtoPlanner(cell, safety_net=1e-6).plan(load_test_set(2)[0], seed=0, time_limit=1e-6, simplify=True)
    assert not res.found and res.failure_kind == "time_limit" and res.stopped_by == "time"
    res = KtoPlanner(cell).plan(load_test_set(2)[0], seed=0, time_limit=1e-6, simplify=True)
    assert res.found and res.stopped_by == "solution"


# --------------------------------------------------------------------------- bad input and faults


@pytest.mark.slow  # about a minute of optimisation, twice
def test_kto_outcomes_do_not_move_with_machine_load(cell):
    def run():
        c = run_comparison(cell, ["kto"], segment=2, trials=10, seed=7, time_limit=5.0, simplify=True, progress=False)
        return c.records

    alone = run()
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(3)]
    try:
        loaded = run()
    finally:
        for p in busy:
            p.kill()
            p.wait()
    assert [r.task_id for r in alone] == [r.task_id for r in loaded]
    for a, b in zip(alone, loaded):
        assert (a.success, a.failure_kind, a.stopped_by) == (b.success, b.failure_kind, b.stopped_by), a.task_id
        assert a.stopped_by in ("solution", "budget")  # the wall clock decided nothing
        if a.success:
            np.testing.assert_allclose(np.asarray(a.path), np.asarray(b.path), atol=1e-9)
    # The loaded run was slower: the time limit (5 s) would have decided some of these before.
    assert sum(r.planning_time for r in loaded) > sum(r.planning_time for r in alone)
