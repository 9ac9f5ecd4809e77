"""The general task model: a cell whose cell.yaml defines its own moves (here point-to-point
ones, no object carried or standing), through the sampler, the test sets and plan-compare."""

import re
import shutil

import numpy as np
import pytest

from planning.cell.config import DEFAULT_MODEL_DIR, load_cell_config
from planning.cell.model import Cell
from planning.cell.query import EMPTY_QUERY
from planning.errors import CellModelError, UnknownMoveError
from planning.tasks import TaskSampler, load_test_set

CELL_YAML = """
arm_model: ur5_claw.urdf
environment_model: textile_cell.sdf
tcp_frame: tcp
base_frame: base_link
home_deg: [150.0, -100.0, 35.0, -100.0, -90.0, 0.0]
configurations_deg:
  ready: [0.0, -90.0, 90.0, -90.0, -90.0, 0.0]
acceleration_limits: [4.0, 4.0, 4.0, 8.0, 8.0, 8.0]
tool_down_rpy_deg: [180.0, 0.0, 90.0]
spots:
  over_table: {low: [-0.55, -0.40, 0.35], high: [-0.40, -0.25, 0.45]}
moves:
  - name: home-to-ready
    start: {configuration: home}
    goal: {configuration: ready}
  - name: ready-to-table
    start: {configuration: ready}
    goal: {spot: over_table}
    teach_points: [[-0.45, -0.20, 0.45]]
"""


@pytest.fixture()
def point_to_point(tmp_path):
    d = tmp_path / "p2p"
    d.mkdir()
    for name in ("ur5_claw.urdf", "textile_cell.sdf"):
        shutil.copy(DEFAULT_MODEL_DIR / name, d / name)
    (d / "cell.yaml").write_text(CELL_YAML)
    return d


def test_a_cell_of_point_to_point_moves(point_to_point):
    config = load_cell_config(point_to_point)
    assert [m.name for m in config.moves] == ["home-to-ready", "ready-to-table"] and config.objects == {}
    assert config.move("ready-to-table").number == 2 and config.move("2").name == "ready-to-table"
    with pytest.raises(UnknownMoveError, match=r"1 \(home-to-ready\), 2 \(ready-to-table\)"):
        config.move(3)
    cell = Cell(point_to_point)
    tasks = TaskSampler(cell, 0).sample_many(2, 5)
    for t in tasks:
        assert t.segment == 2 and t.query(cell) == EMPTY_QUERY and t.spots.shape == (1, 3)
        assert config.spots["over_table"].contains(cell.tcp_position(t.goal_q), tol=1e-4)
        assert np.allclose(t.start_q, config.configurations["ready"])
    first = TaskSampler(cell, 0).sample(1)
    assert np.allclose(first.goal_q, config.configurations["ready"]) and first.goal_ik_calls == 0


@pytest.mark.slow  # seconds of planning or rollouts: make test runs it
def test_plan_compare_runs_a_point_to_point_cell(point_to_point, capsys):
    from planning.cli.compare import main as compare
    from planning.cli.tasks import main as make_tasks

    assert make_tasks(["--models", str(point_to_point), "--tasks", "3", "--no-progress"]) == 0
    assert len(load_test_set(1, cell=Cell(point_to_point))) == 3
    capsys.readouterr()
    argv = ["--models", str(point_to_point), "--planners", "rrtconnect,spline,hm-ddpg", "--trials", "3", "--workers", "1", "--no-progress"]
    assert compare([*argv, "--segment", "home-to-ready", "--out", str(point_to_point.parent / "a")]) == 0
    out = capsys.readouterr().out
    assert re.search(r"rrtconnect\s+100% \(3/3\)", out)
    assert "spline" in out and "has no teach points" in out  # not run, with the reason
    assert "no trained policy at" in out  # the learned planner: none for this cell yet
    assert compare([*argv, "--segment", "2", "--out", str(point_to_point.parent / "b")]) == 0
    assert re.search(r"spline\s+100% \(3/3\)", capsys.readouterr().out)


def test_moves_that_name_what_the_cell_lacks_are_refused(point_to_point):
    yml = point_to_point / "cell.yaml"
    yml.write_text(yml.read_text().replace("goal: {spot: over_table}", "goal: {spot: nowhere}"))
    with pytest.raises(CellModelError, match="names spot 'nowhere'; the spots are over_table"):
        load_cell_config(point_to_point)


def test_cell_yaml_names_every_move_field_it_refuses(point_to_point):
    yml = point_to_point / "cell.yaml"
    text = yml.read_text()
    for old, new, words in [
        ("goal: {configuration: ready}", "goal: {configuration: parked}", "names configuration 'parked'"),
        ("goal: {configuration: ready}", "goal: {configuration: ready, spot: over_table}", "must name a configuration, or a spot"),
        ("  - name: home-to-ready\n", "  - name: home-to-ready\n    carried: crate\n", "names object 'crate'"),
        ("  - name: ready-to-table", "  - name: home-to-ready", "move names must differ"),
    ]:
        yml.write_text(text.replace(old, new, 1))
        with pytest.raises(CellModelError, match=words):
            load_cell_config(point_to_point)


def test_the_environment_plays_a_point_to_point_move(point_to_point):
    from gymnasium.utils.env_checker import check_env

    from rl.env import CellEnv

    env = CellEnv(2, cell=Cell(point_to_point), max_steps=20)
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert obs.shape == (16,) and info["task_id"].endswith("-s2-0000")
