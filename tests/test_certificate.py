"""The collision certificate: its motion bounds (r_jk) and speed bounds hold, it refuses a
trajectory that crosses a thin wire between the dense check's samples, it proves a free one near
an obstacle, and on every shipped cell it never proves what a fine sample refutes."""

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix

from planning.cell.config import shipped_cell
from planning.cell.model import Cell
from planning.cell.query import FixedObject, ObjectPose, Shape
from planning.compare import run_comparison
from planning.pipeline.certificate import FLOOR, certify_segment, certify_trajectory
from planning.pipeline.jerk_timing import smooth_with_ruckig
from planning.pipeline.metrics import dense_samples
from planning.pipeline.motion_bounds import _shape_vertices, motion_bounds
from planning.tasks import load_test_set


@pytest.fixture(scope="module")
def tending():
    return Cell(shipped_cell("machine-tending"))


def _cells(cell, tending):
    return {"textile": cell, "machine-tending": tending}


def _surface_points(shape, rng, n=24) -> np.ndarray:
    """Points on (the vertices and the surface of) a primitive, in its frame (m)."""
    verts, radius = _shape_vertices(shape)
    name = type(shape).__name__
    if name == "Box":
        h = np.abs(verts[0])
        pts = rng.uniform(-1, 1, (n, 3)) * h
        axis = rng.integers(0, 3, n)
        pts[np.arange(n), axis] = np.sign(rng.uniform(-1, 1, n)) * h[axis]
        return np.vstack([verts, pts])
    if name == "Cylinder":
        a = rng.uniform(0, 2 * np.pi, n)
        z = rng.uniform(-shape.length() / 2, shape.length() / 2, n)
        return np.c_[shape.radius() * np.cos(a), shape.radius() * np.sin(a), z]
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    if name == "Capsule":
        ends = verts[rng.integers(0, 2, n)]
        return ends + radius * d
    if name == "Sphere":
        return radius * d
    return verts


def _body_points(cell, attached, rng):
    """Per robot body with geometry (by BodyIndex): points fixed in the body (m, body frame)."""
    plant, inspector = cell.plant, cell.inspector
    points: dict[int, list] = {}
    for b in plant.GetBodyIndices(cell.arm_instance):
        body = plant.get_body(b)
        for g in plant.GetCollisionGeometriesForBody(body):
            pts = _surface_points(inspector.GetShape(g), rng)
            points.setdefault(int(b), []).append(inspector.GetPoseInFrame(g).multiply(pts.T).T)
    if attached is not None:
        tcp = plant.GetFrameByName(cell.config.tcp_frame, cell.arm_instance)
        pts = _surface_points(attached.shape.drake(), rng)
        X = tcp.GetFixedPoseInBodyFrame() @ attached.X_TO.transform()
        points.setdefault(int(tcp.body().index()), []).append(X.multiply(pts.T).T)
    return {b: np.vstack(p) for b, p in points.items()}


@pytest.mark.slow  # 10,000 motions of each cell, ~20 s
@pytest.mark.parametrize("name", ["textile", "machine-tending"])
def test_motion_bounds_hold_on_10000_sampled_motions(cell, tending, name):
    c = _cells(cell, tending)[name]
    rng = np.random.default_rng(7)
    carried = {c.config.objects[m.carried].held() for m in c.config.moves if m.carried is not None}
    plant = c.plant
    context = plant.CreateDefaultContext()
    bodies = {int(b): plant.get_body(b) for b in plant.GetBodyIndices(c.arm_instance)}
    worst = 0.0
    for attached in [None, *sorted(carried, key=lambda a: a.name)]:
        bounds = motion_bounds(c, attached)
        points = _body_points(c, attached, rng)
        assert set(points) == set(bounds.body_indices)
        cols = {b: i for i, b in enumerate(bounds.body_indices)}
        for k in range(10_000 if attached is None else 2_000):
            q = rng.uniform(c.lower_limits, c.upper_limits)
            dq = rng.uniform(-0.5, 0.5, c.num_joints)
            if k % 4 == 0:  # one joint alone: the bound of its nearest body is tight there
                dq = np.where(np.arange(c.num_joints) == k % c.num_joints, dq, 0.0)
            poses = []
            for qq in (q, q + dq):
                plant.SetPositions(context, qq)
                poses.append({b: plant.EvalBodyPoseInWorld(context, bodies[b]) for b in points})
            bound = bounds.displacement_bound(dq)
            for b, pts in points.items():
                moved = np.linalg.norm(poses[1][b].multiply(pts.T).T - poses[0][b].multiply(pts.T).T, axis=1).max()
                assert moved <= bound[cols[b]] + 1e-12, (name, b, moved, bound[cols[b]], q, dq)
                if bound[cols[b]] > 0:
                    worst = max(worst, moved / bound[cols[b]])
    assert worst > 0.9  # the bounds are not vacuous: some motions come close to them


