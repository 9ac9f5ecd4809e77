"""Learned-plus-classical planners: the rollout, and a classical planner where it fails."""

import numpy as np
import pytest

from planning.compare import Comparison, ComparisonSettings, format_table, run_trial, summarize
from planning.planners.registry import load_planner
from planning.tasks import load_test_set


@pytest.mark.slow  # plans for seconds
def test_rrtconnect_takes_over_where_the_rollout_collides(cell):
    tasks = {t.task_id: t for t in load_test_set(1)}
    hybrid = load_planner("hm-ddpg+rrtconnect", cell)
    hybrid.prepare(1)
    policy = load_planner("hm-ddpg", cell)
    policy.prepare(1)
    # Tasks where the shipped policy's rollout collides, and one where it succeeds: found by
    # rolling it out, so the test holds for whatever policy is shipped.
    collided, succeeded = [], []
    for task in tasks.values():
        ep, _ = policy.rollout(task)
        (collided if ep.collision else succeeded if ep.success else []).append(task)
        if len(collided) >= 2 and succeeded:
            break
    assert len(collided) == 2 and succeeded, "the shipped segment-1 policy neither collides twice nor succeeds in its test set"
    records = []
    for task in collided:
        alone, _ = run_trial(cell, policy, task, 0, ComparisonSettings(1, seed=0, time_limit=5.0, simplify=True))
        assert alone.failure_kind == "rollout_collision"
        res = hybrid.plan(task, seed=0, time_limit=5.0, simplify=True)
        assert res.found and res.fallback is True
        kept = res.extra["rollout_steps_kept"]
        ep, _ = hybrid.policy.rollout(task)
        assert kept >= 1 and np.allclose(res.path[: kept + 1], np.array(ep.path)[: kept + 1])  # the rollout's safe prefix
        assert np.allclose(res.path[-1], task.goal_q)
        rec, _ = run_trial(cell, hybrid, task, 0, ComparisonSettings(1, seed=0, time_limit=5.0, simplify=True))
        assert rec.success and rec.fallback is True and "fallback" not in rec.extra, rec.failure
        records.append(rec)
    ok = hybrid.plan(succeeded[0], seed=0, time_limit=5.0, simplify=True)
    assert ok.found and ok.fallback is False and ok.extra == {}
    records.append(run_trial(cell, hybrid, succeeded[0], 2, ComparisonSettings(1, seed=0, time_limit=5.0, simplify=True))[0])
    cmp = Comparison(1, 0, 5.0, True, records, {}, {}, [], {})
    rows = summarize(cmp)
    assert rows[0].fallbacks == 2 and rows[0].successes == 3
    assert "hm-ddpg+rrtconnect: its fallback ran in 2 of 3 trials" in format_table(rows)
