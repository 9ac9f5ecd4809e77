"""Convex regions (``planning.regions.iris``) and the ``gcs`` planner that reads them."""

import shutil

import numpy as np
import pytest
from helpers_cli import run_module
from pydrake.geometry.optimization import HPolyhedron

from planning.cell.config import DEFAULT_MODEL_DIR
from planning.cell.model import Cell
from planning.cell.query import EMPTY_QUERY as NONE
from planning.compare import ComparisonSettings, run_trial
from planning.planners.base import PlannerUnavailable
from planning.planners.registry import load_planner
from planning.regions.iris import (
    CORNER_CHAIN_POINTS,
    CORNER_RAY_FRACTIONS,
    audit_regions,
    certify_region,
    corner_samples,
    load_regions,
    regions_path,
    sample_region,
    save_regions,
    scaled_about_centre,
)
from planning.tasks import load_test_set


def _models_without_regions(tmp_path):
    models = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, models, ignore=shutil.ignore_patterns("policies", "regions"))
    return models


@pytest.mark.slow  # seconds of region certification
def test_certification_cuts_the_colliding_parts_off(cell):
    box = HPolyhedron.MakeBox(cell.home - 0.4, cell.home + 0.4)  # home sits just behind the beam
    before = cell.in_collision_batch(sample_region(box, 1000, seed=1), NONE).mean()
    assert before > 0.01
    certified = certify_region(cell, box, NONE, seed=0, samples=10_000, chains=10, dense_samples=20_000)  # fewer than cell-regions: seconds
    assert certified is not None and certified.PointInSet(box.ChebyshevCenter())
    after = cell.in_collision_batch(sample_region(certified, 1000, seed=2), NONE).mean()
    assert after < 0.1 * before
    assert certified.A().shape[0] > box.A().shape[0]  # by cutting planes, not by shrinking


@pytest.mark.slow  # seconds of planning or rollouts: make test runs it
def test_gcs_plans_through_regions_read_from_the_model_folder(cell, tmp_path):
    task = load_test_set(3)[0]  # its straight move back home is free
    assert cell.edge_collision_free(task.start_q, task.goal_q, task.query(cell))
    n = int(np.ceil(np.linalg.norm(task.goal_q - task.start_q) / 0.08))
    boxes = {f"box{k:03d}": HPolyhedron.MakeBox(q - 0.06, q + 0.06) for k, q in enumerate(np.linspace(task.start_q, task.goal_q, n + 1))}
    models = _models_without_regions(tmp_path)
    save_regions(boxes, regions_path(3, models), fingerprint=cell.fingerprint)
    assert len(load_regions(3, models)) == len(boxes)
    local = Cell(models)
    planner = load_planner("gcs", local)
    planner.prepare(3)
    rec, _ = run_trial(local, planner, task, 0, ComparisonSettings(1, seed=0, time_limit=10.0, simplify=True))
    assert rec.success, rec.failure
    assert 2 <= rec.extra["regions"] <= len(boxes)  # the chain's regions on the shortest sequences
    assert rec.extra["joined_ends"] == 0
    with pytest.raises(PlannerUnavailable, match=r"cell-regions --models \S+ --segment 1"):
        planner.prepare(1)  # segment 1 has no regions in this folder

    # Without the boxes at the two ends, start and goal lie outside every region: each is joined
    # to the nearest region by a straight edge that keeps the margin.
    inner = dict(list(boxes.items())[2:-2])
    save_regions(inner, regions_path(3, models), fingerprint=cell.fingerprint)
    planner = load_planner("gcs", Cell(models))
    planner.prepare(3)
    assert not any(r.PointInSet(task.start_q) or r.PointInSet(task.goal_q) for r in inner.values())
    rec, _ = run_trial(local, planner, task, 0, ComparisonSettings(1, seed=0, time_limit=10.0, simplify=False))
    assert rec.success, rec.failure
    assert rec.extra["joined_ends"] == 2
    path = np.array(rec.path)
    assert np.array_equal(path[0], task.start_q) and np.array_equal(path[-1], task.goal_q)
    assert any(r.PointInSet(path[1]) for r in inner.values()) and any(r.PointInSet(path[-2]) for r in inner.values())


def test_gcs_without_regions_is_not_run(tmp_path):
    bare = Cell(_models_without_regions(tmp_path))
    with pytest.raises(PlannerUnavailable, match=r"cell-regions --models \S+ --segment 2"):
        load_planner("gcs", bare).prepare(2)