def _trajectory(cell, segment, planner="rrtconnect", seed=0):
    cmp = run_comparison(cell, [planner], segment=segment, trials=1, seed=seed, time_limit=5.0, simplify=True, progress=False)
    assert cmp.records[0].success, cmp.records[0].failure
    return cmp.trajectories[(planner, 0)], cmp.tasks[0]


def test_speed_bounds_hold_between_their_pieces(cell):
    traj, _ = _trajectory(cell, 2)
    smooth = smooth_with_ruckig(traj, cell.velocity_limits, cell.acceleration_limits, cell.jerk_limits)
    for tr in (traj, smooth):
        times, bounds = tr.speed_bounds()
        assert times[0] == 0.0 and times[-1] == pytest.approx(tr.duration) and np.all(np.diff(times) > 0)
        t = np.unique(np.concatenate([np.linspace(0, tr.duration, 20_001), times]))
        piece = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(bounds) - 1)
        speed = np.abs(tr.velocities(t))
        assert np.all(speed <= bounds[piece] + 1e-9)
        left = np.clip(piece - 1, 0, None)  # a piece's end belongs to it too
        at_ends = np.isin(t, times)
        assert np.all(speed[at_ends] <= bounds[left[at_ends]] + 1e-9)
        assert np.max(speed / np.maximum(bounds[piece], 1e-12)) > 0.9  # and they are tight


def _wire_across(cell, traj, query):
    """A 1 mm wire, 3 cm long, across a robot body's motion halfway between two consecutive
    samples of the dense check, 0.02-0.1 mm deep into the arm there, touching no sample: found by
    moving it in from outside until it meets the arm."""
    t, qs = dense_samples(cell, traj)
    plant, inspector = cell.plant, cell.inspector
    context = plant.CreateDefaultContext()
    steps = np.linalg.norm(np.diff(qs, axis=0), axis=1)
    for i in np.argsort(-steps)[:10]:
        tm = 0.5 * (t[i] + t[i + 1])
        qm = traj.positions(np.array([tm]))[0]
        for b in plant.GetBodyIndices(cell.arm_instance):
            body = plant.get_body(b)
            for g in plant.GetCollisionGeometriesForBody(body):
                c = inspector.GetPoseInFrame(g).translation()
                where = []
                for qq in (qs[i], qm, qs[i + 1]):
                    plant.SetPositions(context, qq)
                    where.append(plant.EvalBodyPoseInWorld(context, body).multiply(c))
                v = where[2] - where[0]
                if np.linalg.norm(v) < 1e-6:
                    continue
                v = v / np.linalg.norm(v)
                e1 = np.cross(v, [0.0, 0.0, 1.0]) if abs(v[2]) < 0.9 else np.cross(v, [1.0, 0.0, 0.0])
                e1 /= np.linalg.norm(e1)
                e2 = np.cross(v, e1)
                for angle in np.radians([0, 45, 90, 135]):
                    axis = np.cos(angle) * e1 + np.sin(angle) * e2  # across the motion
                    n = np.cross(axis, v)
                    rpy = tuple(RollPitchYaw(RotationMatrix.MakeFromOneVector(axis, 2)).vector())

                    def wire_at(s, centre=where[1], n=n, rpy=rpy):
                        return FixedObject("wire", Shape("cylinder", (0.0005, 0.03)), ObjectPose(tuple(centre + s * n), rpy))

                    def hit(s, qm=qm):
                        return cell.in_collision(qm, query.with_fixed(wire_at(s)))

                    lo, hi = 0.0, 0.3
                    if not hit(lo) or hit(hi):
                        continue
                    for _ in range(30):
                        mid = 0.5 * (lo + hi)
                        lo, hi = (mid, hi) if hit(mid) else (lo, mid)
                    for depth in (1e-4, 5e-5, 2e-5):
                        wire = wire_at(lo - depth)
                        if hit(lo - depth) and not cell.in_collision_batch(qs, query.with_fixed(wire)).any():
                            return wire, tm
    raise AssertionError("no placement of the wire between two samples")


