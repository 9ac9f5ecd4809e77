"""The sphere model (#36): its coverings hold their shapes, its kinematics are Drake's, it is
conservative against Drake's geometry on every shipped cell (a carried object and the margin
included) and on an imported MotionBenchMaker Panda, it is cached by the cell's fingerprint;
and ``rrtconnect-fast`` plans with it, deterministically, paths the pipeline certifies."""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import Delaunay

from planning.cell.model import Cell
from planning.cell.query import EMPTY_QUERY
from planning.compare import ComparisonSettings, run_trial
from planning.planners.registry import load_planner
from planning.spheres import kernels
from planning.spheres.covering import (
    _facets,
    box_corners,
    cover_capsule,
    cover_convex,
    deep_ball,
    enclosing_ball,
    prism_corners,
    sphere_tree,
)
from planning.spheres.model import cache_path, sphere_model
from planning.tasks import load_test_set

MACHINE_TENDING = Path(__file__).resolve().parents[1] / "models" / "machine_tending"
#: Random configurations per cell in the conservativeness test (the issue's figure).
SAMPLES = 100_000


def _inside_some_sphere(points, centres, radii) -> np.ndarray:
    d = np.linalg.norm(points[:, None, :] - centres[None], axis=2)
    return (d <= radii[None] + 1e-12).any(axis=1)


@pytest.mark.parametrize(
    "corners",
    [box_corners((0.4, 0.1, 0.05)), prism_corners(0.06, 0.3), np.random.default_rng(3).normal(size=(40, 3)) * [0.05, 0.2, 0.03]],
    ids=["box", "cylinder", "hull"],
)
def test_a_covering_holds_every_point_of_its_shape(corners):
    centres, radii = cover_convex(corners, 0.01, 12)
    assert 1 < len(radii) <= 12
    rng = np.random.default_rng(0)
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    points = rng.uniform(lo, hi, size=(20000, 3))
    inside = Delaunay(corners).find_simplex(points) >= 0
    assert inside.sum() > 1000
    assert _inside_some_sphere(points[inside], centres, radii).all()
    # The corners themselves (the extreme points) too.
    assert _inside_some_sphere(corners, centres, radii).all()


def test_a_deep_ball_holds_its_piece_and_sticks_out_no_more_than_the_bounding_ball():
    # A patch of the top face of a box: the ball that sticks out least is centred below the face.
    box = box_corners((0.2, 0.2, 0.2))
    facets = _facets(box)
    slab = box_corners((0.05, 0.05, 0.02)) + [0.0, 0.0, 0.09]
    centre, radius, excess = deep_ball(slab, facets)
    assert (np.linalg.norm(slab - centre, axis=1) <= radius + 1e-12).all()
    c0, r0 = enclosing_ball(slab)
    excess0 = float(np.max(facets[:, :3] @ c0 + facets[:, 3])) + r0
    assert centre[2] < c0[2] and excess < 0.5 * excess0


def test_a_sphere_tree_holds_its_spheres_and_its_leaves_are_the_spheres():
    centres, radii = cover_convex(np.random.default_rng(4).normal(size=(60, 3)) * [0.2, 0.05, 0.04], 0.005, 24)
    tc, tr, children = sphere_tree(centres, radii)
    assert len(tr) == 2 * len(radii) - 1
    leaves = children[:, 0] < 0
    assert (children[leaves] == -1).all() and (children[~leaves] > np.flatnonzero(~leaves)[:, None]).all()
    # The leaves are the covering's spheres, each once.
    got = sorted(map(tuple, np.column_stack([tc[leaves], tr[leaves]]).round(12)))
    assert got == sorted(map(tuple, np.column_stack([centres, radii]).round(12)))

    def below(n):
        return [n] if children[n, 0] < 0 else below(children[n, 0]) + below(children[n, 1])

    for n in np.flatnonzero(~leaves):  # every node's ball holds every sphere below it
        idx = below(n)
        assert (np.linalg.norm(tc[idx] - tc[n], axis=1) + tr[idx] <= tr[n] + 1e-12).all()


