"""Artifacts bound to their cell: the fingerprint, and the refusals of test sets, regions and
policies made for another cell (an edited copy of the shipped cell, one obstacle moved)."""

import json
import shutil

import numpy as np
import pytest

from planning.cell.config import DEFAULT_MODEL_DIR, load_cell_config
from planning.cell.fingerprint import StaleArtifactError, artifact_status, cell_fingerprint
from planning.cell.model import Cell
from planning.tasks import load_test_set

SMALL_OBSTACLE = "<pose>-0.76 -0.62 0.06 0 0 0</pose>"


@pytest.fixture()
def edited(tmp_path):
    """The shipped cell folder, its small obstacle moved 5 cm: its artifacts are the shipped cell's."""
    d = tmp_path / "edited"
    shutil.copytree(DEFAULT_MODEL_DIR, d, ignore=shutil.ignore_patterns("__pycache__", "__init__.py"))
    sdf = d / "textile_cell.sdf"
    assert SMALL_OBSTACLE in sdf.read_text()
    sdf.write_text(sdf.read_text().replace(SMALL_OBSTACLE, "<pose>-0.71 -0.62 0.06 0 0 0</pose>"))
    return d


def test_the_fingerprint_is_of_the_content_not_of_its_writing(tmp_path, edited):
    shipped = cell_fingerprint(load_cell_config())
    same = tmp_path / "same"
    shutil.copytree(DEFAULT_MODEL_DIR, same, ignore=shutil.ignore_patterns("__pycache__"))
    sdf, yml = same / "textile_cell.sdf", same / "cell.yaml"
    sdf.write_text(sdf.read_text().replace("<model ", "<!-- a comment -->\n    <model ", 1).replace("</link>", "</link>\n\n", 2))
    yml.write_text("# a comment\n" + yml.read_text().replace("planning_margin: 0.01", "planning_margin: 0.02"))
    assert cell_fingerprint(load_cell_config(same)) == shipped  # comments, blank lines, a planner's margin
    assert cell_fingerprint(load_cell_config(edited)) != shipped  # an obstacle moved
    yml.write_text(yml.read_text().replace("approach_height_b: 0.05", "approach_height_b: 0.06"))
    assert cell_fingerprint(load_cell_config(same)) != shipped  # a task definition changed
    assert {found for _, found in artifact_status(DEFAULT_MODEL_DIR)} == {shipped}  # every shipped artifact is stamped


def test_an_edited_cell_refuses_the_old_test_set_until_it_is_remade(edited, capsys):
    from planning.cli.compare import main as compare
    from planning.cli.tasks import main as make_tasks

    new = Cell(edited).fingerprint
    argv = [
        "--models",
        str(edited),
        "--segment",
        "2",
        "--planners",
        "rrtconnect,hm-ddpg,gcs",
        "--trials",
        "2",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        str(edited.parent / "run"),
    ]
    assert compare(argv) == 2
    err = capsys.readouterr().err
    assert "test_sets/segment_2.json" in err and new in err and cell_fingerprint(load_cell_config()) in err
    assert f"cell-tasks --models {edited} --segment 2" in err
    assert make_tasks(["--models", str(edited), "--segment", "2", "--tasks", "4", "--no-progress"]) == 0
    capsys.readouterr()
    assert len(load_test_set(2, cell=Cell(edited))) == 4
    assert compare(argv) == 0
    out = capsys.readouterr().out
    assert "hm-ddpg" in out and "policy made for another cell" in out and "region file was made for another cell" in out
    meta = json.loads((edited.parent / "run" / "trials.json").read_text())["meta"]
    assert meta["cell_fingerprint"] == new and meta["models"] == str(edited)


def test_stale_regions_and_policies_are_refused_by_their_commands(edited, capsys):
    from planning.cli.regions import main as regions
    from planning.cli.tasks import main as make_tasks
    from rl.cli.eval import main as evaluate

    assert regions(["--models", str(edited), "--segment", "2", "--audit", "1"]) == 2
    err = capsys.readouterr().err
    assert "regions/segment_2.yaml" in err and "made for another cell" in err and f"cell-regions --models {edited} --segment 2" in err
    assert make_tasks(["--models", str(edited), "--segment", "2", "--tasks", "3", "--no-progress"]) == 0
    code = evaluate(
        ["--policy", str(edited / "policies" / "hm-ddpg-segment2"), "--models", str(edited), "--episodes", "3", "--no-progress"]
    )
    err = capsys.readouterr().err
    assert code == 2 and "policies/hm-ddpg-segment2.pt" in err and "made for another cell" in err and "rl-train --models" in err


def test_training_and_sweeps_refuse_a_stale_test_set(edited, tmp_path, capsys):
    from rl.cli.sweep import main as sweep
    from rl.cli.train import main as train

    assert train(["--models", str(edited), "--segment", "2", "--episodes", "1", "--out", str(tmp_path / "t"), "--no-progress"]) == 2
    assert "test set was made for another cell" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()
    code = sweep(
        [
            "--models",
            str(edited),
            "--algos",
            "ddpg",
            "--segments",
            "2",
            "--seeds",
            "0",
            "--episodes",
            "1",
            "--no-ray",
            "--out",
            str(tmp_path / "s"),
        ]
    )
    assert code == 2 and "test set was made for another cell" in capsys.readouterr().err


