"""A 7-joint arm through the toolkit: its environment (17 observations, 7 actions) passes
gymnasium's checker, a policy trained in its cell is rolled out by plan-compare and tested by
rl-eval, noise test included. The cell is a copy of the shipped machine-tending cell's models
and cell.yaml (the KUKA LBR iiwa 14's published kinematics with primitive collision geometry),
without its test sets and policies."""

import shutil

import pytest

from planning.cell.config import SHIPPED_CELLS
from planning.cell.model import Cell


@pytest.fixture()
def seven(tmp_path):
    d = tmp_path / "seven"
    d.mkdir()
    for f in SHIPPED_CELLS["machine-tending"].iterdir():
        if f.is_file():
            shutil.copy(f, d / f.name)
    return d


def test_a_seven_joint_environment_passes_the_checker(seven):
    from gymnasium.utils.env_checker import check_env

    from rl.env import CellEnv

    cell = Cell(seven)
    assert cell.num_joints == 7
    env = CellEnv(1, cell=cell, max_steps=15)
    assert env.observation_space.shape == (17,) and env.action_space.shape == (7,)
    check_env(env, skip_render_check=True)


@pytest.mark.training  # trains a policy (seconds) and rolls it out
def test_a_seven_joint_policy_is_trained_rolled_out_and_tested(seven, capsys):
    from planning.cli.compare import main as compare
    from planning.cli.tasks import main as make_tasks
    from rl.cli.eval import main as evaluate
    from rl.cli.train import main as train

    assert make_tasks(["--models", str(seven), "--segment", "1", "--tasks", "3", "--no-progress"]) == 0
    stem = seven / "policies" / "hm-ddpg-segment1"
    assert (
        train(
            [
                "--models",
                str(seven),
                "--segment",
                "1",
                "--episodes",
                "2",
                "--max-steps",
                "15",
                "--validation-tasks",
                "0",
                "--eval-episodes",
                "0",
                "--out",
                str(seven.parent / "train"),
                "--export",
                str(stem),
                "--no-progress",
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert (
        evaluate(["--policy", str(stem), "--episodes", "3", "--noise-test", "--noise-episodes", "2", "--max-steps", "15", "--no-progress"])
        == 0
    )
    out = capsys.readouterr().out
    assert all(noise in out for noise in ("none", "ou", "ou-large", "gaussian"))
    assert (
        compare(
            [
                "--models",
                str(seven),
                "--segment",
                "1",
                "--planners",
                "rrtconnect,hm-ddpg",
                "--trials",
                "2",
                "--workers",
                "1",
                "--no-progress",
                "--out",
                str(seven.parent / "run"),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "not run" not in out and "hm-ddpg" in out and "rrtconnect" in out
