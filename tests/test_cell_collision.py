"""Collision and clearance queries of the real Drake cell."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from planning.cell import BOBBIN_HELD, BobbinMode, BobbinState
from planning.ik import solve_ik
from planning.tasks import Segment, TaskSampler

ARM_BODIES = {
    "base_link", "shoulder_link", "upper_arm_link", "forearm_link",
    "wrist_1_link", "wrist_2_link", "wrist_3_link", "claw",
}


def test_home_is_free_with_positive_clearance(free_cell):
    assert not free_cell.in_collision(free_cell.home)
    c = free_cell.clearance(free_cell.home)
    assert 0.0 < c.distance < 0.5
    assert c.body_a is not None and c.body_b is not None


@pytest.mark.parametrize(
    "q_deg, expected_pair",
    [
        ([150, -80, 35, -100, -90, 0], ("forearm_link", "beam")),  # forearm through the beam
        ([20, -30, 60, -120, -90, 0], ("claw", "table")),  # claw into the table
    ],
)
def test_environment_collisions_name_the_pair(free_cell, q_deg, expected_pair):
    q = np.radians(q_deg)
    assert free_cell.in_collision(q)
    assert expected_pair in free_cell.colliding_pairs(q)
    assert free_cell.clearance(q).distance < 0


def test_self_collision_is_between_arm_bodies(free_cell):
    q = np.radians([0, -60, 150, 0, -90, 0])  # elbow folded: the wrist hits the upper arm
    pairs = free_cell.colliding_pairs(q)
    assert ("upper_arm_link", "claw") in pairs
    assert all(a in ARM_BODIES and b in ARM_BODIES for a, b in pairs)


def test_single_and_batch_checks_agree(cell, rng):
    """in_collision (SceneGraph) and the checker's batch agree, with and without the bobbin."""
    qs = [rng.uniform(cell.lower_limits, cell.upper_limits) for _ in range(400)]
    for state in (BobbinState(BobbinMode.ABSENT), BobbinState(BobbinMode.HELD)):
        with cell.holding(state):
            single = np.array([cell.in_collision(q) for q in qs])
            assert 0 < single.sum() < len(qs)
            np.testing.assert_array_equal(single, cell.in_collision_batch(qs))


def test_edge_check_finds_the_obstacle_between_free_ends(free_cell):
    home = free_cell.home
    q_front = np.radians([0, -90, 90, -90, -90, 0])
    assert not free_cell.in_collision(q_front)
    through = np.radians([150, -80, 35, -100, -90, 0])  # forearm in the beam
    # Home to the pose through the beam and on beyond it: both ends free, the middle is not.
    beyond = home + 2.0 * (through - home)
    assert not free_cell.in_collision(beyond)
    assert not free_cell.edge_collision_free(home, beyond)
    assert not free_cell.edge_collision_free(home, beyond, resolution=0.005)
    assert free_cell.edge_collision_free(home, home + 0.01)
    flags = free_cell.edges_collision_free([(home, through), (home, home + 0.01)])
    assert flags.tolist() == [False, True]
    batch = free_cell.in_collision_batch([home, through, q_front])
    assert batch.tolist() == [False, True, False]


def test_straight_move_from_a_to_b_mostly_hits_the_beam(cell):
    tasks = TaskSampler(cell, seed=2024).sample_many(Segment.A_TO_B, 50)
    collided, beam_hits = 0, 0
    for t in tasks:
        with cell.holding(t.bobbin):
            if cell.edge_collision_free(t.start_q, t.goal_q):
                continue
            collided += 1
            # First configuration along the straight move that collides, and what it hits.
            for s in np.linspace(0.0, 1.0, 201):
                q = t.start_q + s * (t.goal_q - t.start_q)
                if cell.in_collision(q):
                    beam_hits += any("beam" in pair for pair in cell.colliding_pairs(q))
                    break
    assert collided >= 30, f"only {collided}/50 straight A->B moves collide"
    assert beam_hits >= 30, f"the beam is the first obstacle in only {beam_hits}/50 straight moves"


def test_ik_goals_reach_their_pose_tool_down_and_free(cell, rng):
    for _ in range(10):
        spot = cell.config.region_1.sample(rng)
        X = RigidTransform(cell.tool_down, spot + [0, 0, 0.17])
        res = solve_ik(cell, X, rng=rng)
        assert res.success
        assert res.position_error < 1e-4 and res.orientation_error < 1e-3
        X_got = cell.tcp_pose(res.q)
        assert np.dot(X_got.rotation().matrix()[:, 2], [0, 0, -1]) > 1 - 1e-6  # tool points down
        assert not cell.in_collision(res.q)


def test_held_bobbin_alone_touching_the_platform_collides(cell):
    b = cell.config.bobbin
    platform_top = cell.config.region_2.low[2]
    spot = (cell.config.region_2.low + cell.config.region_2.high) / 2
    # TCP so that the held bobbin's base is 5 mm inside the platform while the claw tip is 75 mm above it.
    tip_z = platform_top + (b.height - b.grip_depth) - 0.005
    X = RigidTransform(cell.tool_down, [spot[0], spot[1], tip_z])
    res = solve_ik(cell, X, rng=0)
    assert res.success and not cell.in_collision(res.q)
    with cell.holding(BobbinState(BobbinMode.HELD)):
        assert cell.bobbin.mode is BobbinMode.HELD
        assert cell.in_collision(res.q)
        assert cell.colliding_pairs(res.q) == [(BOBBIN_HELD, "platform")]
        assert cell.clearance(res.q).body_a == BOBBIN_HELD
        # Raised by 1 cm the same bobbin is clear again.
        X_up = RigidTransform(cell.tool_down, [spot[0], spot[1], tip_z + 0.01])
        res_up = solve_ik(cell, X_up, rng=0)
        assert res_up.success and not cell.in_collision(res_up.q)
    assert cell.bobbin.mode is BobbinMode.ABSENT and not cell.in_collision(res.q)  # restored on exit


def test_resting_bobbin_is_an_obstacle(cell):
    spot = (cell.config.region_1.low + cell.config.region_1.high) / 2
    # The claw tip 2 cm inside where the bobbin's top will be.
    X = RigidTransform(cell.tool_down, spot + [0, 0, cell.config.bobbin.height - 0.02])
    res = solve_ik(cell, X, rng=0)
    assert res.success and not cell.in_collision(res.q)
    with cell.holding(BobbinState(BobbinMode.RESTING, spot)):
        assert ("claw", "bobbin") in cell.colliding_pairs(res.q)
    with pytest.raises(RuntimeError, match="inside"):
        with cell.holding(BobbinState(BobbinMode.RESTING, spot)):
            raise RuntimeError("inside")
    assert not cell.colliding_pairs(res.q)  # restored, also after an exception
    with pytest.raises(ValueError, match="base_center"):
        with cell.holding(BobbinState(BobbinMode.RESTING, np.array([np.nan, 0.0, 0.0]))):
            pass


def test_batch_clearance_and_paths(free_cell):
    home = free_cell.home
    through = np.radians([150, -80, 35, -100, -90, 0])
    d = free_cell.clearance_batch([home, through])
    assert d[0] == pytest.approx(free_cell.clearance(home).distance) and d[1] < 0
    assert free_cell.path_collision_free([home, home + 0.01, home + 0.02])
    assert not free_cell.path_collision_free([home, through])
    assert not free_cell.path_collision_free([through])