@pytest.mark.slow  # times and certifies for seconds
def test_a_thin_wire_between_the_dense_samples_is_refused_and_a_near_sphere_is_proven(cell):
    traj, task = _trajectory(cell, 1)
    query = task.query(cell)
    assert certify_trajectory(cell, traj, query).proven
    wire, tm = _wire_across(cell, traj, query)
    wq = query.with_fixed(wire)
    _, qs = dense_samples(cell, traj)
    assert not cell.in_collision_batch(qs, wq).any()  # today's dense check passes it
    assert cell.in_collision(traj.positions(np.array([tm]))[0], wq)  # yet the arm crosses the wire
    cert = certify_trajectory(cell, traj, wq)
    assert not cert.proven and cert.time <= tm + 1e-9
    assert cert.clearance < FLOOR and "wire" in cert.reason, cert

    # A sphere beside the motion, moved out along +z until the arm keeps 1.5-3 mm from it at
    # every 1 kHz sample: a free trajectory near an obstacle is proven, its clearance ~ the gap.
    fine = traj.positions(np.linspace(0.0, traj.duration, int(traj.duration * 1000) + 1))
    centre = np.array(wire.X_WO.xyz)

    def gap(h: float) -> float:
        ball = FixedObject("ball", Shape("sphere", (0.005,)), ObjectPose(tuple(centre + [0, 0, h])))
        bq = query.with_fixed(ball)
        return min(float(np.min(cell.robot_distances(q, bq, 0.05)[2], initial=0.05)) for q in fine), bq

    lo, hi = 0.0, 0.3
    for _ in range(30):
        h = 0.5 * (lo + hi)
        d, bq = gap(h)
        if d < 0.0015:
            lo = h
        elif d > 0.003:
            hi = h
        else:
            break
    assert 0.0015 <= d <= 0.003
    near = certify_trajectory(cell, traj, bq)
    assert near.proven, near
    assert 0.0 < near.clearance <= d + 1e-9


def test_a_colliding_trajectory_is_not_proven(cell):
    from planning.pipeline.timing import time_parameterize

    task = load_test_set(1, cell=cell)[0]
    traj = time_parameterize(np.array([task.start_q, task.goal_q]), cell.velocity_limits, cell.acceleration_limits)
    cert = certify_trajectory(cell, traj, task.query(cell))  # the straight move hits the beam
    assert not cert.proven and cert.clearance < FLOOR and cert.pair is not None


@pytest.mark.slow  # a comparison on every move of both cells
@pytest.mark.parametrize("name", ["textile", "machine-tending"])
def test_every_success_is_certified_and_free_at_fine_samples(cell, tending, name):
    c = _cells(cell, tending)[name]
    for move in c.config.moves:
        cmp = run_comparison(
            c, ["rrtconnect", "spline", "prm"], segment=move.number, trials=3, seed=23, time_limit=5.0, simplify=True, progress=False
        )
        for r in cmp.records:
            assert r.failure_kind != "certificate_disagrees"
            assert r.success <= r.certified, (r.planner, r.failure)
            if r.success:
                assert 0.0 < r.certified_clearance and r.certificate_queries > 0
                traj, task = cmp.trajectories[(r.planner, r.trial)], cmp.tasks[r.trial]
                _, qs = dense_samples(c, traj, resolution=0.002)
                assert not c.in_collision_batch(qs, task.query(c)).any()


