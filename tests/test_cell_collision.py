"""Collision and clearance queries of the real Drake cell."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from planning.cell.ik import solve_ik
from planning.cell.query import EMPTY_QUERY as NONE
from planning.cell.query import CellQuery, ObjectPose
from planning.tasks import TaskSampler

#: The name under which the carried bobbin is reported in body pairs.
HELD = "bobbin(held)"


def held_query(cell, margin: float = 0.0) -> CellQuery:
    """The bobbin in the claw (segment 2's object), clearance ``margin`` (m)."""
    return CellQuery(attached=cell.config.objects["bobbin"].held(), margin=margin)


def resting_query(cell, spot) -> CellQuery:
    """The bobbin standing with its base centre at ``spot`` (W, m)."""
    return CellQuery(fixed=(cell.config.objects["bobbin"].standing_at(spot),))


ARM_BODIES = {
    "base_link",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
    "claw",
}


def test_home_is_free_with_positive_clearance(cell):
    assert not cell.in_collision(cell.home, NONE)
    c = cell.clearance(cell.home, NONE)
    assert 0.0 < c.distance < 0.5
    assert c.body_a is not None and c.body_b is not None


@pytest.mark.parametrize(
    "q_deg, expected_pair",
    [
        ([150, -80, 35, -100, -90, 0], ("forearm_link", "beam")),  # forearm through the beam
        ([20, -30, 60, -120, -90, 0], ("claw", "table")),  # claw into the table
    ],
)
def test_environment_collisions_name_the_pair(cell, q_deg, expected_pair):
    q = np.radians(q_deg)
    assert cell.in_collision(q, NONE)
    assert expected_pair in cell.colliding_pairs(q, NONE)
    assert cell.clearance(q, NONE).distance < 0


def test_self_collision_is_between_arm_bodies(cell):
    q = np.radians([0, -60, 150, 0, -90, 0])  # elbow folded: the wrist hits the upper arm
    pairs = cell.colliding_pairs(q, NONE)
    assert ("upper_arm_link", "claw") in pairs
    assert all(a in ARM_BODIES and b in ARM_BODIES for a, b in pairs)


def test_single_and_batch_checks_agree(cell, rng):
    """in_collision (SceneGraph) and the checker's batch agree, with and without the bobbin."""
    qs = [rng.uniform(cell.lower_limits, cell.upper_limits) for _ in range(400)]
    for query in (NONE, held_query(cell)):
        single = np.array([cell.in_collision(q, query) for q in qs])
        assert 0 < single.sum() < len(qs)
        np.testing.assert_array_equal(single, cell.in_collision_batch(qs, query))


def test_edge_check_finds_the_obstacle_between_free_ends(cell):
    home = cell.home
    q_front = np.radians([0, -90, 90, -90, -90, 0])
    assert not cell.in_collision(q_front, NONE)
    through = np.radians([150, -80, 35, -100, -90, 0])  # forearm in the beam
    # Home to the pose through the beam and on beyond it: both ends free, the middle is not.
    beyond = home + 2.0 * (through - home)
    assert not cell.in_collision(beyond, NONE)
    assert not cell.edge_collision_free(home, beyond, NONE)
    assert not cell.edge_collision_free(home, beyond, NONE, resolution=0.005)
    assert cell.edge_collision_free(home, home + 0.01, NONE)
    flags = cell.edges_collision_free([(home, through), (home, home + 0.01)], NONE)
    assert flags.tolist() == [False, True]
    batch = cell.in_collision_batch([home, through, q_front], NONE)
    assert batch.tolist() == [False, True, False]


def test_one_edge_checked_on_both_threads_answers_as_serially(cell, rng):
    """edges_collision_free of a single edge splits its configurations over the threads: the
    answer is the serial edge check's, with and without a margin, on free and colliding edges."""
    held = held_query(cell)
    seen = set()
    for query in (NONE, held, held.with_margin(0.0025)):
        for _ in range(40):
            a, b = rng.uniform(cell.lower_limits, cell.upper_limits, (2, 6))
            b = a + 0.6 * (b - a) / np.linalg.norm(b - a)  # 0.6 rad edges: some free, some not
            serial = cell.edges_collision_free([(a, b)], query, resolution=0.005, parallelize=False)
            both = cell.edges_collision_free([(a, b)], query, resolution=0.005)
            assert both.tolist() == serial.tolist() == [cell.edge_collision_free(a, b, query, resolution=0.005)]
            seen.add(bool(both[0]))
    assert seen == {True, False}


def test_straight_move_from_a_to_b_mostly_hits_the_beam(cell):
    tasks = TaskSampler(cell, seed=2024).sample_many(1, 50)
    collided, beam_hits = 0, 0
    for t in tasks:
        query = t.query(cell)
        if cell.edge_collision_free(t.start_q, t.goal_q, query):
            continue
        collided += 1
        # First configuration along the straight move that collides, and what it hits.
        for s in np.linspace(0.0, 1.0, 201):
            q = t.start_q + s * (t.goal_q - t.start_q)
            if cell.in_collision(q, query):
                beam_hits += any("beam" in pair for pair in cell.colliding_pairs(q, query))
                break
    assert collided >= 30, f"only {collided}/50 straight A->B moves collide"
    assert beam_hits >= 30, f"the beam is the first obstacle in only {beam_hits}/50 straight moves"


def test_ik_goals_reach_their_pose_tool_down_and_free(cell, rng):
    for _ in range(10):
        spot = cell.config.textile.region_1.sample(rng)
        X = RigidTransform(cell.tool_down, spot + [0, 0, 0.17])
        res = solve_ik(cell, X, NONE, rng=rng)
        assert res.success
        assert res.position_error < 1e-4 and res.orientation_error < 1e-3
        X_got = cell.tcp_pose(res.q)
        assert np.dot(X_got.rotation().matrix()[:, 2], [0, 0, -1]) > 1 - 1e-6  # tool points down
        assert not cell.in_collision(res.q, NONE)


def test_held_bobbin_alone_touching_the_platform_collides(cell):
    b = cell.config.textile
    platform_top = cell.config.textile.region_2.low[2]
    spot = (cell.config.textile.region_2.low + cell.config.textile.region_2.high) / 2
    # TCP so that the held bobbin's base is 5 mm inside the platform while the claw tip is 75 mm above it.
    tip_z = platform_top + (b.bobbin_height - b.grip_depth) - 0.005
    X = RigidTransform(cell.tool_down, [spot[0], spot[1], tip_z])
    res = solve_ik(cell, X, NONE, rng=0)
    assert res.success and not cell.in_collision(res.q, NONE)
    held = held_query(cell)
    assert held.attached is not None and held.attached.name == HELD
    assert cell.in_collision(res.q, held)
    assert cell.colliding_pairs(res.q, held) == [(HELD, "platform")]
    assert cell.clearance(res.q, held).body_a == HELD
    # Raised by 1 cm the same bobbin is clear again.
    X_up = RigidTransform(cell.tool_down, [spot[0], spot[1], tip_z + 0.01])
    res_up = solve_ik(cell, X_up, held, rng=0)
    assert res_up.success and not cell.in_collision(res_up.q, held)
    assert not cell.in_collision(res.q, NONE)  # the next query without the bobbin sees none


def test_resting_bobbin_is_an_obstacle(cell):
    spot = (cell.config.textile.region_1.low + cell.config.textile.region_1.high) / 2
    # The claw tip 2 cm inside where the bobbin's top will be.
    X = RigidTransform(cell.tool_down, spot + [0, 0, cell.config.textile.bobbin_height - 0.02])
    res = solve_ik(cell, X, NONE, rng=0)
    assert res.success and not cell.in_collision(res.q, NONE)
    resting = resting_query(cell, spot)
    assert ("claw", "bobbin") in cell.colliding_pairs(res.q, resting)
    assert not cell.colliding_pairs(res.q, NONE)
    with pytest.raises(ValueError, match="finite"):
        resting_query(cell, np.array([np.nan, 0.0, 0.0]))


def test_batch_clearance_and_paths(cell):
    home = cell.home
    through = np.radians([150, -80, 35, -100, -90, 0])
    d = cell.clearance_batch([home, through], NONE)
    assert d[0] == pytest.approx(cell.clearance(home, NONE).distance) and d[1] < 0
    assert cell.path_collision_free([home, home + 0.01, home + 0.02], NONE)
    assert not cell.path_collision_free([home, through], NONE)
    assert not cell.path_collision_free([through], NONE)


def test_interleaved_queries_on_one_cell_answer_as_each_alone(cell, rng):
    """No query state lives on the cell: queries with different objects and margins, made in
    any order, answer as each would alone (the same cell, the same configurations)."""
    qs = [rng.uniform(cell.lower_limits, cell.upper_limits) for _ in range(60)]
    spot = (cell.config.textile.region_1.low + cell.config.textile.region_1.high) / 2
    queries = [
        NONE,
        held_query(cell),
        resting_query(cell, spot),
        NONE.with_margin(0.05),
        held_query(cell, 0.03),
    ]
    alone = {k: [cell.in_collision(q, query) for q in qs] for k, query in enumerate(queries)}
    alone_d = {k: [cell.clearance(q, query).distance for q in qs[:10]] for k, query in enumerate(queries)}
    assert len({tuple(v) for v in alone.values()}) >= 3  # the queries do differ
    order = np.random.default_rng(3).permutation([(k, i) for k in range(len(queries)) for i in range(len(qs))])
    for k, i in order:
        assert cell.in_collision(qs[i], queries[k]) == alone[k][i]
    for i in range(10):
        for k in reversed(range(len(queries))):
            assert cell.clearance(qs[i], queries[k]).distance == alone_d[k][i]
    # a margin does not change the geometric clearance
    assert alone_d[1] == alone_d[4]


def test_a_cell_shared_between_threads_answers_as_in_one(cell, rng):
    """Two threads querying one cell with different queries at once get the answers one
    thread gets (every query holds the cell's lock while it sets the checker)."""
    import threading

    qs = [rng.uniform(cell.lower_limits, cell.upper_limits) for _ in range(300)]
    held, empty = held_query(cell, 0.02), NONE
    expect = {id(held): [cell.in_collision(q, held) for q in qs], id(empty): [cell.in_collision(q, empty) for q in qs]}
    expect_tcp = [cell.tcp_position(q) for q in qs]
    got: dict[int, list[bool]] = {}
    tcp_ok = []

    def run(query):
        got[id(query)] = [cell.in_collision(q, query) for q in qs]
        tcp_ok.append(all(np.array_equal(cell.tcp_position(q), p) for q, p in zip(qs, expect_tcp)))

    threads = [threading.Thread(target=run, args=(query,)) for query in (held, empty)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert got == expect and tcp_ok == [True, True]


def test_checker_for_keeps_its_state_for_the_block(cell):
    held = held_query(cell)
    with cell.checker_for(held) as checker:
        assert cell.in_collision(cell.home, held) is False  # the same query inside: allowed
        with pytest.raises(RuntimeError, match="checker_for"):
            cell.in_collision(cell.home, NONE)  # another state would change the checker it handed out
        assert checker.CheckConfigCollisionFree(cell.home)
    assert not cell.in_collision(cell.home, NONE)  # free again after the block


def test_queries_refuse_what_is_not_a_query(cell):
    from planning.cell.query import CellQuery, FixedObject, ObjectPose, Shape

    with pytest.raises(TypeError, match="CellQuery"):
        cell.in_collision(cell.home, cell.config.objects["bobbin"])
    with pytest.raises(ValueError, match="margin"):
        CellQuery(margin=-0.01)
    with pytest.raises(ValueError, match="margin"):
        NONE.with_margin(float("nan"))
    with pytest.raises(ValueError, match="cylinder needs 2 positive"):
        Shape("cylinder", (0.1,))
    with pytest.raises(ValueError, match="unknown shape"):
        Shape("torus", (0.1, 0.2))
    with pytest.raises(ValueError, match="finite"):
        ObjectPose((0.0, float("inf"), 0.0))
    with pytest.raises(TypeError, match="FixedObject"):
        CellQuery(fixed=("box",))
    # a fixed object of any shape is an obstacle, named in the body pairs
    box = FixedObject("crate", Shape("box", (0.2, 0.2, 0.2)), ObjectPose(tuple(cell.tcp_position(cell.home).tolist())))
    query = CellQuery(fixed=(box,))
    assert cell.in_collision(cell.home, query) and not cell.in_collision(cell.home, NONE)
    assert ("claw", "crate") in cell.colliding_pairs(cell.home, query)
    assert CellQuery(fixed=(box,)) == query and hash(CellQuery(fixed=(box,))) == hash(query)


def test_a_poses_matrix_is_its_drake_transform():
    rng = np.random.default_rng(8)
    for _ in range(100):
        pose = ObjectPose(tuple(rng.normal(size=3)), tuple(rng.uniform(-4.0, 4.0, size=3)))
        np.testing.assert_allclose(pose.matrix(), pose.transform().GetAsMatrix4(), atol=1e-14)
    np.testing.assert_array_equal(ObjectPose((0.1, 0.2, 0.3)).matrix()[:3, :3], np.eye(3))


def test_a_self_margin_keeps_the_arms_links_apart_and_the_environment_margin_does_not(cell):
    """``CellQuery.self_margin`` pads the arm's own pairs (Drake's robot-robot padding), the
    margin the environment's only: a configuration whose nearest pair is two of the arm's links
    at d is in collision with a self margin above d and free with one below it."""
    folded = np.radians([0, -60, 150, 0, -90, 0])  # the wrist in the upper arm
    for q in np.linspace(folded, cell.home, 200):
        c = cell.clearance(q, NONE)
        if 0.004 < c.distance < 0.02 and c.body_a in ARM_BODIES and c.body_b in ARM_BODIES:
            break
    else:
        raise AssertionError("no configuration with a self pair at 4-20 mm on the line")
    d = c.distance
    assert cell.in_collision(q, CellQuery(self_margin=d + 0.002))
    assert not cell.in_collision(q, CellQuery(self_margin=d - 0.002))
    assert CellQuery(margin=0.01, self_margin=0.003).with_margin(0.001).self_margin == 0.001  # capped by the margin
