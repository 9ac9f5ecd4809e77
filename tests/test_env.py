"""The Gymnasium environment on the real cell."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from planning.cell.poses import pose_error
from planning.route import JointRoute
from planning.tasks import ORIENTATION_TOLERANCE, POSITION_TOLERANCE, load_test_set
from rl.env import MAX_JOINT_STEP, CellEnv, RewardWeights, compute_reward


@pytest.fixture()
def env(cell):
    return CellEnv(2, cell=cell, max_steps=50)


@pytest.mark.parametrize("segment", [1, 2, 3])
def test_checkers_pass(cell, segment):
    e = CellEnv(segment, cell=cell, max_steps=20)
    check_env(e, skip_render_check=True)
    sb3_check_env(e)


def test_registered_ids():
    for s in (1, 2, 3):
        e = gym.make(f"Cell-Move{s}-v0", max_steps=5)
        obs, _ = e.reset(seed=0)
        assert obs.shape == (16,)
        e.close()


def test_observation_layout_matches_eq_11(env, cell):
    obs, info = env.reset(seed=3)
    X = cell.tcp_pose(env.q)
    np.testing.assert_allclose(obs[:3], X.translation(), atol=1e-6)
    np.testing.assert_allclose(obs[3:9], env.q, atol=1e-6)
    np.testing.assert_allclose(obs[9:12], env.task.goal_pose.translation() - X.translation(), atol=1e-6)
    assert obs[15] == 0.0 and not info["success"]


def test_reset_is_deterministic(env):
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_action_is_a_clipped_joint_increment(env):
    env.reset(seed=1)
    q0 = env.q.copy()
    env.step(np.array([1.0, -1.0, 0.5, 0.0, 0.0, 0.0], dtype=np.float32))
    np.testing.assert_allclose(env.q - q0, [MAX_JOINT_STEP, -MAX_JOINT_STEP, 0.5 * MAX_JOINT_STEP, 0, 0, 0], atol=1e-12)
    q1 = env.q.copy()
    env.step(np.full(6, 7.0))  # out-of-range actions are clipped to +-1
    np.testing.assert_allclose(env.q - q1, MAX_JOINT_STEP, atol=1e-12)


@pytest.mark.parametrize("bad", [np.zeros(5), np.array([0, 0, np.nan, 0, 0, 0])])
def test_bad_actions_raise(env, bad):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must"):
        env.step(bad)


def test_truncation_at_the_step_limit(cell):
    e = CellEnv(2, cell=cell, max_steps=3)
    e.reset(seed=0)
    out = [e.step(np.zeros(6)) for _ in range(3)]
    assert [o[3] for o in out] == [False, False, True] and not any(o[2] for o in out)


def test_collision_terminates_with_the_penalty(cell):
    e = CellEnv(2, cell=cell, max_steps=400)
    e.reset(seed=0)
    # Shoulder lift down drives the held bobbin into the table.
    for _ in range(400):
        obs, r, terminated, truncated, info = e.step(np.array([0, 1.0, 0, 0, 0, 0]))
        if terminated:
            break
    assert terminated and info["collision"] and not info["success"]
    assert r <= -RewardWeights().collision_penalty + 0.5
    assert not cell.in_collision(e.q, e.task.query(cell))  # the arm stays at the last free configuration


def test_success_terminates(cell):
    """Walking the straight joint path to the goal configuration reaches the goal pose."""
    task = next(t for t in load_test_set(2) if _straight_is_free(cell, t))
    e = CellEnv(2, cell=cell, max_steps=1000)
    e.reset(options={"task": task})
    for _ in range(1000):
        delta = (task.goal_q - e.q) / MAX_JOINT_STEP
        obs, r, terminated, truncated, info = e.step(delta / max(1.0, np.abs(delta).max()))  # along the straight line
        if terminated:
            break
    assert info["success"] and not info["collision"] and obs[15] == 1.0
    assert r > RewardWeights().success_bonus - 1.0
    dp, da = pose_error(cell.tcp_pose(e.q), task.goal_pose)
    assert dp <= POSITION_TOLERANCE and da <= ORIENTATION_TOLERANCE


def test_reward_terms():
    w = RewardWeights(progress_position=10, progress_orientation=1, step_cost=0.02, success_bonus=5, collision_penalty=5)
    assert compute_reward(w, 0.30, 0.28, 0.5, 0.5, success=False, collision=False) == pytest.approx(10 * 0.02 - 0.02)
    assert compute_reward(w, 0.30, 0.30, 0.5, 0.4, success=False, collision=False) == pytest.approx(0.1 - 0.02)
    assert compute_reward(w, 0.30, 0.31, 0.5, 0.5, success=False, collision=False) == pytest.approx(-0.1 - 0.02)
    assert compute_reward(w, 0.01, 0.005, 0.1, 0.1, success=True, collision=False) == pytest.approx(0.05 - 0.02 + 5)
    assert compute_reward(w, 0.3, 0.3, 0.5, 0.5, success=False, collision=True) == pytest.approx(-0.02 - 5)
    w = RewardWeights(progress_route=4, progress_position=0, progress_orientation=0, step_cost=0.0)
    assert compute_reward(w, 0.3, 0.2, 0.5, 0.1, success=False, collision=False, g_prev=1.0, g=0.9) == pytest.approx(0.4)
    assert compute_reward(w, 0.3, 0.2, 0.5, 0.1, success=False, collision=False, g_prev=0.9, g=1.0) == pytest.approx(-0.4)


def test_route_term_follows_the_taught_route(cell):
    """The route term rewards progress along the knots start -> teach points -> goal."""
    e = CellEnv(1, cell=cell, max_steps=5, task_source="test")
    _, info0 = e.reset(seed=0)
    knots = e.route.knots
    assert len(knots) == 2 + len(cell.config.move(1).teach_points)
    np.testing.assert_allclose(knots[0], e.task.start_q)
    np.testing.assert_allclose(knots[-1], e.task.goal_q)
    assert e.route.distance_to_go(e.task.start_q) == pytest.approx(e.route.length)
    assert e.route.distance_to_go(e.task.goal_q) == pytest.approx(0.0, abs=1e-12)
    # One step towards the first teach point earns the route weight times the joint distance.
    step = (knots[1] - knots[0]) / np.abs(knots[1] - knots[0]).max()
    _, r, _, _, info = e.step(step)
    w = e.weights
    moved = np.linalg.norm(step * MAX_JOINT_STEP)
    expected = (
        w.progress_route * moved
        + w.progress_position * (info0["position_error"] - info["position_error"])
        + w.progress_orientation * (info0["orientation_error"] - info["orientation_error"])
        - w.step_cost
    )
    assert r == pytest.approx(expected, rel=1e-6)
    g_after = e.route.distance_to_go(e.q)
    assert g_after == pytest.approx(e.route.length - moved, rel=1e-9)
    # The straight route of segment 3 is the straight joint move.
    e3 = CellEnv(3, cell=cell, max_steps=5, task_source="test")
    e3.reset(seed=0)
    assert len(e3.route.knots) == 2
    assert e3.route.length == pytest.approx(np.linalg.norm(e3.task.goal_q - e3.task.start_q))


def test_joint_route_distance_to_go():
    route = JointRoute(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]]), off_route_weight=1.0)
    assert route.length == pytest.approx(3.0)
    assert route.distance_to_go(np.array([0.5, 0.0])) == pytest.approx(2.5)
    # 0.3 off the first piece (0.3 + 2.5) or 0.5 off the second (0.5 + 1.7): the smaller counts.
    assert route.distance_to_go(np.array([0.5, 0.3])) == pytest.approx(2.2)
    assert route.distance_to_go(np.array([1.2, 1.0])) == pytest.approx(1.2)  # 0.2 off the second piece
    # Weight 1: from the start, cutting across to the last piece looks shorter than the route.
    assert JointRoute(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [0.0, 2.0]]), off_route_weight=1.0).distance_to_go(
        np.zeros(2)
    ) == pytest.approx(2.0)
    weighted = JointRoute(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [0.0, 2.0]]), off_route_weight=3.0)
    assert weighted.distance_to_go(np.zeros(2)) == pytest.approx(4.0)
    assert weighted.distance_to_go(np.array([0.5, 0.1])) == pytest.approx(3 * 0.1 + 3.5)
    with pytest.raises(ValueError, match="off_route_weight"):
        JointRoute(np.zeros((2, 2)), off_route_weight=0.5)
    with pytest.raises(ValueError, match="knots"):
        JointRoute(np.zeros(3))


def test_test_set_mode_plays_tasks_in_order(cell):
    e = CellEnv(1, cell=cell, max_steps=5, task_source="test")
    e.reset(seed=0)
    first = e.task.task_id
    e.reset()
    second = e.task.task_id
    tasks = load_test_set(1)
    assert (first, second) == (tasks[0].task_id, tasks[1].task_id)


def _straight_is_free(cell, task) -> bool:
    return cell.edge_collision_free(task.start_q, task.goal_q, task.query(cell))