def test_jerk_limited_trajectories_are_certified_and_the_outputs_hold_the_certificate(cell, tmp_path):
    from planning.compare import format_table, summarize, write_results

    cmp = run_comparison(cell, ["rrtconnect"], segment=2, trials=2, seed=5, time_limit=5.0, simplify=True, progress=False, timing="ruckig")
    for r in cmp.records:
        assert r.success and r.certified, r.failure
        assert 0.0 < r.certified_clearance <= 0.1 and r.certificate_queries > 0
        assert r.certificate_time > 0 and r.dense_check_time > 0
    table = format_table(summarize(cmp))
    assert "certified" in table.splitlines()[0] and " 2/2 " in table.splitlines()[2]
    import json
    import sqlite3

    paths = write_results(cmp, tmp_path)
    rows = json.loads(paths["json"].read_text())["records"]
    assert all(r["certified"] is True and r["certificate_queries"] > 0 for r in rows)
    assert "certified_clearance" in paths["csv"].read_text().splitlines()[0]
    con = sqlite3.connect(paths["sqlite"])
    try:
        assert [c for (c,) in con.execute("SELECT certified FROM runs")] == [1, 1]
    finally:
        con.close()


def test_the_reaches_use_up_a_budget_and_no_more(cell):
    """The advancement's forward and backward reaches (the certificate's step rule): over
    [t_q, reach] no pair type closes by more than its budget, and just past the reach one does
    (or the reach is the trajectory's end), on a TOPP-RA trajectory through a bend and on a
    straight one timed in closed form; the closing recomputed here from the speed bounds."""
    from planning.pipeline.certificate import _ClosingBounds
    from planning.pipeline.timing import time_parameterize

    rng = np.random.default_rng(11)
    task = load_test_set(2, cell=cell)[0]
    bounds = motion_bounds(cell, task.query(cell).attached)
    n = len(bounds.body_indices)
    table = bounds.coefficient_table.reshape(n * (n + 1), -1)
    mid = 0.5 * (task.start_q + task.goal_q) + 0.3
    for wp in (np.array([task.start_q, mid, task.goal_q]), np.array([task.start_q, task.goal_q])):
        traj = time_parameterize(wp, cell.velocity_limits, cell.acceleration_limits)
        times, w = traj.speed_bounds()
        closing = _ClosingBounds(bounds, times, w, 0.05)
        rates = np.vstack([table @ w.T, (table @ w.T).max(axis=0)])  # the unlisted type last

        def closed(kind: int, t0: float, t1: float, times=times, rates=rates) -> float:
            overlap = np.clip(np.minimum(times[1:], t1) - np.maximum(times[:-1], t0), 0.0, None)
            return float(rates[kind] @ overlap)

        for _ in range(200):
            t_q = float(rng.uniform(0.0, traj.duration))
            kinds = [int(k) for k in rng.choice(len(rates) - 1, 3, replace=False)] + [closing.unlisted]
            budget = {k: float(rng.uniform(1e-4, 0.05)) for k in kinds}
            fwd, back = closing.reach_forward(t_q, budget), closing.reach_back(t_q, budget)
            assert back <= t_q <= fwd
            for k, room in budget.items():
                assert closed(k, t_q, fwd) <= room + 1e-12 and closed(k, back, t_q) <= room + 1e-12
            assert fwd == traj.duration or any(closed(k, t_q, fwd + 1e-6) > room for k, room in budget.items())
            assert back == 0.0 or any(closed(k, back - 1e-6, t_q) > room for k, room in budget.items())