def test_an_unstamped_artifact_is_refused_and_can_be_stamped(tmp_path, capsys):
    from planning.cli.fingerprint import main as fingerprint

    models = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, models, ignore=shutil.ignore_patterns("__pycache__", "policies", "regions"))
    path = models / "test_sets" / "segment_3.json"
    doc = json.loads(path.read_text())
    del doc["meta"]["cell_fingerprint"]
    path.write_text(json.dumps(doc, indent=1))
    cell = Cell(models)
    with pytest.raises(StaleArtifactError, match="made before cells had fingerprints.*--stamp"):
        load_test_set(3, cell=cell)
    assert fingerprint(["--models", str(models)]) == 1
    assert "segment_3.json: no fingerprint" in capsys.readouterr().out
    assert fingerprint(["--models", str(models), "--stamp"]) == 0
    assert [t.to_dict() for t in load_test_set(3, cell=cell)] == [t.to_dict() for t in load_test_set(3)]  # the same tasks


def test_a_policy_of_another_size_is_not_run(cell, tmp_path):
    """A policy whose observation or action size is not the cell's environment's is listed as
    not run with both sizes, before any trial (a 7-joint arm's 17 observations, here)."""
    import torch

    from planning.compare import run_comparison
    from planning.planners import register_planner
    from rl.checkpoint import save_tensors

    folder = tmp_path / "policies"
    folder.mkdir()
    rng = np.random.default_rng(0)
    shapes = [[8, 17], [7, 8]]
    tensors = {}
    for i, (rows, cols) in enumerate(shapes):
        tensors[f"layer{i}.weight"] = torch.tensor(rng.standard_normal((rows, cols)), dtype=torch.float32)
        tensors[f"layer{i}.bias"] = torch.zeros(rows)
    save_tensors(tensors, folder / "wide-segment2.pt")
    meta = {
        "format": "textile-cell-policy/1",
        "layers": 2,
        "shapes": shapes,
        "hidden_activation": "relu",
        "output": "tanh",
        "observation_dim": 17,
        "action_dim": 7,
        "action_scale_rad": float(np.radians(1.5)),
        "provenance": {"segment": 2, "cell_fingerprint": cell.fingerprint},
    }
    (folder / "wide-segment2.json").write_text(json.dumps(meta))
    register_planner("tmp-wide", "rl.planner:PolicyPlanner", policy="wide", directory=str(folder))
    comparison = run_comparison(cell, ["tmp-wide", "spline"], segment=2, trials=1, seed=0, time_limit=1.0, simplify=True, progress=False)
    why = comparison.unavailable["tmp-wide"]
    assert "takes 17 observations and gives 7 actions" in why and "has 16 and 6 (6 joints)" in why
    assert [r.planner for r in comparison.records] == ["spline"]


@pytest.mark.training  # trains (a few seconds)
def test_a_policy_trained_in_the_edited_cell_gets_its_row(edited, capsys):
    """The edited cell's own test set, a policy trained there (a tiny budget), and the learned
    row is run, no longer 'made for another cell'."""
    from planning.cli.compare import main as compare
    from planning.cli.tasks import main as make_tasks
    from rl.cli.train import main as train

    assert make_tasks(["--models", str(edited), "--segment", "2", "--tasks", "4", "--no-progress"]) == 0
    stem = edited / "policies" / "hm-ddpg-segment2"
    assert (
        train(
            [
                "--models",
                str(edited),
                "--segment",
                "2",
                "--episodes",
                "2",
                "--max-steps",
                "20",
                "--validation-tasks",
                "0",
                "--eval-episodes",
                "0",
                "--out",
                str(edited.parent / "train"),
                "--export",
                str(stem),
                "--no-progress",
            ]
        )
        == 0
    )
    provenance = json.loads(stem.with_suffix(".json").read_text())["provenance"]
    assert provenance["cell_fingerprint"] == Cell(edited).fingerprint and provenance["models"] == str(edited.resolve())
    capsys.readouterr()
    assert (
        compare(
            [
                "--models",
                str(edited),
                "--segment",
                "2",
                "--planners",
                "hm-ddpg,rrtconnect",
                "--trials",
                "2",
                "--workers",
                "1",
                "--no-progress",
                "--out",
                str(edited.parent / "run"),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "not run" not in out and "hm-ddpg " in out


@pytest.mark.training  # trains (a few seconds)
def test_a_training_is_not_resumed_in_a_changed_cell(edited, tmp_path, capsys):
    from planning.cli.tasks import main as make_tasks
    from rl.cli.train import main as train

    assert make_tasks(["--models", str(edited), "--segment", "2", "--tasks", "3", "--no-progress"]) == 0
    run = [
        "--models",
        str(edited),
        "--segment",
        "2",
        "--max-steps",
        "20",
        "--validation-tasks",
        "0",
        "--eval-episodes",
        "0",
        "--checkpoint-every",
        "1",
        "--out",
        str(tmp_path / "run"),
        "--no-progress",
    ]
    assert train([*run, "--episodes", "2"]) == 0
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["cell_fingerprint"] == Cell(edited).fingerprint
    sdf = edited / "textile_cell.sdf"
    sdf.write_text(sdf.read_text().replace("<pose>-0.71 -0.62 0.06 0 0 0</pose>", "<pose>-0.66 -0.62 0.06 0 0 0</pose>"))
    capsys.readouterr()
    assert train([*run, "--episodes", "3", "--resume"]) == 2
    assert "the cell changed since this run began" in capsys.readouterr().err
