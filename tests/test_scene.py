"""The scene in the observation (rl.scene) on an imported problem set: its objects' poses and
sizes, constant in an episode, checked by Gymnasium's and SB3's env checkers."""

import dataclasses

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from planning.cell.model import Cell
from planning.cell.query import ObjectPose
from planning.tasks import load_test_set
from rl.env import CellEnv
from rl.scene import FEATURES_PER_OBJECT, SceneLayout

#: Eq. 11's part of a 7-joint arm's observation: TCP (3), joints (7), offset (6), done (1).
EQ11 = 17


@pytest.fixture(scope="module")
def panda(mbm_panda) -> Cell:
    return Cell(mbm_panda)


def test_a_problem_sets_observation_holds_each_objects_pose_and_size(panda):
    env = CellEnv(1, cell=panda, task_source="test", max_steps=5)
    tasks = load_test_set(1, cell=panda)
    names = sorted(o.name for o in tasks[0].obstacles)
    assert env.scene.names == tuple(names) and len(names) == 12
    assert env.observation_space.shape == (EQ11 + FEATURES_PER_OBJECT * len(names),)
    obs, _ = env.reset(options={"task": tasks[0]})
    can = next(o for o in tasks[0].obstacles if o.name == "Can1")
    i = EQ11 + FEATURES_PER_OBJECT * names.index("Can1")
    X = can.X_WO.matrix()
    np.testing.assert_allclose(obs[i : i + 3], X[:3, 3], atol=1e-6)  # its centre in W
    np.testing.assert_allclose(obs[i + 3 : i + 9], X[:3, :2].T.ravel(), atol=1e-6)  # two columns of R_WO
    np.testing.assert_allclose(obs[i + 9 : i + 12], [0.03, 0.03, 0.5 * can.shape.size[1]], atol=1e-6)  # radius, radius, half length
    # Constant in the episode: a step changes the arm's part only.
    after, *_ = env.step(np.zeros(panda.num_joints, dtype=np.float32))
    np.testing.assert_array_equal(after[EQ11:], obs[EQ11:])


def test_moving_one_object_changes_its_part_of_the_observation_alone(panda):
    env = CellEnv(1, cell=panda, task_source="test", max_steps=5)
    task = load_test_set(1, cell=panda)[0]
    moved = [
        dataclasses.replace(o, X_WO=ObjectPose((o.X_WO.xyz[0] + 0.05, *o.X_WO.xyz[1:]), (0.0, 0.0, 0.3))) if o.name == "Cube" else o
        for o in task.obstacles
    ]
    a, _ = env.reset(options={"task": task})
    b, _ = env.reset(options={"task": dataclasses.replace(task, obstacles=tuple(moved))})
    i = EQ11 + FEATURES_PER_OBJECT * env.scene.names.index("Cube")
    changed = np.flatnonzero(~np.isclose(a, b))
    assert changed.min() >= i and changed.max() < i + FEATURES_PER_OBJECT
    assert b[i] == pytest.approx(a[i] + 0.05)
    np.testing.assert_allclose(b[i + 3 : i + 5], [np.cos(0.3), np.sin(0.3)], atol=1e-6)  # R_WO's first column, yawed


def test_the_env_with_a_scene_passes_the_checkers(panda):
    env = CellEnv(1, cell=panda, task_source="test", max_steps=10)
    check_env(env, skip_render_check=True)
    sb3_check_env(env)


def test_a_task_with_other_objects_is_refused_by_name(panda):
    env = CellEnv(1, cell=panda, task_source="test", max_steps=5)
    task = load_test_set(1, cell=panda)[0]
    fewer = dataclasses.replace(task, obstacles=tuple(o for o in task.obstacles if o.name != "Can1"))
    with pytest.raises(ValueError, match=r"missing \['Can1'\]"):
        env.reset(options={"task": fewer})


def test_the_shipped_cells_observation_is_eq11_alone(cell):
    env = CellEnv(2, cell=cell, max_steps=5)
    assert env.scene == SceneLayout() and env.observation_space.shape == (16,)


@pytest.mark.training  # trains
def test_hm_ddpg_trains_on_drawn_scenes_and_its_policy_sees_the_scene(mbm_panda, tmp_path):
    """A small HM-DDPG run on the imported table_pick end to end on the CPU, its tasks drawn from
    the set's scenario (tests/test_scenarios.py), its network fed the scene's 144 floats."""
    from rl.algorithms import Hyperparameters
    from rl.policy import export_policy, load_policy
    from rl.training import TrainConfig, train

    config = TrainConfig(
        segment=1,
        algo="hm-ddpg",
        episodes=3,
        max_steps=20,
        seed=3,
        checkpoint_every=2,
        models=str(mbm_panda),
        hp=Hyperparameters(learning_starts=20, net_arch=[32, 32], saturation_episode=2),
    )
    out = tmp_path / "run"
    result = train(config, out, progress=False)
    assert result.episodes == 3
    stem = tmp_path / "policy"
    export_policy(result.model, stem, {"command": "test", "seed": 3})
    net = load_policy(stem)
    assert net.obs_dim == EQ11 + FEATURES_PER_OBJECT * 12
    assert len((out / "episodes.csv").read_text().splitlines()) == 1 + 3
