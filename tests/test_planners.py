"""Classical planners and the registry, on the real cell, OMPL and TOPP-RA."""

import dataclasses
import importlib.metadata
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers_cli import TESTS_DIR, compare_cli

from planning.cell.config import DEFAULT_MODEL_DIR
from planning.cell.model import Cell
from planning.compare import ComparisonSettings, run_comparison, run_trial, select_tasks
from planning.pipeline.metrics import check_trajectory
from planning.planners import available_planners, load_planner, register_planner, registry
from planning.tasks import load_test_set

CLASSICAL = ["rrtconnect", "rrt", "rrtstar", "prm", "aorrtc", "spline"]


def test_registry_lists_and_rejects(cell):
    names = available_planners()
    assert set(CLASSICAL + ["hm-ddpg", "ddpg"]) <= set(names)
    with pytest.raises(KeyError, match="valid planners: rrtconnect"):
        load_planner("rrt-nope", cell)
    with pytest.raises(ValueError, match="module:ClassName"):
        register_planner("bad", "no_colon_here")


def test_planning_never_names_rl_and_the_learned_planners_come_from_the_entry_point():
    """The layers point one way: no import or import string of ``rl`` anywhere in ``planning/``;
    the learned planners join the registry through the package's entry point, and listing the
    registry imports neither ``rl``'s planners nor torch."""
    root = Path(__file__).resolve().parents[1] / "planning"
    offenders = [
        f"{p.relative_to(root.parent)}:{i}"
        for p in sorted(root.rglob("*.py"))
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if re.search(r"\brl\.|\bfrom rl\b|\bimport rl\b", line)
    ]
    assert offenders == []
    assert "rl" in {e.name for e in importlib.metadata.entry_points(group="planning.planners")}
    code = (
        "import sys; from planning.planners import available_planners; names = available_planners(); "
        "print(','.join(names)); print('torch' in sys.modules, 'rl.planner' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert {"hm-ddpg", "ddpg", "hm-ddpg+rrtconnect", "kto@hm-ddpg"} <= set(out[0].split(","))
    assert out[1] == "False False"


def test_planner_options_are_typed_and_checked(cell):
    from planning.planners.ompl import OmplOptions, OmplPlanner

    p = OmplPlanner(cell, algorithm="rrtconnect", max_checks=500)  # built directly, no registry
    assert isinstance(p.options, OmplOptions) and p.options.margin == cell.config.planning_margin
    assert p.plan(select_tasks(3, 1, 0)[0], seed=0, time_limit=5.0, simplify=False).found
    with pytest.raises(ValueError, match="unknown OMPL algorithm 'rrt-nope'"):
        OmplPlanner(cell, algorithm="rrt-nope")
    with pytest.raises(ValueError, match="its options: algorithm, extend_range"):
        OmplPlanner(cell, algorithm="rrt", range=0.1)  # the old name, which shadowed the builtin
    with pytest.raises(ValueError, match="max_checks must be a whole number >= 1"):
        OmplPlanner(cell, algorithm="rrt", max_checks=0)
    with pytest.raises(ValueError, match="margin must be a non-negative"):
        load_planner("kto", cell).__class__(cell, margin=-1.0)


def test_an_anytime_planner_refines_for_its_refine_checks_after_the_first_solution(cell):
    from planning.planners.ompl import OmplPlanner

    task = select_tasks(1, 1, 0)[0]  # around the beam: no straight edge
    whole = OmplPlanner(cell, algorithm="aorrtc", max_checks=6000).plan(task, seed=3, time_limit=60.0, simplify=False)
    refined = OmplPlanner(cell, algorithm="aorrtc", max_checks=6000, refine_checks=500).plan(task, seed=3, time_limit=60.0, simplify=False)
    assert whole.found and refined.found and whole.stopped_by == refined.stopped_by == "budget"
    first = next(t for t, c in refined.progress if np.isfinite(c))  # the first solution's time
    assert refined.collision_checks < 6000 <= whole.collision_checks  # stopped by the refinement
    assert refined.planning_time < whole.planning_time and first <= refined.planning_time
    assert load_planner("aorrtc", cell).options.refine_checks == 10000  # the registry's budget
    with pytest.raises(ValueError, match="refine_checks is for the anytime planners"):
        OmplPlanner(cell, algorithm="rrtconnect", refine_checks=10)


def _budget_bound(comparison) -> None:
    """Every search ended on its solution or its check budget, never on the clock: what it
    found does not depend on how loaded the machine was."""
    assert not [r for r in comparison.records if r.stopped_by == "time"]


@pytest.mark.slow  # seconds of planning
def test_every_successful_trajectory_is_free_and_within_limits(cell):
    register_planner(
        "rrtstar", "planning.planners.ompl:OmplPlanner", algorithm="rrtstar", max_checks=8000, replace=True
    )  # a smaller budget
    comparison = run_comparison(cell, CLASSICAL, segment=2, trials=4, seed=5, time_limit=60.0, simplify=True, progress=False)
    _budget_bound(comparison)
    successes = [r for r in comparison.records if r.success]
    assert len(successes) >= 12
    for r in successes:
        traj = comparison.trajectories[(r.planner, r.trial)]
        task = comparison.tasks[r.trial]
        # Independent re-check: 4x finer than the harness's collision step, 5 kHz limit sampling.
        check = check_trajectory(cell, traj, task, resolution=cell.edge_step / 4)
        assert check.ok, f"{r.planner} trial {r.trial}: {check.reason}"
        t = traj.sample_times(5000.0)
        assert np.all(np.abs(traj.velocities(t)) <= cell.velocity_limits * (1 + 1e-3))
        assert np.all(np.abs(traj.accelerations(t)) <= cell.acceleration_limits * (1 + 1e-3))


@pytest.mark.slow  # seconds of planning
def test_same_seed_identical_classical_results(cell):
    # PRM is left out: OMPL grows its roadmap in a second thread, so when it stops is timing.
    # The clock (60 s) is a safety net far beyond the check budgets, which end every search.
    register_planner("rrtstar", "planning.planners.ompl:OmplPlanner", algorithm="rrtstar", max_checks=8000, replace=True)
    names = ["rrtconnect", "rrt", "rrtstar", "aorrtc", "spline"]
    a = run_comparison(cell, names, segment=2, trials=3, seed=11, time_limit=60.0, simplify=True, progress=False)
    b = run_comparison(cell, names, segment=2, trials=3, seed=11, time_limit=60.0, simplify=True, progress=False)
    _budget_bound(a)
    assert [t.task_id for t in a.tasks] == [t.task_id for t in b.tasks]
    for ra, rb in zip(a.records, b.records):
        assert (ra.planner, ra.trial, ra.success) == (rb.planner, rb.trial, rb.success)
        assert ra.path == rb.path
    c = run_comparison(cell, ["rrt"], segment=2, trials=3, seed=12, time_limit=60.0, simplify=False, progress=False)
    assert [t.task_id for t in c.tasks] != [t.task_id for t in a.tasks]


@pytest.mark.slow  # seconds of planning
def test_rrtconnect_solves_segment_2_at_the_default_budget(cell):
    from planning.cli.compare_options import DEFAULT_TIME_LIMIT

    comparison = run_comparison(
        cell, ["rrtconnect"], segment=2, trials=60, seed=3, time_limit=DEFAULT_TIME_LIMIT, simplify=True, progress=False
    )
    rate = np.mean([r.success for r in comparison.records])
    assert rate >= 0.95, [r.failure for r in comparison.records if not r.success]


@pytest.fixture()
def cell_with_bad_teach_point(tmp_path):
    """A copy of the cell whose segment-2 teach point sits low behind the tall obstacle."""
    d = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, d, ignore=shutil.ignore_patterns("test_sets", "policies"))
    data = yaml.safe_load((d / "cell.yaml").read_text())
    data["teach_points"][2] = [[-0.50, 0.06, 0.22]]  # the held bobbin's base is below the obstacle's top
    (d / "cell.yaml").write_text(yaml.safe_dump(data))
    return Cell(d)