def test_a_capsule_covering_holds_the_capsule():
    centres, radii = cover_capsule(0.05, 0.3, 0.01)
    rng = np.random.default_rng(1)
    p = rng.uniform([-0.05, -0.05, -0.2], [0.05, 0.05, 0.2], size=(20000, 3))
    zc = np.clip(p[:, 2], -0.15, 0.15)
    inside = np.linalg.norm(p - np.column_stack([0 * zc, 0 * zc, zc]), axis=1) <= 0.05
    assert _inside_some_sphere(p[inside], centres, radii).all()


def test_the_compiled_kinematics_are_drakes(cell):
    model = sphere_model(cell)
    S = model.scene(EMPTY_QUERY).arrays
    poses = kernels.workspace(S)[0]
    plant = cell.plant
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(5)
    for q in rng.uniform(cell.lower_limits, cell.upper_limits, size=(25, cell.num_joints)):
        kernels.body_poses(q, S, poses)
        plant.SetPositions(context, q)
        for i, name in enumerate(model.body_names):
            X = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(name, cell.arm_instance)).GetAsMatrix4()
            np.testing.assert_allclose(poses[i], X, atol=1e-12)


def _conservative(cell: Cell, query, samples: int, seed: int) -> tuple[int, float]:
    """Configurations the spheres call free that Drake finds in collision, and the false-
    collision rate (Drake free, spheres not) over ``samples`` uniform configurations."""
    scene = sphere_model(cell).scene(query)
    S = scene.arrays
    qs = np.random.default_rng(seed).uniform(cell.lower_limits, cell.upper_limits, size=(samples, cell.num_joints))
    free = kernels.states_free(qs, S, *kernels.workspace(S))
    drake_hit = cell.in_collision_batch(qs[free], query)
    wrong = int(drake_hit.sum())
    # The false-collision rate, on a subset (Drake's verdicts on every sample would take minutes).
    sub = qs[~free][:4000]
    false_rate = float((~cell.in_collision_batch(sub, query)).mean()) if len(sub) else 0.0
    return wrong, false_rate


@pytest.mark.slow
@pytest.mark.parametrize("which", ["textile", "machine_tending"])
def test_no_configuration_the_spheres_call_free_collides_for_drake(which, capsys):
    cell = Cell() if which == "textile" else Cell(MACHINE_TENDING)
    queries = {"bare, contact": EMPTY_QUERY}
    for move in cell.config.moves:
        task = load_test_set(move.number, cell=cell)[0]
        queries[f"{move.name}, margin"] = task.query(cell, margin=cell.config.planning_margin)
    for k, (what, query) in enumerate(queries.items()):
        wrong, false_rate = _conservative(cell, query, SAMPLES, seed=1000 + k)
        with capsys.disabled():
            print(f"\n{which} {what}: {SAMPLES} configurations, the spheres' false-collision rate {false_rate:.1%}")
        assert wrong == 0, f"{which} {what}: {wrong} configurations free for the spheres collide for Drake"


@pytest.mark.slow
def test_the_sphere_model_of_an_imported_panda_is_conservative(mbm_panda, capsys):
    cell = Cell(mbm_panda)
    task = load_test_set(1, cell=cell)[0]
    for what, query in (("contact", task.query(cell)), ("margin", task.query(cell, margin=cell.config.planning_margin))):
        wrong, false_rate = _conservative(cell, query, 20_000, seed=7)
        with capsys.disabled():
            print(f"\nMBM panda table_pick, {what}: the spheres' false-collision rate {false_rate:.1%}")
        assert wrong == 0


def test_the_model_is_cached_by_the_cells_fingerprint(tmp_path, cell, monkeypatch):
    made = sphere_model(cell)
    path = cache_path(cell, made.tolerance, made.max_spheres)
    assert path.is_file() and cell.fingerprint in path.name
    again = sphere_model(cell)
    np.testing.assert_array_equal(again.centres, made.centres)
    assert again.geom_names == made.geom_names
    # A cache whose content names another cell is not read: the model is built again.
    import planning.spheres.model as model_module

    built = []
    monkeypatch.setattr(model_module, "build_sphere_model", lambda c, **kw: built.append(1) or made)
    with np.load(path, allow_pickle=False) as data:
        stored = dict(data)
    stored["fingerprint"] = np.asarray("0123456789abcdef")
    with open(path, "wb") as fh:
        np.savez(fh, **stored)
    sphere_model(cell)
    assert built == [1]


