"""Seeded task sampling and the frozen test sets."""

import numpy as np
import pytest

from planning.cell import BobbinMode
from planning.poses import pose_error
from planning.tasks import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    TEST_SET_EXCLUSION_RADIUS,
    TEST_SET_SIZE,
    Segment,
    TaskSampler,
    generate_test_set,
    load_test_set,
)


def _same(a, b) -> bool:
    return a.to_dict() == b.to_dict()


@pytest.mark.parametrize("segment", list(Segment))
def test_same_seed_same_tasks(cell, segment):
    a = TaskSampler(cell, 7).sample_many(segment, 5)
    b = TaskSampler(cell, 7).sample_many(segment, 5)
    c = TaskSampler(cell, 8).sample_many(segment, 5)
    assert all(_same(x, y) for x, y in zip(a, b))
    assert not any(_same(x, y) for x, y in zip(a, c))


@pytest.mark.parametrize("segment", list(Segment))
def test_tasks_are_consistent(cell, segment):
    for t in TaskSampler(cell, 3).sample_many(segment, 5):
        query = t.query(cell)
        assert not cell.in_collision(t.start_q, query) and not cell.in_collision(t.goal_q, query)
        dp, dr = pose_error(cell.tcp_pose(t.goal_q), t.goal_pose)
        assert dp < POSITION_TOLERANCE / 100 and dr < ORIENTATION_TOLERANCE / 100
        assert (t.bobbin.mode is BobbinMode.HELD) == (segment is Segment.B_TO_C)
        if segment is Segment.A_TO_B:
            assert cell.config.region_1.contains(t.spots[0])
            np.testing.assert_array_equal(t.start_q, cell.home)
        if segment is Segment.C_TO_A:
            assert cell.config.region_2.contains(t.spots[0])
            np.testing.assert_array_equal(t.goal_q, cell.home)


@pytest.mark.parametrize("segment", list(Segment))
def test_frozen_test_set_is_stored_and_regenerates_bit_for_bit(cell, segment):
    stored = load_test_set(segment)
    assert len(stored) == TEST_SET_SIZE
    assert len({t.task_id for t in stored}) == TEST_SET_SIZE
    regenerated = generate_test_set(cell, segment, n=60)
    assert all(_same(x, y) for x, y in zip(regenerated, stored[:60]))


@pytest.mark.parametrize("segment", list(Segment))
def test_training_sampler_never_draws_test_tasks(cell, segment):
    test_spots = np.array([t.spots.ravel() for t in load_test_set(segment)])
    for seed in (0, 1):
        for t in TaskSampler(cell, seed).sample_many(segment, 100):
            d = np.linalg.norm(test_spots - t.spots.ravel(), axis=1).min()
            assert d >= TEST_SET_EXCLUSION_RADIUS


def test_exclusion_redraws_an_excluded_task(cell):
    first = TaskSampler(cell, 11, exclude_test_sets=False).sample(Segment.A_TO_B)
    again = TaskSampler(cell, 11, exclude=[first], exclude_test_sets=False).sample(Segment.A_TO_B)
    assert np.linalg.norm(again.spots - first.spots) >= TEST_SET_EXCLUSION_RADIUS