@pytest.mark.slow  # 1000 collision checks a region
@pytest.mark.parametrize("segment", [1, 2, 3])
def test_every_shipped_region_is_collision_free_on_1000_points(cell, segment):
    """The shipped regions hold what gcs assumes: 1000 points drawn in each (a seed that
    certification never used), in the segment's bobbin envelope, none in collision."""
    from planning.regions.iris import region_query

    # A segment without shipped regions has nothing to check (gcs lists itself as not run there);
    # issue 12 ships regions once candidates pass this check, and from then on it runs.
    if not regions_path(segment, DEFAULT_MODEL_DIR).is_file():
        pytest.skip(f"no regions shipped for segment {int(segment)} (gcs is listed as not run there)")
    regions = load_regions(segment, DEFAULT_MODEL_DIR)
    assert regions, f"the regions file of segment {int(segment)} holds no region"
    colliding = {}
    query = region_query(cell, segment)
    for k, (name, region) in enumerate(regions.items()):
        points = sample_region(region, 1000, seed=424_242 + k)
        hits = int(cell.in_collision_batch(points, query).sum())
        if hits:
            colliding[name] = hits
    assert colliding == {}


def _chain(a: np.ndarray, b: np.ndarray, half: float = 0.04, step: float = 0.05) -> list:
    """Boxes (rad) of half-width ``half`` centred every ``step`` along the joint segment a-b:
    each overlaps only its neighbours."""
    n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
    return [HPolyhedron.MakeBox(q - half, q + half) for q in np.linspace(a, b, n + 1)]


@pytest.mark.slow  # plans for seconds
def test_gcs_leaves_out_a_region_whose_piece_collides(cell, tmp_path):
    """Two chains of boxes from A to a segment-1 goal: along the straight move, which the beam
    crosses (its boxes hold colliding configurations), and along the taught route, which is
    free. GCS first takes the shorter straight chain; its piece through the beam collides, that
    box is left out, and the plan through the taught route's chain passes the harness."""
    from planning.route import taught_route

    task = next(t for t in load_test_set(1) if not _straight_free(cell, t))
    knots = taught_route(cell, task).knots
    boxes = _chain(task.start_q, task.goal_q) + [box for a, b in zip(knots[:-1], knots[1:]) for box in _chain(a, b)]
    models = _models_without_regions(tmp_path)
    save_regions({f"box{k:03d}": box for k, box in enumerate(boxes)}, regions_path(1, models), fingerprint=cell.fingerprint)
    local = Cell(models)
    planner = load_planner("gcs", local)
    rec, _ = run_trial(local, planner, task, 0, ComparisonSettings(1, seed=0, time_limit=30.0, simplify=True))
    assert rec.success, rec.failure
    assert rec.extra["regions_left_out"] >= 1


def _straight_free(cell, task) -> bool:
    return cell.edge_collision_free(task.start_q, task.goal_q, task.query(cell))


def test_scaling_about_the_centre_moves_every_face_in_by_its_share():
    box = HPolyhedron.MakeBox(np.zeros(6), np.array([2.0, 2, 2, 2, 2, 4]))
    scaled = scaled_about_centre(box, 0.9)
    centre = box.ChebyshevCenter()  # a box's Chebyshev centre: 1 rad from its nearest faces
    assert scaled.PointInSet(centre) and not scaled.PointInSet(np.array([1.95, 1, 1, 1, 1, 1]))
    assert scaled.PointInSet(np.array([1.89, 1, 1, 1, 1, 1]))
    assert np.allclose(scaled_about_centre(box, 1.0).b(), box.b())
    with pytest.raises(ValueError, match="factor"):
        scaled_about_centre(box, 0.0)


def test_the_audit_reports_colliding_regions_and_exits_1(tmp_path, capsys):
    from planning.cli.regions import main

    models = _models_without_regions(tmp_path)
    cell = Cell(models)
    box = HPolyhedron.MakeBox(cell.home - 0.4, cell.home + 0.4)  # home sits just behind the beam
    save_regions({"segment2_00": box}, regions_path(2, models), fingerprint=cell.fingerprint)
    assert main(["--segment", "2", "--audit", "1", "--models", str(models)]) == 1
    assert "colliding: segment2_00:" in capsys.readouterr().out
    assert audit_regions(cell, 2, {"tiny": HPolyhedron.MakeBox(cell.home - 1e-3, cell.home + 1e-3)}, chains=1, seed=0) == {}
    assert main(["--segment", "1", "--audit", "1", "--models", str(models)]) == 2  # no regions for segment 1
    assert f"cell-regions --models {models} --segment 1" in capsys.readouterr().err