def test_a_carried_object_is_covered_on_the_tcp_body(cell):
    task = load_test_set(2, cell=cell)[0]
    query = task.query(cell)
    assert query.attached is not None
    model = sphere_model(cell)
    scene = model.scene(query)
    assert scene.geom_names[-1] == query.attached.name
    assert scene.radii.size > model.num_spheres
    # Its shape is tested against what the TCP body is, and against no part of the TCP body.
    held = len(scene.geom_body) - 1
    partners = {int(g) for pair in scene.pairs if held in pair for g in pair if g != held}
    assert partners and all(model.geom_body[g] != model.tcp_body for g in partners)


def test_fast_rrtconnect_is_deterministic_and_its_paths_are_certified(cell):
    planner = load_planner("rrtconnect-fast", cell)
    settings = ComparisonSettings(1, seed=0, time_limit=5.0, simplify=True)
    tasks = load_test_set(2, cell=cell)[:4]
    for i, task in enumerate(tasks):
        a = planner.plan(task, seed=i, time_limit=5.0, simplify=True)
        b = planner.plan(task, seed=i, time_limit=5.0, simplify=True)
        assert a.found and np.array_equal(a.path, b.path) and a.collision_checks == b.collision_checks
        np.testing.assert_array_equal(a.path[0], task.start_q)
        np.testing.assert_array_equal(a.path[-1], task.goal_q)
        rec, _ = run_trial(cell, planner, task, i, settings)
        assert rec.success and rec.certified, (rec.failure_kind, rec.failure)


def test_fast_rrtconnect_leaves_a_goal_inside_the_margin_along_a_drake_checked_edge(mbm_panda):
    cell = Cell(mbm_panda)
    settings = ComparisonSettings(1, seed=0, time_limit=5.0, simplify=True)
    for i, task in enumerate(load_test_set(1, cell=cell)[:3]):
        # The smallest of these margins that puts the published grasp inside it (as the default
        # 10 mm does for many): the spheres cannot call it free, so it is left along an edge
        # Drake validates.
        margin = next(m for m in np.arange(0.01, 0.1, 0.005) if cell.in_collision(task.goal_q, task.query(cell, margin=m)))
        planner = load_planner("rrtconnect-fast", cell, margin=float(margin))
        res = planner.plan(task, seed=i, time_limit=5.0, simplify=True)
        assert res.found and res.extra["escape_states"] >= 1 and res.extra["ends_inside_margin"] == 1, res.extra
        rec, _ = run_trial(cell, planner, task, i, settings)
        assert rec.success and rec.certified, (task.task_id, rec.failure_kind, rec.failure)


def test_fast_rrtconnect_stops_on_its_check_budget(cell):
    planner = load_planner("rrtconnect-fast", cell, max_checks=5)
    task = load_test_set(1, cell=cell)[0]
    res = planner.plan(task, seed=0, time_limit=5.0, simplify=True)
    assert not res.found and res.failure_kind == "budget_exhausted" and res.stopped_by == "budget"
    assert res.collision_checks == 5


def test_cell_view_draws_the_sphere_model(tmp_path, capsys):
    from planning.cli.cell_view import main as cell_view

    page = tmp_path / "spheres.html"
    assert cell_view(["--segment", "2", "--at", "goal", "--spheres", "--html", str(page)]) == 0
    out = capsys.readouterr().out
    assert "sphere model: " in out and " spheres (covering tolerance 1 mm)" in out
    assert page.stat().st_size > 100_000


@pytest.mark.parametrize(
    "options, words",
    [({"tolerance": 0.0}, "tolerance must be a distance in m"), ({"max_spheres": 0}, "max_spheres must be a whole number >= 1")],
)
def test_bad_sphere_options_are_refused_by_name(cell, options, words):
    with pytest.raises(ValueError, match=words):
        load_planner("rrtconnect-fast", cell, **options)


