"""A resumed comparison is evidence for one cell only: a resume after the cell was edited, its
test set remade or its planning margin changed is refused (interrupted and finished runs, both
shipped cells), and every record names the cell it ran in."""

import json
import shutil
from pathlib import Path

import pytest

from planning.cell.config import SHIPPED_CELLS
from planning.cli.compare import main
from planning.cli.tasks import main as cell_tasks
from planning.compare import load_records
from planning.compare.session import RUN_FILE
from planning.compare.writers import PARTIAL_JSONL

#: For each shipped cell: its scene file and one obstacle's pose there, moved 2 cm along x.
EDITS = {
    "textile": ("textile_cell.sdf", "<pose>-0.50 -0.05 0.125 0 0 0</pose>", "<pose>-0.52 -0.05 0.125 0 0 0</pose>"),
    "machine-tending": ("machine_tending.sdf", "<pose>0.35 0.86 0.50 0 0 0</pose>", "<pose>0.37 0.86 0.50 0 0 0</pose>"),
}


def _run(models: Path, out: Path, *extra: str) -> int:
    return main(
        [
            "--models",
            str(models),
            "--segment",
            "2",
            "--planners",
            "rrtconnect",
            "--trials",
            "3",
            "--seed",
            "5",
            "--workers",
            "1",
            "--no-progress",
            "--out",
            str(out),
            *extra,
        ]
    )


@pytest.fixture(scope="module")
def made_runs(tmp_path_factory):
    """For each shipped cell, once per module: a copy of the cell (no policies) and a finished
    3-trial run made in it."""
    made: dict[str, tuple[Path, Path]] = {}

    def make(name: str) -> tuple[Path, Path]:
        if name not in made:
            base = tmp_path_factory.mktemp(name)
            models, out = base / "cell", base / "run"
            shutil.copytree(SHIPPED_CELLS[name], models, ignore=shutil.ignore_patterns("policies", "machine_tending"))
            assert _run(models, out) == 0
            made[name] = models, out
        return made[name]

    return make


@pytest.fixture(params=list(EDITS))
def finished(request, tmp_path, made_runs):
    """A test's own copy of a cell and of the finished run made in it (its ``run.json`` naming
    the copy's folder, as a run made there would)."""
    models, out = tmp_path / "cell", tmp_path / "run"
    made_models, made_out = made_runs(request.param)
    shutil.copytree(made_models, models)
    shutil.copytree(made_out, out)
    spec = json.loads((out / RUN_FILE).read_text())
    assert spec["models"] == str(made_models)
    (out / RUN_FILE).write_text(json.dumps(spec | {"models": str(models)}, indent=1))
    return request.param, models, out


def _interrupt(out: Path) -> None:
    """Leave ``out`` as a killed run leaves it: the streamed records of its first two trials."""
    _, records = load_records(out / "trials.json")
    lines = [json.dumps(r) for r in json.loads((out / "trials.json").read_text())["records"][:2]]
    assert len(records) == 3
    for name in ("trials.json", "trials.csv", "benchmark.db"):
        (out / name).unlink()
    (out / PARTIAL_JSONL).write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("state", ["finished", "interrupted"])
def test_a_resume_after_the_cell_was_edited_and_its_test_set_remade_is_refused(finished, state, capsys):
    name, models, out = finished
    meta, records = load_records(out / "trials.json")
    spec = json.loads((out / RUN_FILE).read_text())
    before = spec["cell_fingerprint"]
    assert before and meta["cell_fingerprint"] == before and all(r.cell_fingerprint == before for r in records)
    assert spec["test_sets"]["2"] and spec["planning_margin"] == 0.01
    if state == "interrupted":
        _interrupt(out)
    kept = {p.name: p.read_bytes() for p in out.iterdir()}
    scene, old, new = EDITS[name]
    text = (models / scene).read_text()
    assert old in text
    (models / scene).write_text(text.replace(old, new, 1))
    capsys.readouterr()
    assert _run(models, out, "--resume", str(out)) == 2  # before the test set is remade
    err = capsys.readouterr().err
    assert f"made in the cell with fingerprint {before}" in err and "it was edited since the run began" in err
    assert cell_tasks(["--models", str(models), "--segment", "2", "--tasks", "12", "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["--resume", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert before in err and "edited since the run began" in err and "start a new run" in err
    after = json.loads((models / "test_sets" / "segment_2.json").read_text())["meta"]["cell_fingerprint"]
    assert after != before and after in err  # both fingerprints named
    assert {p.name: p.read_bytes() for p in out.iterdir()} == kept  # nothing re-stamped, nothing lost


def test_a_resume_on_a_remade_test_set_or_another_margin_is_refused(finished, capsys):
    _, models, out = finished
    kept = (out / "trials.json").read_bytes()
    yml = models / "cell.yaml"
    text = yml.read_text()
    yml.write_text(text.replace("planning_margin: 0.01", "planning_margin: 0.02", 1))
    capsys.readouterr()
    assert main(["--resume", str(out), "--no-progress"]) == 2  # the margin is no part of the fingerprint, but of the run
    assert "planning_margin: 0.01 != 0.02" in capsys.readouterr().err
    yml.write_text(text + "planning_self_margin: 0.001\n")
    assert main(["--resume", str(out), "--no-progress"]) == 2
    assert "planning_self_margin: 0.0 != 0.001" in capsys.readouterr().err
    yml.write_text(text)
    assert cell_tasks(["--models", str(models), "--segment", "2", "--tasks", "12", "--no-progress"]) == 0  # same cell, other tasks
    capsys.readouterr()
    assert main(["--resume", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "other test sets than the cell's now" in err and "segment 2:" in err
    assert (out / "trials.json").read_bytes() == kept


def test_a_run_from_before_fingerprints_is_not_resumed(finished, capsys):
    _, models, out = finished
    spec = json.loads((out / RUN_FILE).read_text())
    del spec["cell_fingerprint"]
    (out / RUN_FILE).write_text(json.dumps(spec))
    capsys.readouterr()
    assert main(["--resume", str(out), "--no-progress"]) == 2
    assert "before runs stored the fingerprint of their cell" in capsys.readouterr().err