def test_spline_failures_are_reported_as_failures(cell_with_bad_teach_point):
    cell = cell_with_bad_teach_point
    planner = load_planner("spline", cell)
    tasks = [t for t in select_tasks(2, 30, seed=0) if t.spots[0][1] < -0.30][:3]
    assert tasks
    for k, task in enumerate(tasks):
        rec, _ = run_trial(cell, planner, task, k, ComparisonSettings(1, seed=0, time_limit=0.5, simplify=True))
        assert not rec.success
        assert rec.failure_kind in ("raw_path_invalid", "no_path"), rec.failure


def test_a_raising_planner_is_a_recorded_failure(cell):
    register_planner("flaky", "helpers_planners:FlakyPlanner")
    comparison = run_comparison(cell, ["flaky"], segment=1, trials=3, seed=0, time_limit=0.5, simplify=False, progress=False)
    assert len(comparison.records) == 3
    failed = [r for r in comparison.records if r.failure.startswith("planner raised RuntimeError")]
    assert len(failed) == 1 and "deliberate failure" in failed[0].failure
    # The straight A->B line through the beam is checked, not trusted.
    assert any("collides" in r.failure for r in comparison.records)


def test_goal_branches_plan_to_the_nearest_collision_free_ik_branch(cell):
    """With ``goal_branches`` RRT-Connect plans to every collision-free IK branch of the goal
    pose, nearest to the start first: given a task whose goal configuration is the farthest
    branch, it ends on a nearer one, at the same goal pose."""

    from planning.cell.ik import solve_ik

    task = select_tasks(2, 1, 3)[0]
    branches = solve_ik(cell, task.goal_pose, task.query(cell, margin=cell.config.planning_margin), rng=0).solutions
    assert len(branches) >= 2
    far = max(branches, key=lambda q: float(np.linalg.norm(q - task.start_q)))
    near = min(branches, key=lambda q: float(np.linalg.norm(q - task.start_q)))
    far_task = dataclasses.replace(task, goal_q=far)
    planner = load_planner("rrtconnect-ik", cell)
    res = planner.plan(far_task, seed=0, time_limit=60.0, simplify=False)
    assert res.found and res.extra["goal_states"] == len(branches)
    assert np.allclose(res.path[-1], near) and not np.allclose(res.path[-1], far)
    rec, _ = run_trial(cell, planner, far_task, 0, ComparisonSettings(1, seed=0, time_limit=60.0, simplify=True))
    assert rec.success, rec.failure  # the harness checks the goal pose, which every branch reaches