def test_ctrl_c_inside_compiled_code_interrupts_the_trial_instead_of_failing_it(cell):
    """Ctrl-C inside a numba search can reach Python as a SystemError caused by the interrupt
    ("returned a result with an exception set": seen when rrtconnect-fast was interrupted on
    MotionBenchMaker's cage set, where it was recorded as a planner_error). The harness raises
    KeyboardInterrupt instead: the run stops and the trial is not recorded as the planner's."""
    from planning.planners.base import Planner

    class Interrupted(Planner):
        def plan(self, task, *, seed, time_limit, simplify):
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as exc:
                raise SystemError("CPUDispatcher(<function rrt_connect>) returned a result with an exception set") from exc

    class Broken(Planner):
        def plan(self, task, *, seed, time_limit, simplify):
            raise SystemError("a planner's own bug")

    task = load_test_set(2, cell=cell)[0]
    settings = ComparisonSettings(1, seed=0, time_limit=5.0, simplify=True)
    with pytest.raises(KeyboardInterrupt):
        run_trial(cell, Interrupted(cell), task, 0, settings)
    rec, _ = run_trial(cell, Broken(cell), task, 0, settings)  # a SystemError of its own stays the planner's
    assert rec.failure_kind == "planner_error" and "a planner's own bug" in rec.failure


def test_a_robot_whose_spheres_touch_themselves_at_home_is_refused_with_the_pairs_named():
    """One sphere a shape makes the machine-tending arm's link 6 and gripper touch at home, where
    Drake keeps them apart (as the MotionBenchMaker UR5's 10 mm covering does with its forearm
    and wrist): prepare() says so, naming the pair, and points to the planner that can plan it."""
    from planning.planners.base import PlannerUnavailable

    cell = Cell(MACHINE_TENDING)
    planner = load_planner("rrtconnect-fast", cell, tolerance=0.1, max_spheres=1)
    with pytest.raises(
        PlannerUnavailable, match=r"makes link_6/Cylinder with gripper/Box touch at the home configuration.*plan this cell with rrtconnect"
    ):
        planner.prepare(2)
    load_planner("rrtconnect-fast", cell).prepare(2)  # the shipped covering is fine


def test_fast_rrtconnect_keeps_its_retreats_off_the_joint_limits(cell):
    # A root with a joint on its limit (as MotionBenchMaker's UR5 problems start and end): a
    # waypoint there, with the path turning away, makes the timed fit overshoot the limit.
    from planning.planners.sphere_rrtconnect import LIMIT_ROOM

    planner = load_planner("rrtconnect-fast", cell)
    task = load_test_set(2, cell=cell)[0]
    scene = planner.model.scene(task.query(cell, margin=planner.margin))
    S, work = scene.arrays, kernels.workspace(scene.arrays)
    root = np.array(task.start_q, dtype=float)
    root[5] = cell.upper_limits[5]
    assert kernels.state_free(root, S, *work) and not planner._has_room(root)
    seeds, checks = planner._retreats(root, S, work)
    assert len(seeds) and checks > 0
    assert (seeds >= cell.lower_limits + LIMIT_ROOM).all() and (seeds <= cell.upper_limits - LIMIT_ROOM).all()


def test_the_tree_descent_gives_every_spheres_own_verdict(cell):
    # The compiled check descends ball trees; its verdict must be the one of testing every sphere
    # against every obstacle and pair its shape is tested against (a node's ball holds the
    # spheres below it, so skipping a node that reaches nothing skips no touching sphere).
    task = load_test_set(2, cell=cell)[0]
    scene = sphere_model(cell).scene(task.query(cell, margin=cell.config.planning_margin))
    S = scene.arrays
    work = kernels.workspace(S)
    qs = np.random.default_rng(11).uniform(cell.lower_limits, cell.upper_limits, size=(60, cell.num_joints))

    def every_sphere(q) -> bool:
        kernels.body_poses(q, S, work[0])
        X = work[0][scene.geom_body[scene.sphere_geom]]
        w = np.einsum("kij,kj->ki", X[:, :3, :3], scene.centres) + X[:, :3, 3]
        for s, g in enumerate(scene.sphere_geom):
            for o in np.flatnonzero(scene.geom_allowed[g]):
                reach = scene.radii[s] + scene.margin
                if kernels._within(w[s, 0], w[s, 1], w[s, 2], scene.obstacle_kind, scene.obstacle_pose, scene.obstacle_size, o, reach):
                    return False
        for g, h in scene.pairs:
            a, b = scene.sphere_geom == g, scene.sphere_geom == h
            if (np.linalg.norm(w[a][:, None] - w[b][None], axis=2) <= scene.radii[a][:, None] + scene.radii[b][None]).any():
                return False
        return True

    fast = kernels.states_free(qs, S, *work)
    assert 0.05 < fast.mean() < 0.95  # both verdicts occur
    assert [bool(f) for f in fast] == [every_sphere(q) for q in qs]


