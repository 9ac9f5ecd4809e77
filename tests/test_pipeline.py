"""The pipeline every planner's output goes through: failure kinds, raw-path check, one
shortcutter for everyone, timing refinement, and the planners' own fixes (AORRTC, spline)."""

import json
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers_cli import TESTS_DIR, strict_json

from planning.cell.config import DEFAULT_MODEL_DIR
from planning.cell.model import Cell
from planning.compare import ComparisonSettings, load_records, run_comparison, run_trial, write_results
from planning.failures import FailureKind
from planning.pipeline.shortcut import shortcut_margin, shortcut_path
from planning.planners import registry
from planning.planners.ompl import OmplPlanner
from planning.planners.spline import SplinePlanner
from planning.tasks import load_test_set
from rl.planner import PolicyPlanner

TESTS = Path(__file__).resolve().parent


def _named(planner, name):
    planner.name = name
    return planner


def _helper(cell, cls_name):
    import helpers_planners

    return _named(getattr(helpers_planners, cls_name)(cell), cls_name)


@pytest.fixture()
def constant_policy(tmp_path):
    """A real policy file whose actor always drives joint 1 (shoulder lift) up: it collides."""
    src = DEFAULT_MODEL_DIR / "policies" / "hm-ddpg-segment1"
    meta = json.loads(Path(f"{src}.json").read_text())
    tensors = torch.load(f"{src}.pt", weights_only=True)
    last = meta["layers"] - 1
    tensors[f"layer{last}.weight"] = torch.zeros_like(tensors[f"layer{last}.weight"])
    tensors[f"layer{last}.bias"] = torch.tensor([0.0, 5.0, 0.0, 0.0, 0.0, 0.0])
    torch.save(tensors, tmp_path / "lift-segment1.pt")
    (tmp_path / "lift-segment1.json").write_text(json.dumps(meta))
    return tmp_path


def test_each_failure_kind_happens(cell, tmp_path, constant_policy, monkeypatch):
    monkeypatch.syspath_prepend(str(TESTS))
    seg1, seg3 = load_test_set(1)[0], load_test_set(3)[0]
    models = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, models, ignore=shutil.ignore_patterns("policies"))
    yaml_path = models / "cell.yaml"
    yaml_path.write_text(yaml_path.read_text().replace("[-0.30, 0.10, 0.65]]", "[-0.10, 0.30, 0.70]]"))  # out of reach
    far_cell = Cell(models)
    stall = _named(PolicyPlanner(cell, policy="hm-ddpg", max_steps=3), "stall")
    crash = _named(PolicyPlanner(cell, policy="lift", directory=str(constant_policy), max_steps=400), "crash")
    cases = {
        FailureKind.NO_PATH: (far_cell, _named(SplinePlanner(far_cell), "spline"), seg3, 0.5),
        FailureKind.BUDGET_EXHAUSTED: (cell, _named(OmplPlanner(cell, algorithm="rrt", max_checks=1), "rrt"), seg1, 5.0),
        FailureKind.TIME_LIMIT: (cell, _named(OmplPlanner(cell, algorithm="rrtconnect"), "rrtconnect"), seg1, 1e-4),
        FailureKind.ROLLOUT_STALLED: (cell, stall, seg1, 0.5),
        FailureKind.ROLLOUT_COLLISION: (cell, crash, seg1, 0.5),
        FailureKind.PLANNER_ERROR: (cell, _helper(cell, "ExitingPlanner"), seg1, 0.5),
        FailureKind.INVALID_OUTPUT: (cell, _helper(cell, "NonePlanner"), seg1, 0.5),
        FailureKind.RAW_PATH_INVALID: (cell, _helper(cell, "StraightPlanner"), seg1, 0.5),  # through the beam
        FailureKind.TIMING_FAILED: (cell, _helper(cell, "StandStillPlanner"), seg1, 0.5),
        FailureKind.TIMING_COLLISION: (cell, _helper(cell, "CornerAtLimitPlanner"), seg1, 0.5),  # the fit leaves the limits
        FailureKind.UNCERTIFIED: (cell, _helper(cell, "GrazingPlanner"), seg1, 0.5),  # passes 5-40 um from the beam
        FailureKind.GOAL_MISS: (cell, _helper(cell, "ShortMovePlanner"), seg1, 0.5),
    }
    # worker_lost needs a worker process that dies: tests/test_faults_round3.py kills a Ray worker for it;
    # certificate_disagrees needs a wrong certificate: the test below plants one; invalid_start and
    # invalid_goal, a task blocked at its ends: tests/test_import_mbm.py blocks one.
    others = {FailureKind.WORKER_LOST, FailureKind.CERTIFICATE_DISAGREES, FailureKind.INVALID_START, FailureKind.INVALID_GOAL}
    assert set(cases) == set(FailureKind) - others
    for kind, (c, planner, task, limit) in cases.items():
        if hasattr(planner, "prepare") and isinstance(planner, PolicyPlanner):
            planner.prepare(int(task.segment))
        rec, _ = run_trial(c, planner, task, 0, ComparisonSettings(1, seed=0, time_limit=limit, simplify=False))
        assert not rec.success and rec.failure_kind == kind.value, (kind, rec.failure_kind, rec.failure)
        assert rec.failure_kind != "certificate_disagrees"  # a fit that leaves the limits is no collision