@pytest.mark.slow  # plans and certifies around the beam, at a quarter of the edge step
def test_a_goal_inside_the_margin_is_planned_at_half_its_clearance_near_it_and_certified(cell):
    """A goal 4-6 mm from the beam (inside the 10 mm margin, as a benchmark's grasp lies beside
    its object): RRT-Connect keeps half the goal's clearance within END_RELAX_RADIUS of it, checks
    the problem's edges at the raw check's step, and the trial is a certified success that keeps
    that half; a task whose ends keep the margin is checked at the edge step, with no such note."""
    from helpers_planners import configuration_at_clearance

    from planning.pipeline.metrics import RAW_CHECK_FACTOR

    task = load_test_set(1, cell=cell)[0]
    query = task.query(cell)
    goal, gap = configuration_at_clearance(cell, task.start_q, task.goal_q, query, 0.004, 0.006)
    near = dataclasses.replace(task, goal_q=goal, goal_pose=cell.tcp_pose(goal))
    assert cell.in_collision(goal, task.query(cell, margin=cell.config.planning_margin))  # inside the margin
    planner = load_planner("rrtconnect", cell)
    res = planner.plan(near, seed=0, time_limit=60.0, simplify=False)
    assert res.found and {k: res.extra[k] for k in ("ends_inside_margin", "check_step")} == {
        "ends_inside_margin": 1,
        "check_step": pytest.approx(cell.edge_step * RAW_CHECK_FACTOR),
    }
    assert "check_step" not in planner.plan(task, seed=0, time_limit=60.0, simplify=False).extra
    rec, _ = run_trial(cell, planner, near, 0, ComparisonSettings(1, seed=0, time_limit=60.0, simplify=True))
    assert rec.success and rec.certified, rec.failure
    assert rec.min_clearance >= 0.5 * gap - 1e-3  # the shortcut keeps no margin: 1 mm of slack