def test_building_a_model_removes_the_files_other_code_versions_cached(cell):
    # Settings no other test uses, so this test builds (cheaply: one sphere a shape).
    path = cache_path(cell, 0.25, 1)
    path.unlink(missing_ok=True)
    stale = path.with_name(path.name.replace(path.stem.rsplit("-", 1)[1], "000000000000"))
    other_cell = path.with_name("0123456789abcdef" + path.name[len(cell.fingerprint) :])
    path.parent.mkdir(parents=True, exist_ok=True)
    stale.write_bytes(b"made by another version of the code")
    other_cell.write_bytes(b"a model of another (edited) cell")
    try:
        sphere_model(cell, tolerance=0.25, max_spheres=1)
        assert path.is_file() and not stale.exists() and other_cell.exists()
    finally:
        other_cell.unlink(missing_ok=True)
        stale.unlink(missing_ok=True)


def test_the_sphere_filter_gives_drakes_verdict_on_every_state(cell, mbm_panda):
    """EndRelaxedValidity with the sphere model asks Drake only where the spheres are not free,
    and its verdict is Drake's alone on every state: uniform ones, states near each end (a grasp
    inside the margin among them, as the imported Panda's are) and with the carried bobbin."""
    from planning.planners.validity import EndRelaxedValidity

    rng = np.random.default_rng(41)
    panda = Cell(mbm_panda)
    inside = 0
    # The imported Panda at 4 cm too (its grasps then lie inside the margin), and with a self
    # margin of 4 mm (its links' spheres then meet Drake's robot-robot padding).
    cases = ((cell, 2, cell.config.planning_margin, 0.0), (panda, 1, panda.config.planning_margin, 0.001), (panda, 1, 0.04, 0.004))
    for c, segment, margin, self_margin in cases:
        model = sphere_model(c)
        for task in load_test_set(segment, cell=c)[:3]:
            query = task.query(c, margin=margin, self_margin=self_margin)
            ends = [task.start_q, task.goal_q]
            uniform = rng.uniform(c.lower_limits, c.upper_limits, size=(300, c.num_joints))
            near = np.vstack([q + rng.normal(scale=0.08, size=(150, c.num_joints)) for q in ends])
            states = np.clip(np.vstack([uniform, near, *ends]), c.lower_limits, c.upper_limits)
            drake = EndRelaxedValidity(c, query, ends)
            filtered = EndRelaxedValidity(c, query, ends, model.scene(query))
            assert [filtered(q) for q in states] == [drake(q) for q in states], task.task_id
            assert 0 < filtered.sphere_free < len(states)  # both kinds of state were met
            inside += len(drake.inside)
    assert inside > 0  # ends inside the margin were among them
    with pytest.raises(ValueError, match="make the scene from this query"):
        EndRelaxedValidity(cell, EMPTY_QUERY.with_margin(0.01), [cell.home], sphere_model(cell).scene(EMPTY_QUERY))


@pytest.mark.parametrize("algorithm", ["rrtconnect", "aorrtc"])
def test_the_sphere_filter_changes_no_ompl_path(mbm_panda, algorithm):
    """The same plan, check for check, with and without the filter; the filter answered most of
    its checks (the notes say how many)."""
    from planning.planners.ompl import OmplPlanner

    cell = Cell(mbm_panda)
    plain = OmplPlanner(cell, algorithm=algorithm, max_checks=30_000, sphere_filter=False)
    fast = OmplPlanner(cell, algorithm=algorithm, max_checks=30_000)
    assert fast.spheres is not None and plain.spheres is None
    for i, task in enumerate(load_test_set(1, cell=cell)[:3]):
        a = plain.plan(task, seed=i, time_limit=120.0, simplify=False)
        b = fast.plan(task, seed=i, time_limit=120.0, simplify=False)
        assert a.found == b.found and a.collision_checks == b.collision_checks, task.task_id
        assert a.path is None or np.array_equal(a.path, b.path)
        assert "sphere_free_checks" not in a.extra and 0 < b.extra["sphere_free_checks"] <= b.collision_checks
