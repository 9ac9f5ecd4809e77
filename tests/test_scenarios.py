"""Scenarios (planning.scenarios): tasks drawn like a published problem set's, from the facts of
MotionBenchMaker's configs, on the imported Panda's table_pick."""

import numpy as np
import pytest
import yaml

from planning.cell.model import Cell
from planning.errors import CellModelError
from planning.scenarios import load_scenario
from planning.tasks import TaskSampler, load_test_set
from rl.env import CellEnv


@pytest.fixture(scope="module")
def panda(mbm_panda) -> Cell:
    return Cell(mbm_panda)


def test_the_import_brings_the_sets_scenario(mbm_panda):
    assert (mbm_panda / "scenarios" / "table_pick.yaml").is_file()
    assert not (mbm_panda / "scenarios" / "bookshelf_small.yaml").exists()  # a set not imported


def test_the_scenarios_grasp_is_the_published_problems(panda):
    """The TCP's pose in the target's frame at each published goal is the scenario's grasp (the
    query's offset composed with the problem's ee_offset), to the IK's tolerance."""
    scenario = load_scenario(panda.config.model_dir, "table_pick", panda.num_joints)
    assert scenario is not None
    for task in load_test_set(1, cell=panda):
        can = next(o for o in task.obstacles if o.name == "Can1")
        X = can.X_WO.transform().inverse().multiply(panda.tcp_pose(task.goal_q))
        np.testing.assert_allclose(X.GetAsMatrix4(), scenario.grasp.GetAsMatrix4(), atol=5e-3)
        np.testing.assert_allclose(task.start_q, scenario.start_q, atol=1e-6)


def test_the_same_seed_draws_the_same_tasks_and_each_is_free(panda):
    a = TaskSampler(panda, 5).sample_many(1, 3)
    b = TaskSampler(panda, 5).sample_many(1, 3)
    assert [t.task_id for t in a] == [t.task_id for t in b]
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.goal_q, y.goal_q)
        assert x.obstacles == y.obstacles
    for t in b:
        assert {o.name for o in t.obstacles} == {o.name for o in load_test_set(1, cell=panda)[0].obstacles}
        assert not panda.in_collision(t.start_q, t.query(panda)) and not panda.in_collision(t.goal_q, t.query(panda))
        np.testing.assert_allclose(panda.tcp_pose(t.goal_q).GetAsMatrix4(), t.goal_pose.GetAsMatrix4(), atol=1e-4)
    assert len({t.obstacles for t in b}) == 3  # the scenes vary


def test_a_published_problem_is_never_drawn(mbm_panda, tmp_path):
    """A scenario that can only make a published problem's scene draws nothing."""
    import shutil

    cell_dir = tmp_path / "panda"
    shutil.copytree(mbm_panda, cell_dir, ignore=shutil.ignore_patterns(".cache"))
    path = cell_dir / "scenarios" / "table_pick.yaml"
    doc = yaml.safe_load(path.read_text())
    published = load_test_set(1, cell=Cell(cell_dir))[-1]
    doc["objects"] = [o.to_dict() for o in published.obstacles]
    doc.pop("offset"), doc.pop("world_variation"), doc.pop("object_variations")
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(RuntimeError, match="no collision-free task of segment 1 from its scenario"):
        TaskSampler(Cell(cell_dir), 0, max_attempts=5).sample(1)


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        ({"targets": ["Can9"]}, "targets must name the scenario's objects"),
        ({"start_deg": [0.0, 1.0]}, "start_deg must hold the arm's 7 joint angles"),
        ({"world_variation": {"xyz": [0.1, -0.1, 0.0]}}, "half ranges cannot be negative"),
        ({"grasps": {}}, "unknown keys ['grasps']"),
    ],
)
def test_a_bad_scenario_is_refused_by_name(mbm_panda, tmp_path, edit, words):
    import shutil

    cell_dir = tmp_path / "panda"
    shutil.copytree(mbm_panda, cell_dir, ignore=shutil.ignore_patterns(".cache"))
    path = cell_dir / "scenarios" / "table_pick.yaml"
    path.write_text(yaml.safe_dump({**yaml.safe_load(path.read_text()), **edit}))
    with pytest.raises(CellModelError, match=__import__("re").escape(words)):
        load_scenario(cell_dir, "table_pick", 7)


def test_the_env_trains_on_drawn_scenes(panda):
    env = CellEnv(1, cell=panda, max_steps=3)
    a, _ = env.reset(seed=1)
    b, _ = env.reset()
    assert env.task is not None and env.task.task_id.startswith("seed")
    assert not np.allclose(a[17:], b[17:])  # another scene in the observation