def test_prm_shares_the_cell_between_its_two_threads(cell):
    """OMPL's PRM checks states from two threads at once (its roadmap thread and the goal
    sampling of the solve thread), both on the one cell: each query holds the cell's lock, so
    every path it returns is free in the task's query, and the cell answers as before after."""
    from planning.planners.ompl import OmplPlanner

    planner = OmplPlanner(cell, algorithm="prm")
    probe = np.random.default_rng(5).uniform(cell.lower_limits, cell.upper_limits, size=(200, cell.num_joints))
    from planning.cell.query import EMPTY_QUERY

    before = cell.in_collision_batch(probe, EMPTY_QUERY)
    for task in select_tasks(2, 3, 4):  # the held bobbin, the planning margin
        res = planner.plan(task, seed=0, time_limit=5.0, simplify=False)
        assert res.found, res.message
        assert cell.path_collision_free(res.path, task.query(cell, margin=planner.options.margin))
    np.testing.assert_array_equal(cell.in_collision_batch(probe, EMPTY_QUERY), before)


# --------------------------------------------------------------------------- bad input and faults


def test_broken_plugins_and_policy_files_cost_only_their_own_rows(tmp_path, monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(TESTS_DIR))
    (tmp_path / "plugin_that_does_not_import.py").write_text("import a_module_that_is_not_there\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    policies = tmp_path / "policies"
    policies.mkdir()
    shutil.copyfile(DEFAULT_MODEL_DIR / "policies" / "hm-ddpg-segment2.pt", policies / "damaged-segment2.pt")
    meta = json.loads((DEFAULT_MODEL_DIR / "policies" / "hm-ddpg-segment2.json").read_text())
    del meta["shapes"]
    (policies / "damaged-segment2.json").write_text(json.dumps(meta))
    registry.register_planner("no-import", "plugin_that_does_not_import:Planner")
    registry.register_planner("no-class", "helpers_planners:NoSuchPlanner")
    registry.register_planner("bad-init", "helpers_planners:BrokenInitPlanner")
    registry.register_planner("bad-prepare", "helpers_planners:BrokenPreparePlanner")
    registry.register_planner("damaged-policy", "rl.planner:PolicyPlanner", policy="damaged", directory=str(policies))
    names = ["no-import", "rrtconnect", "no-class", "bad-init", "bad-prepare", "damaged-policy"]
    cmp = run_comparison(Cell(), names, segment=2, trials=2, seed=0, time_limit=0.5, simplify=True, progress=False)
    assert [r.planner for r in cmp.records] == ["rrtconnect", "rrtconnect"]
    assert set(cmp.unavailable) == {"no-import", "no-class", "bad-init", "bad-prepare", "damaged-policy"}
    assert "a_module_that_is_not_there" in cmp.unavailable["no-import"]
    assert "deliberate failure in __init__" in cmp.unavailable["bad-init"]
    assert "deliberate failure in prepare" in cmp.unavailable["bad-prepare"]
    assert "missing shapes" in cmp.unavailable["damaged-policy"]


def test_ompl_clamps_a_huge_limit_given_through_the_library(cell):
    from planning.planners.ompl import OmplPlanner

    task = load_test_set(2)[3]
    planner = OmplPlanner(cell, algorithm="rrtconnect")
    res = planner.plan(task, seed=1, time_limit=1e10, simplify=False)
    assert res.path is not None and res.stopped_by == "solution"  # not "no path after one check"


def test_registering_a_taken_name_is_refused(tmp_path, capsys):
    code, cap = compare_cli(
        [
            "--register",
            "rrtconnect=helpers_planners:FlakyPlanner",
            "--planners",
            "rrtconnect",
            "--trials",
            "1",
            "--out",
            str(tmp_path / "r"),
        ],
        capsys,
    )
    assert code == 2 and "planner name 'rrtconnect' is taken" in cap.err
    assert registry.planner_entry("rrtconnect").target == "planning.planners.ompl:OmplPlanner"
    registry.register_planner("mine", "helpers_planners:FlakyPlanner")
    with pytest.raises(ValueError, match="is taken"):
        registry.register_planner("mine", "helpers_planners:NanKnotPlanner")
    registry.register_planner("mine", "helpers_planners:NanKnotPlanner", replace=True)  # the library's explicit way
    assert registry.planner_entry("mine").target.endswith("NanKnotPlanner")
