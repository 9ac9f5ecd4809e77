"""Bad input gets an error that says what was wrong and what was expected."""

import shutil

import numpy as np
import pytest
from helpers_cli import edit_file

from planning.cell.config import DEFAULT_MODEL_DIR
from planning.cell.model import Cell
from planning.errors import CellModelError, ConfigurationError, UnknownMoveError


@pytest.mark.parametrize(
    "q, words",
    [
        (np.zeros(5), "6 joint angles"),
        ([0, 0, np.nan, 0, 0, 0], "finite"),
        ([0, 0, 0, 4.0, 0, 0], "wrist_1_joint"),
    ],
)
def test_bad_configurations(cell, q, words):
    from planning.cell.query import EMPTY_QUERY

    for query in (lambda q: cell.in_collision(q, EMPTY_QUERY), cell.tcp_pose, lambda q: cell.clearance(q, EMPTY_QUERY)):
        with pytest.raises(ConfigurationError, match=words):
            query(q)


@pytest.mark.parametrize(
    "bad, words",
    [
        (np.zeros(5), r"qs\[2\] must hold 6 joint angles"),
        ([0, 0, np.nan, 0, 0, 0], r"qs\[2\] must be finite"),
        ([0, 0, 0, 4.0, 0, 0], r"qs\[2\]\[3\] \(wrist_1_joint\)"),
    ],
)
def test_a_bad_configuration_in_a_batch_is_named_by_its_row(cell, bad, words):
    from planning.cell.query import EMPTY_QUERY

    batch = [cell.home, cell.home, np.asarray(bad, dtype=float), cell.home]
    with pytest.raises(ConfigurationError, match=words):
        cell.in_collision_batch(batch, EMPTY_QUERY)
    assert cell.in_collision_batch([], EMPTY_QUERY).shape == (0,)
    assert not cell.in_collision_batch(np.array([cell.home, cell.home]), EMPTY_QUERY).any()


def test_unknown_segment_lists_the_cells_moves(cell):
    with pytest.raises(UnknownMoveError, match=r"1 \(A-to-B\), 2 \(B-to-C\), 3 \(C-to-A\)"):
        cell.config.move(4)
    with pytest.raises(UnknownMoveError):
        cell.config.move("two")
    assert cell.config.move("2").number == 2
    assert cell.config.move("B-to-C").number == 2


@pytest.fixture()
def model_copy(tmp_path):
    d = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, d, ignore=shutil.ignore_patterns("test_sets", "policies"))
    return d


def test_missing_folder_or_file(tmp_path, model_copy):
    with pytest.raises(CellModelError, match="cell data file not found"):
        Cell(tmp_path / "nowhere")
    (model_copy / "textile_cell.sdf").unlink()
    with pytest.raises(CellModelError, match="does not exist"):
        Cell(model_copy)


def test_malformed_files(model_copy):
    (model_copy / "ur5_claw.urdf").write_text("<robot name='x'><link name='a'>")
    with pytest.raises(CellModelError, match="could not load"):
        Cell(model_copy)


def test_malformed_yaml(model_copy):
    (model_copy / "cell.yaml").write_text("home_deg: [1, 2\n")
    with pytest.raises(CellModelError, match="not valid YAML"):
        Cell(model_copy)
    (model_copy / "cell.yaml").write_text(
        (DEFAULT_MODEL_DIR / "cell.yaml").read_text().replace("home_deg: [150.0, -100.0, 35.0, -100.0, -90.0, 0.0]", "home_deg: [1, 2]")
    )
    with pytest.raises(CellModelError, match="'home_deg' must be a list of 6"):
        Cell(model_copy)


# --------------------------------------------------------------------------- bad input and faults


def test_arguments_that_would_abort_drake_raise_instead(cell, tmp_path):
    from pydrake.math import RigidTransform

    from planning.cell.ik import solve_ik
    from planning.cell.query import EMPTY_QUERY

    with pytest.raises(ValueError, match="influence_distance must be a positive"):
        cell.clearance(cell.home, EMPTY_QUERY, influence_distance=-1)
    with pytest.raises(ValueError, match="X_WT must be finite"):
        solve_ik(cell, RigidTransform(np.array([np.nan, 0.1, 0.2])), EMPTY_QUERY)
    models = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, models, ignore=shutil.ignore_patterns("policies"))
    urdf = models / "ur5_claw.urdf"
    urdf.write_text(urdf.read_text().replace('lower="-3.14159265" upper="3.14159265"', 'lower="3.1" upper="-3.1"', 1))
    with pytest.raises(CellModelError, match="lower limit 3.1 > upper limit -3.1"):
        Cell(models)


@pytest.mark.parametrize(
    "file, old, new, words",
    [
        ("cell.yaml", "acceleration_limits: [4.0,", "acceleration_limits: [0.0,", "acceleration limit 0.0"),
        ("ur5_claw.urdf", 'velocity="3.14159265"', 'velocity="-1"', "velocity limit -1;"),
        ("cell.yaml", "home_deg: [150.0,", "home_deg: [200.0,", "home pose is unusable"),
        ("cell.yaml", "home_deg: [150.0, -100.0, 35.0", "home_deg: [150.0, -80.0, 35.0", "is in collision"),
    ],
)
def test_unusable_models_are_rejected(models_without_policies, file, old, new, words):
    edit_file(models_without_policies / file, old, new)
    with pytest.raises(CellModelError, match=words):
        Cell(models_without_policies)