def test_a_proven_trajectory_that_a_sample_refutes_is_a_certificate_bug(cell, monkeypatch):
    """A certificate that proves what the dense check finds in collision is recorded as
    ``certificate_disagrees`` (a bug of the certificate, never a success and never blamed on the
    planner). Planted: the dense check reports a collision on a trajectory the real certificate
    proves."""
    import dataclasses

    import planning.compare.harness as harness

    real = harness.check_trajectory

    def refuting(*args, **kwargs):
        check = real(*args, **kwargs)
        return dataclasses.replace(check, ok=False, collides=True, reason="collides at t=0.1 s (planted)")

    monkeypatch.setattr(harness, "check_trajectory", refuting)
    task = load_test_set(1)[0]
    rec, traj = run_trial(cell, _named(OmplPlanner(cell, algorithm="rrtconnect"), "rrtconnect"), task, 0, ComparisonSettings(1))
    assert rec.certified and not rec.success and traj is not None
    assert rec.failure_kind == FailureKind.CERTIFICATE_DISAGREES.value, (rec.failure_kind, rec.failure)
    assert "certified collision-free" in rec.failure and "planted" in rec.failure


def test_failure_kinds_are_in_every_output(cell, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(TESTS))
    registry.register_planner("straight", "helpers_planners:StraightPlanner")  # undone by conftest
    cmp = run_comparison(cell, ["straight", "rrtconnect"], segment=1, trials=2, seed=0, time_limit=5.0, simplify=True, progress=False)
    paths = write_results(cmp, tmp_path)
    assert "failure_kind" in paths["csv"].read_text().splitlines()[0]
    kinds = {r["planner"]: r["failure_kind"] for r in json.loads(paths["json"].read_text())["records"]}
    assert kinds == {"straight": "raw_path_invalid", "rrtconnect": ""}
    con = sqlite3.connect(paths["sqlite"])
    try:
        assert {v for (v,) in con.execute("SELECT failure_kind FROM runs")} == {"raw_path_invalid", ""}
        assert {d for (d,) in con.execute("SELECT description FROM enums WHERE name = 'failure_kind'")} == {k.value for k in FailureKind}
    finally:
        con.close()


