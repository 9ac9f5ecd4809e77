"""Closed-form UR5 IK against Drake's numeric IK, on the real cell."""

import shutil

import numpy as np
import pytest

from planning.cell.analytic_ik import ur5_ik_branches, ur5_tcp_offset
from planning.cell.config import DEFAULT_MODEL_DIR
from planning.cell.ik import solve_ik
from planning.cell.model import Cell
from planning.cell.query import EMPTY_QUERY as NONE


def _same_angles(a: np.ndarray, b: np.ndarray, atol: float = 1e-4) -> bool:
    d = np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b))))  # difference modulo whole turns
    return bool(np.all(np.abs(d) < atol))


def test_shipped_arm_is_a_ur5_with_the_claws_offset(cell):
    offset = ur5_tcp_offset(cell)
    assert offset is not None
    assert np.allclose(offset[:3, 3], [0.0, 0.0, 0.13], atol=1e-9) and np.allclose(offset[:3, :3], np.eye(3), atol=1e-9)


@pytest.mark.parametrize("n", [30, pytest.param(200, marks=pytest.mark.slow)])
def test_analytic_and_numeric_ik_agree_on_random_poses(cell, n):
    rng = np.random.default_rng(7)
    poses = 0
    while poses < n:
        q = rng.uniform(cell.lower_limits, cell.upper_limits)
        if cell.in_collision(q, NONE):
            continue
        X = cell.tcp_pose(q)
        branches = ur5_ik_branches(cell, X, q)
        assert branches, q
        for s in branches:  # every branch reaches the pose
            assert np.linalg.norm(cell.tcp_pose(s).translation() - X.translation()) < 1e-6
            assert np.allclose(cell.tcp_pose(s).rotation().matrix(), X.rotation().matrix(), atol=1e-6)
            assert np.all(s >= cell.lower_limits) and np.all(s <= cell.upper_limits)
        assert any(_same_angles(s, q) for s in branches)  # the configuration we started from is one of them
        numeric = solve_ik(cell, X, NONE, rng=poses, num_seeds=4, method="numeric")
        if numeric.success:  # its branch is found analytically
            assert any(_same_angles(s, numeric.q, atol=2e-3) for s in branches), (
                numeric.q,
                branches,
            )  # numeric: within its 1e-5 m, 1e-4 rad tolerances
        analytic = solve_ik(cell, X, NONE, method="analytic")
        assert analytic.success and analytic.solver_calls == 1
        assert np.linalg.norm(cell.tcp_pose(analytic.q).translation() - X.translation()) < 1e-6
        poses += 1


def test_solve_ik_picks_the_closed_form_for_a_ur5_and_numeric_otherwise(cell, tmp_path):
    X = cell.tcp_pose([0.3, -1.2, 1.4, -1.6, -1.5, 0.2])
    assert solve_ik(cell, X, NONE).solver_calls == 1  # auto: the closed form
    models = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, models, ignore=shutil.ignore_patterns("policies", "test_sets"))
    urdf = models / "ur5_claw.urdf"
    urdf.write_text(urdf.read_text().replace('<origin xyz="-0.425 0 0" rpy="0 0 0"/>', '<origin xyz="-0.45 0 0" rpy="0 0 0"/>'))
    longer = Cell(models)  # an upper arm 25 mm longer: not a UR5
    assert ur5_tcp_offset(longer) is None
    X_longer = longer.tcp_pose([0.3, -1.2, 1.4, -1.6, -1.5, 0.2])
    res = solve_ik(longer, X_longer, NONE, rng=0)  # auto: numeric
    assert res.success and np.linalg.norm(longer.tcp_pose(res.q).translation() - X_longer.translation()) < 1e-5
    with pytest.raises(ValueError, match="UR5"):
        solve_ik(longer, X, NONE, method="analytic")
    with pytest.raises(ValueError, match="unknown IK method"):
        solve_ik(cell, X, NONE, method="closed")
