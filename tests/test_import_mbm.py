"""``cell-import mbm``: MotionBenchMaker's problems as a cell folder (#35), on three problems the
repository ships (tests/data/mbm), packed as the vamp-planner 0.6.4 archive lays them out; and
what the imported problems need of the pipeline: a task's own obstacles, published moves,
start and goal validity, a TOPP-RA retry that handles a velocity overshoot."""

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers_cli import TESTS_DIR
from helpers_mbm import pack_mbm_archive

from planning.cell.model import Cell
from planning.cell.query import FixedObject, ObjectPose, Shape
from planning.cli.cell_import import main as cell_import
from planning.compare import ComparisonSettings, load_records, run_trial
from planning.errors import CellModelError, PublishedTasksError
from planning.failures import FailureKind
from planning.imports.cell_folder import IMPORTED_PLANNING_MARGIN, IMPORTED_SELF_MARGIN
from planning.planners.registry import load_planner
from planning.tasks import TaskSampler, load_test_set

DATA = TESTS_DIR / "data" / "mbm"


@pytest.fixture(scope="module")
def imported(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("mbm")
    archive = pack_mbm_archive(tmp)
    out = tmp / "panda-cell"
    assert (
        cell_import(["mbm", "--robot", "panda", "--archive", str(archive), "--out", str(out), "--sets", "table_pick,bookshelf_small"]) == 0
    )
    return out


def test_the_import_holds_the_published_problems(imported):
    cell = Cell(imported)
    assert [m.name for m in cell.config.moves] == ["table_pick", "bookshelf_small"] and all(m.published for m in cell.config.moves)
    assert cell.num_joints == 7 and cell.config.planning_margin == IMPORTED_PLANNING_MARGIN == 0.002
    assert cell.config.planning_self_margin == IMPORTED_SELF_MARGIN == 0.001
    tasks = load_test_set(1, cell=cell)
    assert [t.task_id for t in tasks] == ["table_pick-0001", "table_pick-0002"]
    request = yaml.safe_load((DATA / "problems/table_pick_panda/request0001.yaml").read_text())
    np.testing.assert_array_equal(tasks[0].start_q, request["start_state"]["joint_state"]["position"][:7])
    np.testing.assert_array_equal(tasks[0].goal_q, [c["position"] for c in request["goal_constraints"][0]["joint_constraints"]])
    scene = yaml.safe_load((DATA / "problems/table_pick_panda/scene0001.yaml").read_text())
    objects = {o["id"]: o for o in scene["world"]["collision_objects"]}
    assert {o.name for o in tasks[0].obstacles} == set(objects)
    can = next(o for o in tasks[0].obstacles if o.name == "Can1")
    height, radius = objects["Can1"]["primitives"][0]["dimensions"]
    assert can.shape == Shape("cylinder", (radius, height))  # MoveIt's [height, radius] turned round
    np.testing.assert_allclose(can.X_WO.xyz, objects["Can1"]["primitive_poses"][0]["position"], atol=1e-12)
    yaw = 2 * np.arctan2(objects["Can1"]["primitive_poses"][0]["orientation"][2], objects["Can1"]["primitive_poses"][0]["orientation"][3])
    np.testing.assert_allclose(can.X_WO.rpy, [0.0, 0.0, yaw], atol=1e-12)
    query = tasks[0].query(cell)
    assert {o.name for o in query.fixed} == set(objects) and not cell.in_collision(tasks[0].start_q, query)


def test_the_srdf_disabled_pairs_are_drake_collision_filters(imported):
    cell = Cell(imported)
    srdf = (imported / "robot" / "panda.srdf").read_text()
    assert 'link1="panda_link0" link2="panda_link3"' in srdf  # a "Never" pair: not adjacent, filtered by the SRDF alone
    urdf = (imported / "robot" / "panda.urdf").read_text()
    assert urdf.count("<drake:collision_filter_group") == srdf.count("<disable_collisions")
    from planning.cell.query import EMPTY_QUERY

    with cell.checker_for(EMPTY_QUERY) as checker:  # the collision checker every query uses
        plant = checker.plant()
        a, b = plant.GetBodyByName("panda_link0"), plant.GetBodyByName("panda_link3")
        assert checker.IsCollisionFilteredBetween(a, b)
        c, d = plant.GetBodyByName("panda_link1"), plant.GetBodyByName("panda_link7")  # MoveIt checks this pair
        assert not checker.IsCollisionFilteredBetween(c, d)


@pytest.mark.slow  # plan-compare on the imported cell, end to end
def test_published_moves_are_planned_and_drawn_only_from_a_scenario(imported, tmp_path):
    bare = tmp_path / "no-scenarios"
    shutil.copytree(imported, bare, ignore=shutil.ignore_patterns("scenarios", ".cache"))
    with pytest.raises(PublishedTasksError, match="no new ones can be drawn without a scenario"):
        TaskSampler(Cell(bare), 0).sample(1)
    assert TaskSampler(Cell(imported), 0).sample(1).obstacles  # the scenario's: tests/test_scenarios.py
    from planning.cli.compare import main as plan_compare

    out = tmp_path / "run"
    code = plan_compare(
        [
            "--models",
            str(imported),
            "--segment",
            "table_pick",
            "--trials",
            "2",
            "--planners",
            "rrtconnect",
            "--no-progress",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    _, records = load_records(out / "trials.json")
    assert [r.task_id for r in records] == ["table_pick-0001", "table_pick-0002"]
    assert all(r.success and r.certified for r in records), [(r.failure_kind, r.failure) for r in records]


def test_an_import_never_writes_over_a_folder_and_refuses_what_it_cannot_read(tmp_path, capsys):
    archive = pack_mbm_archive(tmp_path)
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "keep.txt").write_text("mine")
    assert cell_import(["mbm", "--robot", "panda", "--archive", str(archive), "--out", str(tmp_path / "taken")]) == 2
    assert "not an empty folder" in capsys.readouterr().err and (tmp_path / "taken" / "keep.txt").read_text() == "mine"
    assert cell_import(["mbm", "--robot", "panda", "--archive", str(tmp_path / "none.tar.gz"), "--out", str(tmp_path / "a")]) == 2
    assert "make mbm-data" in capsys.readouterr().err and not (tmp_path / "a").exists()
    # A scene with a mesh object, and a goal given as a pose: named, nothing written.
    problems = tmp_path / "problems"
    shutil.copytree(DATA / "problems", problems)
    scene = problems / "table_pick_panda" / "scene0001.yaml"
    doc = yaml.safe_load(scene.read_text())
    doc["world"]["collision_objects"][0]["meshes"] = [{"vertices": [[0, 0, 0]], "triangles": []}]
    scene.write_text(yaml.safe_dump(doc))
    bad = tmp_path / "bad"
    bad.mkdir()
    assert (
        cell_import(
            [
                "mbm",
                "--robot",
                "panda",
                "--archive",
                str(pack_mbm_archive(bad, problems)),
                "--out",
                str(tmp_path / "b"),
                "--sets",
                "table_pick",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "scene0001.yaml" in err and "holds meshes" in err and not (tmp_path / "b").exists()
    from planning.imports.moveit import read_request

    request = problems / "bookshelf_small_panda" / "request0001.yaml"
    doc = yaml.safe_load(request.read_text())
    doc["goal_constraints"][0]["position_constraints"] = [{"link_name": "panda_hand"}]
    request.write_text(yaml.safe_dump(doc))
    with pytest.raises(CellModelError, match="only joint-constraint goals"):
        read_request(request)


def test_a_task_in_collision_at_its_ends_is_invalid_before_any_planner_runs(cell):
    task = load_test_set(2)[0]
    X = cell.tcp_pose(task.goal_q)
    crate = FixedObject("crate", Shape("box", (0.1, 0.1, 0.1)), ObjectPose(tuple(X.translation())))
    blocked = replace(task, obstacles=(crate,))
    assert blocked.query(cell).fixed[-1] == crate and blocked.to_dict()["obstacles"][0]["name"] == "crate"
    assert type(task).from_dict(json.loads(json.dumps(blocked.to_dict()))).to_dict() == blocked.to_dict()
    planner = load_planner("rrtconnect", cell)
    rec, traj = run_trial(cell, planner, blocked, 0, ComparisonSettings(1))
    assert rec.failure_kind == FailureKind.INVALID_GOAL.value and "crate" in rec.failure and traj is None
    assert rec.collision_checks == 0 and np.isnan(rec.planning_time)  # no planner was asked
    start_blocked = replace(task, obstacles=(replace(crate, X_WO=ObjectPose(tuple(cell.tcp_pose(task.start_q).translation()))),))
    rec, _ = run_trial(cell, planner, start_blocked, 0, ComparisonSettings(1))
    assert rec.failure_kind == FailureKind.INVALID_START.value and "crate" in rec.failure


def test_a_path_whose_timing_overshoots_the_velocity_limit_passes_when_retried():
    from planning.pipeline.timing import TimingError, limit_ratios, time_parameterize

    d = json.loads((TESTS_DIR / "data" / "velocity_overshoot_path.json").read_text())
    path, v, a = np.array(d["path_rad"]), np.array(d["velocity_limits"]), np.array(d["acceleration_limits"])
    with pytest.raises(TimingError, match=r"peak velocity 1\.01"):
        time_parameterize(path, v, a, max_attempts=1)  # the first result overshoots the velocity limit
    traj = time_parameterize(path, v, a)
    ratio_v, ratio_a = limit_ratios(traj, v, a)
    assert ratio_v <= 1.0 + 1e-6 and ratio_a <= 1.0 + 1e-6


def test_records_and_messages_name_each_obstacle(imported):
    """The checker sees a task's obstacles as one world body; pairs name the one obstacle nearest."""
    cell = Cell(imported)
    task = load_test_set(1, cell=cell)[0]
    query = task.query(cell)
    names = {o.name for o in task.obstacles}
    clearance = cell.clearance(task.goal_q, query, influence_distance=1.0)
    assert "+" not in str(clearance.body_b)
    rng = np.random.default_rng(3)
    named = set()
    for _ in range(300):
        q = rng.uniform(cell.lower_limits, cell.upper_limits)
        for _, other in cell.colliding_pairs(q, query) if cell.in_collision(q, query) else ():
            assert "+" not in other
            named.add(other)
    assert len(named & names) >= 2, named  # several obstacles, each by its own name