@pytest.mark.slow  # seconds of planning or rollouts: make test runs it
def test_one_shortcutter_for_everyone_learned_rollouts_included(cell):
    cmp = run_comparison(cell, ["hm-ddpg", "rrtconnect"], segment=2, trials=3, seed=2, time_limit=5.0, simplify=True, progress=False)
    raw = run_comparison(cell, ["hm-ddpg"], segment=2, trials=3, seed=2, time_limit=5.0, simplify=False, progress=False)
    for r in cmp.records:
        assert r.success, r.failure
        assert r.waypoints <= r.raw_waypoints
        task = cmp.tasks[r.trial]
        p = np.array(r.path)
        assert cell.path_collision_free(p, task.query(cell, margin=shortcut_margin(cell)), resolution=0.002)  # proven: it keeps the margin
    rollouts = [r for r in cmp.records if r.planner == "hm-ddpg"]
    assert all(r.waypoints < r.raw_waypoints / 5 for r in rollouts)  # a rollout of ~60 steps becomes a few edges
    slow = np.median([r.duration for r in raw.records])
    fast = np.median([r.duration for r in rollouts])
    assert fast < 0.5 * slow  # the same planner, its path shortcut: the table compares planners, not post-processing
    query = raw.tasks[0].query(cell)
    again = shortcut_path(cell, np.array(raw.records[0].path), query)
    assert np.array_equal(shortcut_path(cell, np.array(raw.records[0].path), query).path, again.path)  # deterministic


@pytest.mark.slow  # seconds of planning or rollouts: make test runs it
def test_aorrtc_and_the_spline_solve_segment_3(cell):
    cmp = run_comparison(cell, ["aorrtc", "spline"], segment=3, trials=6, seed=4, time_limit=5.0, simplify=True, progress=False)
    assert all(r.success for r in cmp.records), [(r.planner, r.failure) for r in cmp.records if not r.success]


@pytest.mark.slow  # seconds of planning
def test_planners_stop_on_their_budget(cell):
    cmp = run_comparison(cell, ["rrtstar", "rrtconnect"], segment=1, trials=2, seed=0, time_limit=5.0, simplify=False, progress=False)
    assert {r.stopped_by for r in cmp.records if r.planner == "rrtstar"} == {"budget"}
    assert {r.stopped_by for r in cmp.records if r.planner == "rrtconnect"} == {"solution"}


def test_wilson_interval():
    from planning.compare import wilson_interval

    lo, hi = wilson_interval(20, 20)
    assert hi == 1.0 and lo == pytest.approx(0.8389, abs=1e-3)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-3)
    lo, hi = wilson_interval(95, 100)
    assert lo == pytest.approx(0.8882, abs=1e-3) and hi == pytest.approx(0.9785, abs=1e-3)


