"""Seeded task sampling and the frozen test sets."""

import json
import shutil

import numpy as np
import pytest

from planning.cell.model import Cell
from planning.cell.poses import pose_error
from planning.compare import run_comparison
from planning.errors import UnknownMoveError
from planning.tasks import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    TEST_SET_EXCLUSION_RADIUS,
    TEST_SET_SIZE,
    Task,
    TaskSampler,
    generate_test_set,
    load_test_set,
)


def _same(a, b) -> bool:
    return a.to_dict() == b.to_dict()


@pytest.mark.parametrize("segment", [1, 2, 3])
def test_same_seed_same_tasks(cell, segment):
    a = TaskSampler(cell, 7).sample_many(segment, 5)
    b = TaskSampler(cell, 7).sample_many(segment, 5)
    c = TaskSampler(cell, 8).sample_many(segment, 5)
    assert all(_same(x, y) for x, y in zip(a, b))
    assert not any(_same(x, y) for x, y in zip(a, c))


@pytest.mark.parametrize("segment", [1, 2, 3])
def test_tasks_are_consistent(cell, segment):
    for t in TaskSampler(cell, 3).sample_many(segment, 5):
        query = t.query(cell)
        assert not cell.in_collision(t.start_q, query) and not cell.in_collision(t.goal_q, query)
        dp, dr = pose_error(cell.tcp_pose(t.goal_q), t.goal_pose)
        assert dp < POSITION_TOLERANCE / 100 and dr < ORIENTATION_TOLERANCE / 100
        assert (query.attached is not None) == (segment == 2)
        if segment == 1:
            assert cell.config.textile.region_1.contains(t.spots[0])
            np.testing.assert_array_equal(t.start_q, cell.home)
        if segment == 3:
            assert cell.config.textile.region_2.contains(t.spots[0])
            np.testing.assert_array_equal(t.goal_q, cell.home)


@pytest.mark.parametrize("segment", [1, 2, 3])
def test_frozen_test_set_is_stored_and_regenerates_bit_for_bit(cell, segment):
    stored = load_test_set(segment)
    assert len(stored) == TEST_SET_SIZE
    assert len({t.task_id for t in stored}) == TEST_SET_SIZE
    regenerated = generate_test_set(cell, segment, n=60)
    assert all(_same(x, y) for x, y in zip(regenerated, stored[:60]))


@pytest.mark.parametrize("segment", [1, 2, 3])
@pytest.mark.parametrize("seed, n", [(0, 40), pytest.param(1, 100, marks=pytest.mark.slow)])
def test_training_sampler_never_draws_test_tasks(cell, segment, seed, n):
    test_spots = np.array([t.spots.ravel() for t in load_test_set(segment)])
    for t in TaskSampler(cell, seed).sample_many(segment, n):
        d = np.linalg.norm(test_spots - t.spots.ravel(), axis=1).min()
        assert d >= TEST_SET_EXCLUSION_RADIUS


def test_exclusion_redraws_an_excluded_task(cell):
    first = TaskSampler(cell, 11, exclude_test_sets=False).sample(1)
    again = TaskSampler(cell, 11, exclude=[first], exclude_test_sets=False).sample(1)
    assert np.linalg.norm(again.spots - first.spots) >= TEST_SET_EXCLUSION_RADIUS


# --------------------------------------------------------------------------- bad input and faults


def test_a_cell_from_another_folder_uses_its_own_test_sets(models_without_policies):
    data = json.loads((models_without_policies / "test_sets" / "segment_2.json").read_text())
    data["tasks"] = data["tasks"][:3]
    (models_without_policies / "test_sets" / "segment_2.json").write_text(json.dumps(data))
    cell = Cell(models_without_policies)
    cmp = run_comparison(cell, ["spline"], segment=2, trials=3, seed=0, time_limit=0.5, simplify=True, progress=False)
    assert {t.task_id for t in cmp.tasks} == {t["task_id"] for t in data["tasks"]}
    with pytest.raises(ValueError, match="between 1 and 3"):
        run_comparison(cell, ["spline"], segment=2, trials=4, seed=0, time_limit=0.5, simplify=True, progress=False)
    shutil.rmtree(models_without_policies / "test_sets")
    with pytest.raises(FileNotFoundError, match=f"{models_without_policies}/test_sets/segment_2.json"):
        run_comparison(cell, ["spline"], segment=2, trials=1, seed=0, time_limit=0.5, simplify=True, progress=False)


def test_segment_must_be_a_whole_number():
    for bad in (2.5, True, "2.5"):
        with pytest.raises(UnknownMoveError):
            load_test_set(bad)
    assert len(load_test_set(2.0)) == 500


def test_a_task_whose_start_is_its_goal_is_refused_at_creation(tmp_path):
    task = load_test_set(2)[0]
    with pytest.raises(ValueError, match="start configuration equals its goal configuration"):
        Task(task.segment, "same", task.goal_q.copy(), task.goal_pose, task.goal_q.copy(), task.spots)
    # In a test-set file: refused when loaded, naming the file.
    from planning.tasks import test_set_path

    src = test_set_path(2)
    doc = json.loads(src.read_text())
    doc["tasks"][0]["start_q"] = doc["tasks"][0]["goal_q"]
    (tmp_path / src.name).write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=f"{src.name}.*start configuration equals its goal"):
        load_test_set(2, directory=tmp_path)


def test_cell_tasks_makes_a_cells_test_set_bit_for_bit(tmp_path):
    """cell-tasks on a copy of the shipped cell draws the shipped set's tasks, and stores the
    cell's fingerprint with them."""
    import shutil

    from planning.cell.config import DEFAULT_MODEL_DIR
    from planning.cell.model import Cell
    from planning.cli.tasks import main

    models = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, models, ignore=shutil.ignore_patterns("__pycache__", "test_sets", "policies", "regions"))
    assert main(["--models", str(models), "--segment", "3", "--tasks", "20", "--no-progress"]) == 0
    made = load_test_set(3, cell=Cell(models))
    assert [t.to_dict() for t in made] == [t.to_dict() for t in load_test_set(3)[:20]]
    assert main(["--models", str(models), "--segment", "4"]) == 2