@pytest.mark.slow  # certifies segments for seconds
def test_a_segment_is_proven_to_keep_its_margin_or_refused(cell):
    """certify_segment, the shortcutter's edge check: a free straight edge is proven with a
    2.5 mm margin and keeps it at 0.001 rad samples; an edge through the beam, and one across
    a 1 mm wire that lies between two samples of its straight trajectory's dense check, are
    refused with the pair named; bad input is refused."""
    from planning.cell.model import ConfigurationError
    from planning.pipeline.timing import time_parameterize

    margin = 0.0025
    task = next(
        t for t in load_test_set(2, cell=cell)[:10] if certify_segment(cell, t.start_q, t.goal_q, t.query(cell), margin=margin).proven
    )
    query, free = task.query(cell), (task.start_q, task.goal_q)
    cert = certify_segment(cell, *free, query, margin=margin)
    assert cert.queries > 1 and cert.clearance >= margin + FLOOR and cert.time == pytest.approx(np.linalg.norm(free[1] - free[0]))
    n = int(np.ceil(np.linalg.norm(free[1] - free[0]) / 0.001))
    for k in range(n + 1):
        q = free[0] + (free[1] - free[0]) * k / n
        assert float(np.min(cell.robot_distances(q, query.with_margin(0.0), 0.05)[2], initial=0.05)) >= margin

    beam = load_test_set(1, cell=cell)[0]  # its straight move hits the beam
    hit = certify_segment(cell, beam.start_q, beam.goal_q, beam.query(cell), margin=margin)
    assert not hit.proven and hit.pair is not None and hit.clearance < margin + FLOOR and "along the segment" in hit.reason

    traj = time_parameterize(np.array(free), cell.velocity_limits, cell.acceleration_limits)  # on the segment
    wire, tm = _wire_across(cell, traj, query)
    crossed = certify_segment(cell, *free, query.with_fixed(wire))
    assert not crossed.proven and "wire" in crossed.reason, crossed

    with pytest.raises(ValueError, match="margin"):
        certify_segment(cell, *free, query, margin=-0.001)
    with pytest.raises(ConfigurationError):
        certify_segment(cell, free[0], cell.upper_limits + 1.0, query)


def test_motion_bounds_hold_across_a_prismatic_joint():
    """A revolute base with a radial slide (tests/cells/slide): turning the base moves the hand
    by its radius with the slide run out, not at home; the bounds hold on sampled motions
    anywhere within the limits."""
    from pathlib import Path

    c = Cell(Path(__file__).resolve().parent / "cells" / "slide")
    bounds = motion_bounds(c)
    rng = np.random.default_rng(11)
    points = _body_points(c, None, rng)
    cols = {b: i for i, b in enumerate(bounds.body_indices)}
    plant = c.plant
    context = plant.CreateDefaultContext()
    bodies = {int(b): plant.get_body(b) for b in plant.GetBodyIndices(c.arm_instance)}
    hand = int(plant.GetBodyByName("hand", c.arm_instance).index())
    # The hand's corner runs out to 0.1 + 0.5 + 0.025 m from the turn axis: the turn's bound is at least that.
    assert bounds.r[0, cols[hand]] >= np.hypot(0.625, 0.025)
    worst = 0.0
    for k in range(2000):
        q = rng.uniform(c.lower_limits, c.upper_limits)
        q2 = np.clip(q + rng.uniform(-0.4, 0.4, 2), c.lower_limits, c.upper_limits)
        if k % 2:
            q2[1] = q[1]  # the turn alone, at any extension
        poses = []
        for qq in (q, q2):
            plant.SetPositions(context, qq)
            poses.append({b: plant.EvalBodyPoseInWorld(context, bodies[b]) for b in points})
        bound = bounds.displacement_bound(q2 - q)
        for b, pts in points.items():
            moved = np.linalg.norm(poses[1][b].multiply(pts.T).T - poses[0][b].multiply(pts.T).T, axis=1).max()
            assert moved <= bound[cols[b]] + 1e-12, (b, moved, bound[cols[b]], q, q2)
            worst = max(worst, moved / bound[cols[b]]) if bound[cols[b]] > 0 else worst
    assert worst > 0.5  # not vacuous