@pytest.mark.slow  # seconds of planning
def test_segment_all_writes_one_report(tmp_path, capsys):
    from planning.cli.compare import main

    out = tmp_path / "all"
    assert main(["--segment", "all", "--planners", "rrtconnect,spline", "--trials", "2", "--no-progress", "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    for seg in (1, 2, 3):
        assert f"## Segment {seg}" in report and (out / f"segment-{seg}" / "trials.json").is_file()
        assert (out / f"segment-{seg}.png").is_file()
    assert "tasks every planner solved" in report and "[" in report  # common-task medians, Wilson intervals
    assert main(["--segment", "all", "--html", str(tmp_path / "r.html"), "--no-progress"]) == 2
    assert "replay one segment" in capsys.readouterr().err


def test_common_task_medians_and_paired_tests():
    from scipy.stats import wilcoxon

    from planning.compare import Comparison, TrialRecord, common_task_medians

    recs = []
    for k in range(8):
        recs.append(TrialRecord("rrtconnect", 2, k, f"t{k}", 0, True, planning_time=0.01 * (k + 1), duration=1.0 + 0.1 * k))
        recs.append(TrialRecord("slow", 2, k, f"t{k}", 0, k != 3, planning_time=0.05 * (k + 1) + 0.001 * k, duration=1.0 + 0.1 * k))
    rows = {r.planner: r for r in common_task_medians(Comparison(2, 0, 5.0, True, recs, {}, {}, [], {}))}
    assert rows["slow"].tasks == 7  # trial 3 is not solved by every planner
    common = [k for k in range(8) if k != 3]
    expected = wilcoxon([0.05 * (k + 1) + 0.001 * k for k in common], [0.01 * (k + 1) for k in common]).pvalue
    assert rows["slow"].plan_time_p == pytest.approx(expected)
    assert np.isnan(rows["slow"].duration_p) and np.isnan(rows["rrtconnect"].plan_time_p)  # equal durations; the reference
    assert rows["slow"].plan_time == pytest.approx(np.median([0.05 * (k + 1) + 0.001 * k for k in common]))


def test_a_planner_that_solved_nothing_leaves_the_others_paired():
    from planning.compare import Comparison, TrialRecord, common_task_medians, format_common_medians

    def comparison(*names_ok):
        recs = [
            TrialRecord(n, 2, k, f"t{k}", 0, ok and k != 1, planning_time=0.01 * (k + 1) * (i + 1), duration=1.0 + 0.1 * k * i)
            for i, (n, ok) in enumerate(names_ok)
            for k in range(6)
        ]
        return Comparison(2, 0, 5.0, True, recs, {}, {}, [], {})

    rows = common_task_medians(comparison(("rrtconnect", True), ("spline", True), ("broken", False)))
    by = {r.planner: r for r in rows}
    assert not by["broken"].paired and by["spline"].tasks == 5 and np.isfinite(by["spline"].plan_time_p)
    text = format_common_medians(rows)
    assert "medians over the 5 tasks every planner solved (broken solved none and is left out)" in text
    assert "Wilcoxon p against rrtconnect" in text and "  spline" in text and "  broken" not in text
    text = format_common_medians(common_task_medians(comparison(("spline", True), ("rrt", True))))
    assert "Wilcoxon" not in text and "no paired test: rrtconnect, the reference, is not in this run" in text
    text = format_common_medians(common_task_medians(comparison(("spline", True), ("rrtconnect", False))))
    assert "Wilcoxon" not in text and "rrtconnect, the reference, solved none" in text


@pytest.mark.slow  # seconds of planning
def test_two_workers_give_the_records_of_a_serial_run(cell):
    from dataclasses import asdict

    names = ["rrtconnect", "rrtconnect-fast", "rrt", "aorrtc", "spline", "hm-ddpg"]  # PRM is not seed-deterministic
    serial = run_comparison(cell, names, segment=1, trials=4, seed=3, time_limit=5.0, simplify=True, progress=False)
    parallel = run_comparison(cell, names, segment=1, trials=4, seed=3, time_limit=5.0, simplify=True, progress=False, workers=2)
    timing = {
        "planning_time",
        "simplify_time",
        "timing_time",
        "refinement_time",
        "ik_time",
        "total_time",
        "certificate_time",
        "dense_check_time",
        "progress",
    }

    def comparable(r):
        return {k: (None if isinstance(v, float) and np.isnan(v) else v) for k, v in asdict(r).items() if k not in timing}

    assert len(serial.records) == len(parallel.records) == 4 * len(names)
    assert [comparable(r) for r in serial.records] == [comparable(r) for r in parallel.records]
    assert set(serial.trajectories) == set(parallel.trajectories)


def test_margin_is_part_of_the_query(cell):
    task = load_test_set(3)[0]  # the claw 50 mm above the placed bobbin
    query = task.query(cell)
    d = cell.clearance(task.start_q, query).distance
    assert not cell.in_collision(task.start_q, query) and query.margin == 0.0
    near = query.with_margin(d + 0.005)
    assert near.margin == pytest.approx(d + 0.005) and near.fixed == query.fixed
    assert cell.in_collision(task.start_q, near)
    assert not cell.edge_collision_free(task.start_q, task.goal_q, near)
    assert not cell.in_collision(task.start_q, near.with_margin(0.0))
    assert task.query(cell, margin=d + 0.005) == near
    assert not cell.in_collision(task.start_q, query)
    with pytest.raises(ValueError, match="non-negative"):
        query.with_margin(-0.01)


@pytest.mark.slow  # plans for seconds
def test_ompl_paths_and_shortcuts_keep_the_planning_margin(cell):
    """AORRTC's shortest paths hugged the beam on segment 1 (its timed trajectories collided on
    a third of the tasks, e.g. these three): with the margin they are valid and their
    trajectories pass the dense re-check. Every edge of the timed path keeps a margin: a
    planner's edge the planning margin at the edge step, one the shortcutter made its quarter
    at its finer step."""
    tasks = {t.task_id: t for t in load_test_set(1)}
    planner = _named(OmplPlanner(cell, algorithm="aorrtc", max_checks=10000), "aorrtc")
    margin = cell.config.planning_margin
    assert margin > 0 and planner.options.margin == margin and "margin=0.01" in planner.describe()
    for task_id in ("test-s1-0275", "test-s1-0439", "test-s1-0252"):
        task = tasks[task_id]
        raw = planner.plan(task, seed=1, time_limit=5.0, simplify=True)
        assert cell.path_collision_free(raw.path, task.query(cell, margin=margin))
        rec, _ = run_trial(cell, planner, task, 0, ComparisonSettings(1, seed=1, time_limit=5.0, simplify=True))
        assert rec.success, rec.failure
        raw_edges = {(tuple(a), tuple(b)) for a, b in zip(raw.path[:-1], raw.path[1:])}
        short = np.array(rec.path)
        for a, b in zip(short[:-1], short[1:]):
            if (tuple(a), tuple(b)) in raw_edges:
                assert cell.edge_collision_free(a, b, task.query(cell, margin=margin))
            else:
                assert cell.edge_collision_free(a, b, task.query(cell, margin=shortcut_margin(cell)), resolution=0.002)


@pytest.mark.slow  # plans for seconds
def test_progress_table_for_anytime_planners_and_ompls_statistics_script(cell, tmp_path):
    import subprocess
    import sys

    registry.register_planner("rrtstar", "planning.planners.ompl:OmplPlanner", algorithm="rrtstar", max_checks=8000, replace=True)
    cmp = run_comparison(
        cell, ["rrtstar", "aorrtc", "rrtconnect"], segment=1, trials=2, seed=5, time_limit=5.0, simplify=True, progress=False
    )
    db = write_results(cmp, tmp_path)["sqlite"]
    con = sqlite3.connect(db)
    try:
        rows = con.execute(
            "SELECT plannerConfigs.name, runs.id, progress.time, progress.best_cost FROM progress "
            "JOIN runs ON runs.id = progress.runid JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid "
            "ORDER BY runs.id, progress.time"
        ).fetchall()
    finally:
        con.close()
    by_run: dict[int, list] = {}
    for name, run_id, t, cost in rows:
        by_run.setdefault(run_id, []).append((name, t, cost))
    names = [series[0][0] for series in by_run.values()]
    assert sorted(names) == ["geometric_aorrtc"] * 2 + ["geometric_rrtstar"] * 2  # none for RRT-Connect
    for series in by_run.values():
        costs = [c for _, _, c in series if c is not None]
        assert len(series) >= 3 and costs, series
        assert all(b <= a + 1e-9 for a, b in zip(costs, costs[1:]))  # the best cost never rises
    exe = Path(sys.executable).with_name("ompl_benchmark_statistics")
    done = subprocess.run([str(exe), "-d", str(db), "-v"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    con = sqlite3.connect(db)
    try:
        best = con.execute("SELECT * FROM bestPlannerConfigs").fetchall()
    finally:
        con.close()
    assert len(best) == 3
    task = load_test_set(3)[0]  # its straight edge is free: OMPL 2.0.1's AORRTC reports a zero-length path
    res = _named(OmplPlanner(cell, algorithm="aorrtc", max_checks=2000), "aorrtc").plan(task, seed=0, time_limit=5.0, simplify=True)
    assert res.found and res.progress[-1][1] == pytest.approx(float(np.linalg.norm(task.goal_q - task.start_q)))
    assert all(c != 0.0 for _, c in res.progress)


@pytest.mark.slow  # seconds of planning or rollouts: make test runs it
def test_totals_charge_the_goal_ik_to_the_planners_that_use_it(cell):
    cmp = run_comparison(
        cell, ["rrtconnect", "spline", "hm-ddpg"], segment=1, trials=2, seed=6, time_limit=5.0, simplify=True, progress=False
    )
    for r in cmp.records:
        assert r.success, r.failure
        assert r.certified and r.certificate_queries > 0
        assert r.total_time == pytest.approx(r.ik_time + r.planning_time + r.simplify_time + r.timing_time + r.certificate_time)
        assert (r.ik_time > 0) == (r.planner != "hm-ddpg")  # the rollout needs no IK
    home = run_comparison(cell, ["rrtconnect"], segment=3, trials=1, seed=6, time_limit=5.0, simplify=True, progress=False)
    assert home.records[0].ik_time == 0.0  # segment 3's goal is the home configuration


# --------------------------------------------------------------------------- bad input and faults


@pytest.mark.slow  # runs comparisons for seconds
def test_bad_paths_are_failed_trials_and_records_are_strict_json(tmp_path, monkeypatch, capsys):
    from planning.cli.compare import main

    monkeypatch.syspath_prepend(str(TESTS_DIR))
    bad = {
        "nan-knot": "NanKnotPlanner",
        "huge-jump": "HugeJumpPlanner",
        "wrong-shape": "WrongShapePlanner",
        "empty": "EmptyPathPlanner",
        "none": "NonePlanner",
        "negative-time": "NegativeTimePlanner",
        "exits": "ExitingPlanner",
    }
    argv = []
    for name, cls in bad.items():
        argv += ["--register", f"{name}=helpers_planners:{cls}"]
    out = tmp_path / "run"
    code = main(argv + ["--planners", ",".join(["rrtconnect", *bad]), "--trials", "2", "--seed", "4", "--out", str(out), "--no-progress"])
    assert code == 0
    data = strict_json(out / "trials.json")  # no NaN tokens
    meta, records = load_records(out / "trials.json")
    by = {}
    for r in records:
        by.setdefault(r.planner, []).append(r)
    assert all(r.success for r in by["rrtconnect"])
    expected = {
        "nan-knot": "path waypoint 5 is not finite",
        "huge-jump": "outside its limits",
        "wrong-shape": "shape (n, 6)",
        "empty": "0 waypoint(s)",
        "none": "returned NoneType",
        "negative-time": "planning_time must be a finite, non-negative",
        "exits": "planner raised SystemExit",
    }
    for name, words in expected.items():
        assert len(by[name]) == 2 and not any(r.success for r in by[name]), name
        assert all(words in r.failure for r in by[name]), (name, by[name][0].failure)
    assert np.isnan(by["none"][0].duration)  # null in the file, NaN again when loaded
    assert data["records"][-1]["duration"] is None


def test_unknown_failure_kinds_and_stop_reasons_are_refused_by_name(cell):
    from planning.planners.base import PlanResult

    with pytest.raises(ValueError, match="unknown failure kind 'gave_up'; known: invalid_start, invalid_goal, no_path"):
        PlanResult(path=None, planning_time=0.0, failure_kind="gave_up")
    with pytest.raises(ValueError, match="unknown stop reason 'tired'; known: solution, budget, time"):
        PlanResult(path=None, planning_time=0.0, stopped_by="tired")
    registry.register_planner("unknown-kind", "helpers_planners:UnknownKindPlanner")
    c = run_comparison(cell, ["unknown-kind"], segment=2, trials=1, seed=0, time_limit=5.0, simplify=True, progress=False)
    (rec,) = c.records
    assert rec.failure_kind == "invalid_output" and "unknown failure kind 'gave_up_early'" in rec.failure
