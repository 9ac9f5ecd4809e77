"""planning.compare.session and .report: what plan-compare does, from a notebook."""

import pytest

from planning.compare import ComparisonSettings
from planning.compare.report import SegmentOutcome, all_segments_report
from planning.compare.session import SessionError, compare_all_segments, compare_segment


@pytest.mark.slow  # runs comparisons for seconds
def test_a_segment_run_writes_its_records_and_refuses_to_replace_them(tmp_path):
    settings = ComparisonSettings(trials=2, seed=4, time_limit=5.0, workers=1)
    run = compare_segment(["spline", "rrtconnect"], 3, settings, tmp_path / "run", progress=False)
    assert run.exit_status == 0 and not run.interrupted and run.comparison is not None
    assert len(run.comparison.records) == 4
    assert {k: p.is_file() for k, p in run.files.items()} == {"csv": True, "json": True, "sqlite": True}
    with pytest.raises(SessionError, match="already holds results.*--overwrite"):
        compare_segment(["spline"], 3, settings, tmp_path / "run", progress=False)
    again = compare_segment(["spline"], 3, settings, tmp_path / "run", overwrite=True, progress=False)
    assert again.exit_status == 0 and len(again.comparison.records) == 2
    with pytest.raises(SessionError, match="no planner could run"):
        compare_segment(["gcs"], 3, settings, tmp_path / "empty", model_dir=_no_regions(tmp_path), progress=False, remove_if_empty=True)
    assert not (tmp_path / "empty").exists()  # its own folder, left empty: removed


def _no_regions(tmp_path):
    import shutil

    from planning.cell.config import DEFAULT_MODEL_DIR

    models = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, models, ignore=shutil.ignore_patterns("policies", "regions"))
    return models


@pytest.mark.slow  # runs comparisons for seconds
def test_all_segments_write_one_report(tmp_path, monkeypatch):
    import planning.compare.session as session

    built = []

    class CountedCell(session.Cell):
        def __init__(self, *args, **kwargs):
            built.append(args)
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(session, "Cell", CountedCell)
    settings = ComparisonSettings(trials=1, seed=2, time_limit=5.0, workers=1)
    seen = []
    done = compare_all_segments(["spline"], settings, tmp_path / "all", on_segment=lambda r: seen.append(r.segment), progress=False)
    assert len(built) == 1  # the cell is loaded once for every move
    assert seen == [1, 2, 3] and done.exit_status == 0 and not done.interrupted and done.not_run == []
    text = done.report.read_text()
    assert text.startswith("# plan-compare --segment all: 1 tasks per segment, seed 2, timing toppra")
    assert all(f"## Segment {s}" in text for s in (1, 2, 3)) and "interrupted" not in text
    assert all((tmp_path / "all" / f"segment-{s}" / "trials.json").is_file() for s in (1, 2, 3))


def test_the_report_of_an_interrupted_run_says_what_it_holds():
    outcomes = [SegmentOutcome(1, 130, None)]
    text = all_segments_report(outcomes, trials=5, seed=0, timing="toppra", interrupted=True, not_run=[2, 3])
    assert "**This run was interrupted**" in text
    assert "## Segment 1\n\nnot run (exit status 130)." in text
    assert "Segment(s) 2, 3: the run was interrupted before them." in text
