"""Any serial arm: the closed-form IK only where the kinematics match it (never refusing a
valid arm), the numeric IK's settings from cell.yaml, the viewer for any robot name."""

import shutil

import numpy as np
import pytest

from planning.cell.analytic_ik import ur5_tcp_offset
from planning.cell.config import DEFAULT_MODEL_DIR
from planning.cell.ik import NOMINAL_Q, nominal_configuration, solve_ik
from planning.cell.model import Cell
from planning.cell.query import EMPTY_QUERY
from planning.errors import CellModelError


@pytest.fixture()
def models(tmp_path):
    d = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, d, ignore=shutil.ignore_patterns("__pycache__", "policies", "regions", "test_sets"))
    return d


def test_a_ur5_with_a_narrow_joint_keeps_the_closed_form(models):
    urdf = models / "ur5_claw.urdf"
    text = urdf.read_text()
    last = text.rindex('<limit lower="-3.14159265" upper="3.14159265" effort="28"')
    urdf.write_text(text[:last] + text[last:].replace('lower="-3.14159265" upper="3.14159265"', 'lower="-2.0" upper="2.0"', 1))
    cell = Cell(models)
    assert cell.upper_limits[5] == pytest.approx(2.0)
    assert ur5_tcp_offset(cell) is not None  # the probes lie inside its limits: detected, not refused
    X = cell.tcp_pose([0.3, -1.2, 1.4, -1.6, -1.5, 0.2])
    res = solve_ik(cell, X, EMPTY_QUERY)
    assert res.success and res.solver_calls == 1 and all(abs(q[5]) <= 2.0 + 1e-9 for q in res.solutions)


def test_the_numeric_ik_takes_its_settings_from_cell_yaml(models, cell):
    assert np.array_equal(nominal_configuration(cell), NOMINAL_Q)  # a UR5 without ik settings
    yml = models / "cell.yaml"
    yml.write_text(yml.read_text() + "\nik: {nominal_deg: [10, -80, 80, -90, -90, 0], seeds: 3, seed_spread: 0.3}\n")
    mine = Cell(models)
    assert np.allclose(nominal_configuration(mine), np.radians([10, -80, 80, -90, -90, 0]))
    assert (mine.config.ik_seeds, mine.config.ik_seed_spread) == (3, 0.3)
    X = mine.tcp_pose(mine.home)
    far = X.translation() + [5.0, 0.0, 0.0]  # out of reach: every guess is tried
    from pydrake.math import RigidTransform

    res = solve_ik(mine, RigidTransform(X.rotation(), far), EMPTY_QUERY, method="numeric")
    assert not res.success and res.solver_calls == 3
    yml.write_text(yml.read_text().replace("seeds: 3", "seeds: 0"))
    with pytest.raises(CellModelError, match="ik.seeds"):
        Cell(models)


def test_the_viewer_draws_an_arm_of_any_name(models):
    from pydrake.geometry import Rgba

    from planning.cell.viz import draw_ghost, start_meshcat

    urdf = models / "ur5_claw.urdf"
    urdf.write_text(urdf.read_text().replace('<robot name="ur5_claw"', '<robot name="my_arm"', 1))
    meshcat = start_meshcat(port=0)
    cell = Cell(models, meshcat=meshcat)
    draw_ghost(cell, meshcat, "ghost", cell.home, Rgba(1, 0, 0, 0.5))
    assert meshcat.HasPath("ghost")
