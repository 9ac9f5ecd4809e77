"""Convex regions (``planning.regions``) and the ``gcs`` planner that reads them."""

import shutil

import numpy as np
import pytest
from pydrake.geometry.optimization import HPolyhedron

from planning.cell import TextileCell
from planning.cell_config import DEFAULT_MODEL_DIR
from planning.compare import run_trial
from planning.planners.base import PlannerUnavailable
from planning.planners.registry import load_planner
from planning.regions import certify_region, load_regions, regions_path, sample_region, save_regions
from planning.tasks import Segment, load_test_set


def _models_without_regions(tmp_path):
    models = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, models, ignore=shutil.ignore_patterns("policies", "regions"))
    return models


@pytest.mark.slow  # seconds of region certification
def test_certification_cuts_the_colliding_parts_off(free_cell):
    cell = free_cell
    box = HPolyhedron.MakeBox(cell.home - 0.4, cell.home + 0.4)  # home sits just behind the beam
    before = cell.in_collision_batch(sample_region(box, 1000, seed=1)).mean()
    assert before > 0.01
    certified = certify_region(cell, box, seed=0)
    assert certified is not None and certified.PointInSet(box.ChebyshevCenter())
    after = cell.in_collision_batch(sample_region(certified, 1000, seed=2)).mean()
    assert after < 0.1 * before
    assert certified.A().shape[0] > box.A().shape[0]  # by cutting planes, not by shrinking


def test_gcs_plans_through_regions_read_from_the_model_folder(cell, tmp_path):
    task = load_test_set(3)[0]  # its straight move back home is free
    with cell.holding(task.bobbin):
        assert cell.edge_collision_free(task.start_q, task.goal_q)
    n = int(np.ceil(np.linalg.norm(task.goal_q - task.start_q) / 0.08))
    boxes = {f"box{k:03d}": HPolyhedron.MakeBox(q - 0.06, q + 0.06) for k, q in enumerate(np.linspace(task.start_q, task.goal_q, n + 1))}
    models = _models_without_regions(tmp_path)
    save_regions(boxes, regions_path(Segment.C_TO_A, models))
    assert len(load_regions(3, models)) == len(boxes)
    local = TextileCell(models)
    planner = load_planner("gcs", local)
    planner.prepare(3)
    rec, _ = run_trial(local, planner, task, 0, 0, 10.0, simplify=True)
    assert rec.success, rec.failure
    assert 2 <= rec.extra["regions"] <= len(boxes)  # the chain's regions on the shortest sequences
    assert rec.extra["joined_ends"] == 0
    with pytest.raises(PlannerUnavailable, match="cell-regions --segment 1"):
        planner.prepare(1)  # segment 1 has no regions in this folder

    # Without the boxes at the two ends, start and goal lie outside every region: each is joined
    # to the nearest region by a straight edge that keeps the margin.
    inner = dict(list(boxes.items())[2:-2])
    save_regions(inner, regions_path(Segment.C_TO_A, models))
    planner = load_planner("gcs", TextileCell(models))
    planner.prepare(3)
    assert not any(r.PointInSet(task.start_q) or r.PointInSet(task.goal_q) for r in inner.values())
    rec, _ = run_trial(local, planner, task, 0, 0, 10.0, simplify=False)
    assert rec.success, rec.failure
    assert rec.extra["joined_ends"] == 2
    path = np.array(rec.path)
    assert np.array_equal(path[0], task.start_q) and np.array_equal(path[-1], task.goal_q)
    assert any(r.PointInSet(path[1]) for r in inner.values()) and any(r.PointInSet(path[-2]) for r in inner.values())


def test_gcs_without_regions_is_not_run(tmp_path):
    bare = TextileCell(_models_without_regions(tmp_path))
    with pytest.raises(PlannerUnavailable, match="cell-regions --segment 2"):
        load_planner("gcs", bare).prepare(2)


@pytest.mark.slow  # 94,000 collision checks
@pytest.mark.parametrize("segment", list(Segment))
def test_every_shipped_region_is_collision_free_on_1000_points(cell, segment):
    """The shipped regions hold what gcs assumes: 1000 points drawn in each (a seed that
    certification never used), in the segment's bobbin envelope, none in collision."""
    from planning.regions import bobbin_envelope

    regions = load_regions(segment, DEFAULT_MODEL_DIR)
    assert regions, f"no regions shipped for segment {int(segment)}"
    colliding = {}
    with bobbin_envelope(cell, segment):
        for k, (name, region) in enumerate(regions.items()):
            points = sample_region(region, 1000, seed=424_242 + k)
            hits = int(cell.in_collision_batch(points).sum())
            if hits:
                colliding[name] = hits
    assert colliding == {}


@pytest.mark.slow  # the shipped regions, a few GCS solves
def test_gcs_leaves_out_a_region_whose_piece_collides(cell):
    """On this task the shortest path through the shipped segment-2 regions first runs through
    a thin slab of one region where the held bobbin meets the tall obstacle (the certification's
    samples slipped past it): gcs finds the colliding piece, leaves that region out and plans
    again, and the harness finds the path free."""
    task = next(t for t in load_test_set(2) if t.task_id == "test-s2-0038")
    planner = load_planner("gcs", cell)
    rec, _ = run_trial(cell, planner, task, 0, 0, 10.0, simplify=True)
    assert rec.success, rec.failure
    assert rec.extra["regions_left_out"] >= 1
