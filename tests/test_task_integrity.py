"""Wrong evidence through the harness: a planner cannot change the tasks every planner shares,
and no planner's row holds a path it did not find."""

import numpy as np
import pytest

from planning.cell.config import SHIPPED_CELLS
from planning.cell.model import Cell
from planning.compare import ComparisonSettings, compare_planners
from planning.planners import registry
from planning.planners.ompl import OmplPlanner
from planning.tasks import load_test_set


@pytest.fixture(scope="module", params=list(SHIPPED_CELLS))
def any_cell(request):
    return Cell(SHIPPED_CELLS[request.param])


def test_a_task_is_read_only(any_cell):
    task = load_test_set(2, cell=any_cell)[0]
    for name in ("start_q", "goal_q", "spots"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(task, name)[0] += 0.1
    copy = task.copy()
    copy.goal_pose.set_translation([9.0, 9.0, 9.0])
    assert not np.allclose(task.goal_pose.translation(), [9.0, 9.0, 9.0])


@pytest.mark.parametrize("bug", ["GoalAliasingPlanner", "GoalRewritingPlanner"])
@pytest.mark.slow  # runs comparisons for seconds
def test_a_planner_that_changes_its_task_changes_no_other_planners_trials(any_cell, bug):
    registry.register_planner("buggy", f"helpers_planners:{bug}")  # undone by conftest
    settings = ComparisonSettings(trials=3, seed=7)
    alone = compare_planners(any_cell, ["rrtconnect", "spline"], 2, settings, progress=False)
    mixed = compare_planners(any_cell, ["buggy", "rrtconnect", "spline"], 2, settings, progress=False)
    for name in ("rrtconnect", "spline"):
        a = [(r.success, r.path) for r in alone.records if r.planner == name]
        b = [(r.success, r.path) for r in mixed.records if r.planner == name]
        assert a == b, name
    buggy = [r for r in mixed.records if r.planner == "buggy"]
    assert len(buggy) == 3 and not any(r.success for r in buggy)  # its wrong motion never counts
    kinds = {r.failure_kind for r in buggy}
    if bug == "GoalAliasingPlanner":
        assert kinds == {"planner_error"} and all("read-only" in r.failure for r in buggy)
    else:  # a short free motion to the wrong place: it misses the task's goal
        assert kinds == {"goal_miss"} and all("from the goal pose" in r.failure for r in buggy), [r.failure for r in buggy]
    fresh = {t.task_id: t for t in load_test_set(2, cell=any_cell)}
    for t in mixed.tasks:
        assert np.array_equal(t.goal_q, fresh[t.task_id].goal_q) and np.array_equal(t.start_q, fresh[t.task_id].start_q)
        assert np.allclose(t.goal_pose.GetAsMatrix4(), fresh[t.task_id].goal_pose.GetAsMatrix4())


@pytest.mark.parametrize("algorithm", ["rrt", "rrtconnect", "rrtstar", "aorrtc"])
def test_a_planner_out_of_time_or_budget_gets_no_straight_edge(cell, algorithm):
    """Segment 3's straight move C -> A is free: a planner stopped before it found a path must
    still fail (it used to be handed the straight edge as its own success)."""
    task = load_test_set(3, cell=cell)[0]
    assert cell.edge_collision_free(task.start_q, task.goal_q, task.query(cell))
    planner = OmplPlanner(cell, algorithm=algorithm, max_checks=1)
    res = planner.plan(task, seed=0, time_limit=5.0, simplify=False)
    assert res.stopped_by == "budget" and not res.found and res.failure_kind == "budget_exhausted"
    res = OmplPlanner(cell, algorithm=algorithm).plan(task, seed=0, time_limit=1e-6, simplify=False)
    assert res.stopped_by == "time" and not res.found and res.failure_kind == "time_limit"


def test_aorrtcs_zero_length_case_is_marked_as_the_straight_edge(cell):
    task = load_test_set(3, cell=cell)[0]
    res = OmplPlanner(cell, algorithm="aorrtc", max_checks=10_000).plan(task, seed=0, time_limit=5.0, simplify=False)
    assert res.found and len(res.path) == 2 and res.extra.get("straight_edge") is True


def test_prm_stops_on_its_check_budget(cell):
    """PRM's budget is ended by its validity checker (no Python condition in its second thread):
    the search stops at exactly the budget's checks, by the budget, long before its clock."""
    task = load_test_set(1, cell=cell)[0]  # around the beam: not solved in 300 checks
    res = OmplPlanner(cell, algorithm="prm", max_checks=300).plan(task, seed=0, time_limit=60.0, simplify=False)
    assert not res.found and res.failure_kind == "budget_exhausted" and res.stopped_by == "budget", res.message
    assert res.collision_checks == 300
    assert res.planning_time < 30.0  # ended by the checker, not by the 60 s clock (300 checks take well under 1 s)