def test_corner_samples_lie_in_the_region_and_reach_every_vertex():
    box = HPolyhedron.MakeBox(np.zeros(6), np.ones(6))  # 64 vertices, centre 0.5
    points = corner_samples(box, seed=0)
    assert points.shape == (64 * (len(CORNER_RAY_FRACTIONS) + CORNER_CHAIN_POINTS), 6)
    assert all(box.PointInSet(q, 1e-9) for q in points)
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * 6)).reshape(6, -1).T
    nearest = np.min(np.linalg.norm(points[:, None, :] - corners[None], axis=2), axis=0)
    assert np.all(nearest < 0.002)  # t = 0.999 along each vertex's ray: 0.001 * |v - c| = 0.0012


@pytest.mark.slow  # 250,000 collision checks
def test_certify_only_rewrites_the_regions_and_shows_progress(tmp_path, capsys):
    from planning.cli.regions import main

    models = _models_without_regions(tmp_path)
    cell = Cell(models)
    tiny = HPolyhedron.MakeBox(cell.home - 0.01, cell.home + 0.01)  # free: home clears everything
    save_regions({"segment2_00": tiny}, regions_path(2, models), fingerprint=cell.fingerprint)
    assert main(["--segment", "2", "--certify-only", "--models", str(models)]) == 0
    captured = capsys.readouterr()
    assert "region 1/1 certified" in captured.err and "1 regions certified again" in captured.out
    again = load_regions(2, models)
    assert list(again) == ["segment2_00"] and np.allclose(again["segment2_00"].b(), tiny.b())


# --------------------------------------------------------------------------- bad input and faults


@pytest.mark.slow  # seconds of planning or rollouts: make test runs it
def test_a_damaged_region_file_is_named(models_without_policies_or_test_sets):
    (models_without_policies_or_test_sets / "regions" / "segment_2.yaml").write_text("iris_regions: [this is: not, a region")
    for extra in (["--audit", "1"], ["--certify-only"]):
        code, said = run_module("planning.cli.regions", ["--segment", "2", "--models", str(models_without_policies_or_test_sets), *extra])
        assert code == 2 and "segment_2.yaml cannot be read as IRIS regions" in said and "Traceback" not in said


@pytest.mark.slow  # grows a region (about a minute)
def test_a_budgeted_growth_saves_as_it_goes_and_resumes(tmp_path, capsys):
    """cell-regions' growth stops on --max-regions (or --time-budget), its regions saved with
    where it stands; the next run resumes there. (A growth resumed after one region gave the
    same two regions as an uninterrupted one, checked once, 2026-12-16: 229 s here.)"""
    from planning.cli.regions import main
    from planning.regions.growth import grow_regions
    from planning.regions.iris import load_growth, save_regions

    models = _models_without_regions(tmp_path)
    cell = Cell(models)
    path = regions_path(3, models)
    small = dict(samples=2000, chains=4, edges=50, dense_samples=2000)
    first = grow_regions(
        cell, 3, max_regions=1, certify=small, on_region=lambda s: save_regions(s.regions, path, fingerprint=cell.fingerprint, growth=s)
    )
    assert len(first.regions) == 1 and not first.complete and 1 <= first.next_seed < first.seeds
    saved = load_growth(3, models, fingerprint=cell.fingerprint)
    assert saved is not None and (saved.next_seed, saved.seeds, saved.skipped_seeds) == (first.next_seed, first.seeds, first.skipped_seeds)
    ((name, region),) = saved.regions.items()
    assert np.array_equal(region.A(), first.regions[name].A()) and np.array_equal(region.b(), first.regions[name].b())
    assert load_growth(3, models, fingerprint="another") is None  # a growth for another cell is not resumed
    assert main(["--models", str(models), "--segment", "3", "--max-regions", "1"]) == 0
    said = capsys.readouterr()
    assert f"resuming the growth at seed {first.next_seed}/{first.seeds} with 1 regions" in said.err
    assert f"stopped at seed {first.next_seed}/{first.seeds}: run again to go on" in said.out