def test_a_joint_the_bounds_do_not_cover_is_refused_by_name(tmp_path):
    """A universal joint (two positions) in an SDF arm is refused when the cell loads, naming the
    joint and its type (it ended in an IndexError in the motion bounds)."""
    import shutil
    from pathlib import Path

    d = tmp_path / "wrist"
    shutil.copytree(Path(__file__).resolve().parent / "cells" / "slide", d)
    (d / "wrist_arm.sdf").write_text("""<?xml version="1.0"?>
<sdf version="1.7"><model name="wrist_arm">
  <link name="base_link"><collision name="c"><pose>0 0 0.05 0 0 0</pose><geometry><box><size>0.1 0.1 0.1</size></box></geometry></collision></link>
  <link name="hand"><pose>0 0 0.3 0 0 0</pose>
    <inertial><mass>1</mass><inertia><ixx>0.01</ixx><iyy>0.01</iyy><izz>0.01</izz></inertia></inertial>
    <collision name="c"><pose>0 0 0.05 0 0 0</pose><geometry><box><size>0.05 0.05 0.1</size></box></geometry></collision></link>
  <frame name="tip" attached_to="hand"><pose relative_to="hand">0 0 0.1 0 0 0</pose></frame>
  <joint name="wrist" type="universal"><parent>base_link</parent><child>hand</child>
    <axis><xyz>1 0 0</xyz><limit><lower>-1</lower><upper>1</upper><velocity>1</velocity></limit></axis>
    <axis2><xyz>0 1 0</xyz><limit><lower>-1</lower><upper>1</upper><velocity>1</velocity></limit></axis2></joint>
</model></sdf>
""")
    yml = d / "cell.yaml"
    yml.write_text(
        yml.read_text().replace("arm_model: slide_arm.urdf", "arm_model: wrist_arm.sdf").replace("out: [90.0, 0.0]", "out: [20.0, 10.0]")
    )
    from planning.errors import CellModelError

    with pytest.raises(CellModelError, match=r"joint wrist is a universal joint \(2 positions\)"):
        Cell(d)


def test_a_slides_entries_of_the_deg_lists_are_metres(tmp_path):
    """A prismatic joint's entry in home_deg, configurations_deg and ik.nominal_deg is its
    position in m, not degrees converted to rad (0.3 m read as 0.0052 m before)."""
    import shutil
    from pathlib import Path

    d = tmp_path / "slide"
    shutil.copytree(Path(__file__).resolve().parent / "cells" / "slide", d)
    yml = d / "cell.yaml"
    text = yml.read_text().replace("home_deg: [0.0, 0.0]", "home_deg: [10.0, 0.3]").replace("out: [90.0, 0.0]", "out: [90.0, 0.45]")
    yml.write_text(text + "ik:\n  nominal_deg: [45.0, 0.25]\n")
    c = Cell(d)
    assert c.home == pytest.approx([np.radians(10.0), 0.3])
    assert c.config.configurations["out"] == pytest.approx([np.pi / 2, 0.45])
    assert c.config.ik_nominal == pytest.approx([np.pi / 4, 0.25])
    assert c.tcp_position(c.home)[:2] == pytest.approx(
        c.tcp_position(np.array([np.radians(10.0), 0.0]))[:2] + 0.3 * np.array([np.cos(np.radians(10.0)), np.sin(np.radians(10.0))]),
        abs=1e-9,
    )


def test_an_end_closer_than_the_floor_is_proven_at_half_its_clearance(cell):
    """A motion that ends 0.03-0.07 mm from the beam (as a benchmark's grasp ends beside its
    object) is proven: the floor falls to half the end's clearance; at FLOOR it never could be."""
    from helpers_planners import configuration_at_clearance

    from planning.pipeline.certificate import end_floor
    from planning.pipeline.timing import time_parameterize

    task = load_test_set(1, cell=cell)[0]
    query = task.query(cell)
    a = task.start_q  # the straight move to the goal hits the beam
    end, d = configuration_at_clearance(cell, a, task.goal_q, query, 3e-5, 7e-5)
    assert end_floor(cell, a, end, query) == pytest.approx(0.5 * d, rel=1e-6)
    traj = time_parameterize(np.array([a, end]), cell.velocity_limits, cell.acceleration_limits)
    cert = certify_trajectory(cell, traj, query)
    assert cert.proven and 0.0 < cert.clearance <= d + 1e-9, cert
    assert not certify_trajectory(cell, traj, query, floor=FLOOR).proven
