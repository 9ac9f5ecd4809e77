"""The shipped convex regions and the ``gcs`` planner that reads them."""

import numpy as np
import pytest

from planning.cell_config import DEFAULT_MODEL_DIR
from planning.compare import run_trial
from planning.planners.registry import load_planner
from planning.regions import bobbin_envelope, load_regions, regions_path, sample_region
from planning.tasks import Segment, load_test_set


@pytest.mark.parametrize("segment", [1, 2, 3])
def test_every_shipped_region_is_collision_free_on_1000_points(cell, segment):
    regions = load_regions(segment, DEFAULT_MODEL_DIR)
    assert regions
    with bobbin_envelope(cell, segment):
        for name, region in regions.items():
            points = sample_region(region, 1000, seed=segment)  # not the samples the region was certified on
            hits = np.flatnonzero(cell.in_collision_batch(points))
            assert hits.size == 0, f"{name}: {hits.size} of 1000 sampled points collide"
    # the envelope encloses every placement: a task's own bobbin state adds nothing
    task = load_test_set(segment)[0]
    cell.set_bobbin(task.bobbin)
    assert not any(cell.in_collision_batch(points))
    cell.remove_bobbin()


def test_gcs_plans_inside_the_regions(cell):
    planner = load_planner("gcs", cell)
    for seg in (1, 2, 3):
        planner.prepare(seg)
        task = load_test_set(seg)[1]
        rec, _ = run_trial(cell, planner, task, 0, 0, 5.0, simplify=True)
        if rec.failure_kind == "no_path" and "outside" in rec.failure:
            continue  # not covered: said so
        assert rec.success, rec.failure
    cell.remove_bobbin()


def test_gcs_without_regions_is_not_run(cell, tmp_path):
    import shutil

    from planning.cell import TextileCell
    from planning.planners.base import PlannerUnavailable

    models = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, models, ignore=shutil.ignore_patterns("policies", "regions"))
    bare = TextileCell(models)
    with pytest.raises(PlannerUnavailable, match="cell-regions --segment 2"):
        load_planner("gcs", bare).prepare(2)
    assert not regions_path(Segment.B_TO_C, models).exists()