@pytest.mark.slow  # grows a region (a few minutes)
def test_a_time_budget_stops_between_certification_rounds_and_keeps_the_round_for_the_resume(tmp_path):
    """A certification past its deadline stops before its next round, holding the region as its
    cuts left it and that round; going on from there gives the uninterrupted certification's
    region. Run after run with a budget spent at once, a growth progresses (a region, or a round
    further) and ends with the regions of an uninterrupted growth."""
    import time

    from planning.regions.growth import grow_regions
    from planning.regions.iris import OutOfTime, certify_region, growth_domain, load_growth, region_query, save_regions

    models = _models_without_regions(tmp_path)
    cell = Cell(models)
    small = dict(samples=2000, chains=4, edges=50, dense_samples=2000)
    # The box of +-0.6 rad about the home posture collides at its corners: the first round cuts,
    # and the second would start after the deadline.
    box, query = growth_domain(cell, cell.home, 0.6), region_query(cell, 3)
    with pytest.raises(OutOfTime) as stopped:
        certify_region(cell, box, query, seed=0, deadline=time.perf_counter(), **small)
    assert stopped.value.round == 1 and stopped.value.region is not None
    whole = certify_region(cell, box, query, seed=0, **small)
    went_on = certify_region(
        cell, stopped.value.region, query, seed=0, start_round=stopped.value.round, centre=stopped.value.centre, **small
    )
    assert (whole is None) == (went_on is None)
    if whole is not None:
        assert np.array_equal(whole.A(), went_on.A()) and np.array_equal(whole.b(), went_on.b())

    path = regions_path(3, models)
    save = lambda s: save_regions(s.regions, path, fingerprint=cell.fingerprint, growth=s)  # noqa: E731
    state, marks, calls = None, [], 0
    while calls < 40 and (state is None or not state.regions):
        state = grow_regions(cell, 3, time_budget=1e-9, certify=small, resume=state, on_region=save)
        calls += 1
        mark = (state.next_seed, len(state.regions), state.partial.round if state.partial is not None else -1)
        assert not marks or mark > marks[-1], (marks, mark)  # every call progresses
        marks.append(mark)
        if state.partial is not None:  # saved with the growth, and read back
            saved = load_growth(3, models, fingerprint=cell.fingerprint)
            assert saved is not None and saved.partial is not None and saved.partial.round == state.partial.round
            assert np.array_equal(saved.partial.A, state.partial.A)
            state = saved
    assert state.regions and calls > 1
    uninterrupted = grow_regions(cell, 3, max_regions=len(state.regions), certify=small)
    assert list(uninterrupted.regions) == list(state.regions)
    for name, region in state.regions.items():
        assert np.array_equal(region.A(), uninterrupted.regions[name].A()) and np.array_equal(region.b(), uninterrupted.regions[name].b())


@pytest.mark.slow  # grows a region
def test_a_bounded_growth_keeps_its_regions_near_their_seeds_and_resumes_with_its_own_bound(tmp_path, capsys):
    from planning.cli.regions import main
    from planning.regions.growth import grow_regions
    from planning.regions.iris import growth_domain, load_growth, sample_region, save_regions

    models = _models_without_regions(tmp_path)
    cell = Cell(models)
    q = cell.home
    box = growth_domain(cell, q, 0.3)
    assert box.PointInSet(q + 0.29) and not box.PointInSet(q + 0.31)
    with pytest.raises(ValueError, match="positive angle"):
        growth_domain(cell, q, 0.0)
    small = dict(samples=2000, chains=4, edges=50, dense_samples=2000)
    path = regions_path(3, models)
    first = grow_regions(
        cell,
        3,
        max_regions=1,
        certify=small,
        domain_radius=0.3,
        on_region=lambda s: save_regions(s.regions, path, fingerprint=cell.fingerprint, growth=s),
    )
    (region,) = first.regions.values()
    points = sample_region(region, 2000, seed=1)
    assert np.all(points.max(axis=0) - points.min(axis=0) <= 0.6 + 1e-9)
    saved = load_growth(3, models, fingerprint=cell.fingerprint)
    assert saved is not None and saved.domain_radius == 0.3
    with pytest.raises(ValueError, match=r"bounds its regions to \+-0.3 rad about each seed, not the joint limits"):
        grow_regions(cell, 3, max_regions=2, certify=small, resume=saved)
    code = main(["--models", str(models), "--segment", "3", "--domain-radius", "0.4", "--max-regions", "1"])
    said = capsys.readouterr().err
    assert code == 2 and "leave --domain-radius out to resume it, or add --restart" in said
