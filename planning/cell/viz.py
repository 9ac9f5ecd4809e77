"""Drawing the cell's named data in Drake's Meshcat: spot boxes, objects, goal frames.

The arm and the static cell are drawn by the ``MeshcatVisualizer`` inside the
:class:`~planning.cell.model.Cell` diagram (``Cell(meshcat=...)``); the objects here are
the ones that live outside the model files (they move with the task). Paths are under
``/cell/``.
"""

from __future__ import annotations

import sys

import numpy as np
from pydrake.geometry import Box, Cylinder, Meshcat, MeshcatParams, Rgba, Role
from pydrake.math import RigidTransform, RotationMatrix

from planning.cell import textile
from planning.cell.model import Cell
from planning.cell.moves import SpotBox
from planning.cell.query import CellQuery
from planning.sockets import is_loopback

#: Meshcat's default bind address here: the loopback interface only. (Drake's own default,
#: ``"*"``, listens on every interface, and Meshcat has no authentication.)
DEFAULT_MESHCAT_HOST = "127.0.0.1"


def start_meshcat(host: str = DEFAULT_MESHCAT_HOST, port: int | None = None) -> Meshcat:
    """A Meshcat server bound to ``host`` (default loopback only) on ``port`` (1024-65535, 0 for
    any free one; default 7000 or the next free one). Binding to any other address (``"*"``, ``0.0.0.0``, a LAN address)
    lets every machine that can reach it see and drive the viewer, without a password: that
    prints a warning on stderr."""
    if not is_loopback(host):
        print(
            f"warning: Meshcat will listen on {host!r}, reachable from other machines and without "
            f"authentication; use the default {DEFAULT_MESHCAT_HOST} unless you mean it.",
            file=sys.stderr,
        )
    if port is not None and not (int(port) == 0 or 1024 <= int(port) <= 65535):
        raise ValueError(f"Meshcat port {port}: give one from 1024 to 65535, or 0 for any free one (Drake ends the process on others).")
    params = MeshcatParams()
    params.host = host
    if port is not None:
        params.port = int(port)
    return Meshcat(params)


def deliver_replay(meshcat: Meshcat, what: str, *, html=None, serve: bool = False, say=print) -> None:
    """Write the replay recorded in ``meshcat`` to the HTML file ``html`` (atomically) and/or
    serve it live until Ctrl-C; ``say`` gets a line for each, naming ``what`` was replayed."""
    if html is not None:
        from planning.files import write_atomic

        write_atomic(html, meshcat.StaticHtml())
        say(f"{what}: {html}")
    if serve:
        say(f"{what} served at {meshcat.web_url()}  (open Controls > Animation to play; Ctrl-C to stop)")
        serve_until_interrupted()


def serve_until_interrupted(poll: float = 1.0) -> None:
    """Keep this process (and the Meshcat servers it holds) alive until Ctrl-C or SIGTERM."""
    import time

    from planning.interrupts import interruptible

    try:
        with interruptible():
            while True:
                time.sleep(poll)
    except KeyboardInterrupt:
        pass


#: Colours of the spot boxes, in the order the cell lists its spots.
SPOT_COLORS = [Rgba(0.2, 0.6, 1.0, 0.35), Rgba(0.2, 0.9, 0.3, 0.35), Rgba(0.9, 0.6, 0.2, 0.35), Rgba(0.7, 0.3, 0.9, 0.35)]
OBJECT_COLOR = Rgba(0.95, 0.92, 0.75, 1.0)
BORE_COLOR = Rgba(0.1, 0.1, 0.1, 1.0)


def draw_spot_box(meshcat: Meshcat, path: str, box: SpotBox, rgba: Rgba, thickness: float = 0.004) -> None:
    """A translucent box for a spot's box (a flat one is drawn ``thickness`` m tall, on top)."""
    size = np.maximum(box.high - box.low, [1e-3, 1e-3, thickness])
    center = (box.low + box.high) / 2 + [0.0, 0.0, size[2] / 2]
    meshcat.SetObject(path, Box(*size), rgba)
    meshcat.SetTransform(path, RigidTransform(center))


def draw_object(meshcat: Meshcat, path: str, cell: Cell, name: str, X_WO: RigidTransform) -> None:
    """The cell's object ``name`` (its collision shape) with its frame at ``X_WO``; the
    textile cell's bobbin with its bore drawn darker."""
    meshcat.SetObject(f"{path}/body", cell.config.objects[name].shape.drake(), OBJECT_COLOR)
    layout = cell.config.textile
    if name == textile.OBJECT and layout is not None:
        meshcat.SetObject(f"{path}/bore", Cylinder(layout.bore_radius, layout.bobbin_height * 1.01), BORE_COLOR)
    meshcat.SetTransform(path, X_WO)


def draw_frame(meshcat: Meshcat, path: str, X_WF: RigidTransform, length: float = 0.08, radius: float = 0.004) -> None:
    """An RGB triad (x red, y green, z blue) for frame F at pose ``X_WF``."""
    colors = [Rgba(1, 0, 0, 1), Rgba(0, 1, 0, 1), Rgba(0, 0, 1, 1)]
    rotations = [RotationMatrix.MakeYRotation(np.pi / 2), RotationMatrix.MakeXRotation(-np.pi / 2), RotationMatrix()]
    for axis, (rgba, R) in enumerate(zip(colors, rotations)):
        offset = np.zeros(3)
        offset[axis] = length / 2
        meshcat.SetObject(f"{path}/{'xyz'[axis]}", Cylinder(radius, length), rgba)
        meshcat.SetTransform(f"{path}/{'xyz'[axis]}", RigidTransform(R, offset))
    meshcat.SetTransform(path, X_WF)


#: Camera for overview pictures: front-right of the work area, looking at the table (W, m).
OVERVIEW_CAMERA = (np.array([-1.9, -1.5, 1.2]), np.array([-0.3, 0.0, 0.15]))


#: Camera for replays: closer, on the work area (W, m).
REPLAY_CAMERA = (np.array([-1.45, -1.05, 0.95]), np.array([-0.35, 0.1, 0.2]))


def set_overview_camera(meshcat: Meshcat, camera: tuple[np.ndarray, np.ndarray] = OVERVIEW_CAMERA) -> None:
    """Point Meshcat's camera (position, target; W, m); default: the whole cell, front-right."""
    meshcat.SetCameraPose(*camera)


def draw_cell_data(cell: Cell, meshcat: Meshcat) -> None:
    """The cell's spot boxes (where its moves' endpoints and objects are drawn)."""
    for k, (name, box) in enumerate(cell.config.spots.items()):
        draw_spot_box(meshcat, f"/cell/spot_{name}", box, SPOT_COLORS[k % len(SPOT_COLORS)])


def object_poses(cell: Cell, query: CellQuery, q: np.ndarray) -> dict[str, tuple[str, RigidTransform]]:
    """The objects of a task's query at configuration ``q`` (rad): path name -> (the cell's
    object name, X_WO): each standing object where it stands, a carried one in the tool."""
    out = {}
    for k, fixed in enumerate(query.fixed):
        out[f"standing{k}"] = (fixed.name, fixed.X_WO.transform())
    if query.attached is not None:
        name = query.attached.name.removesuffix("(held)")
        out["carried"] = (name, cell.tcp_pose(q) @ query.attached.X_TO.transform())
    return out


def draw_task_objects(cell: Cell, meshcat: Meshcat, q: np.ndarray, task) -> None:
    """The objects of ``task`` (its move's standing and carried ones) with the arm at ``q`` (rad)."""
    meshcat.Delete("/cell/objects")
    for path, (name, X_WO) in object_poses(cell, task.query(cell), q).items():
        draw_object(meshcat, f"/cell/objects/{path}", cell, name, X_WO)


#: Colours of the planners' TCP traces, in order.
TRACE_COLORS = [
    Rgba(0.90, 0.10, 0.10, 1),
    Rgba(0.10, 0.45, 0.90, 1),
    Rgba(0.10, 0.70, 0.20, 1),
    Rgba(0.95, 0.60, 0.05, 1),
    Rgba(0.60, 0.20, 0.80, 1),
    Rgba(0.05, 0.75, 0.75, 1),
    Rgba(0.50, 0.50, 0.50, 1),
    Rgba(0.85, 0.30, 0.60, 1),
]


def draw_ghost(cell: Cell, meshcat: Meshcat, path: str, q: np.ndarray, rgba: Rgba) -> None:
    """A translucent copy of the arm (its illustration geometry) at configuration ``q``.

    The geometry comes from the cell's own SceneGraph, so the ghost is the same model as the
    arm; only the arm's moving bodies are drawn (the base and the static cell are not).
    """
    plant = cell.plant
    q = cell.check_configuration(q)
    inspector = cell.inspector
    arm_bodies = {plant.get_body(i).name() for i in plant.GetBodyIndices(cell.arm_instance)}
    for k, gid in enumerate(inspector.GetAllGeometryIds(Role.kIllustration)):
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
        if body is None or body.name() not in arm_bodies or body.name() == cell.config.base_frame:
            continue
        X_WG = cell.frame_pose(q, body.body_frame().name()) @ inspector.GetPoseInFrame(gid)
        meshcat.SetObject(f"{path}/g{k}", inspector.GetShape(gid), rgba)
        meshcat.SetTransform(f"{path}/g{k}", X_WG)


def draw_tcp_trace(cell: Cell, meshcat: Meshcat, path: str, qs: np.ndarray, rgba: Rgba, width: float = 3.0) -> np.ndarray:
    """The TCP's path (W, m) through configurations ``qs`` as a line; returns its points (n, 3)."""
    points = np.array([cell.tcp_position(q) for q in qs])
    meshcat.SetLine(path, points.T, width, rgba)
    return points


def record_replay(cell: Cell, items: list, *, fps: float = 30.0, pause: float = 0.5, ghosts: tuple[float, ...] = (0.5,)) -> float:
    """Record the trajectories ``items`` one after the other as a Meshcat animation.

    ``items`` are ``(label, task, trajectory)`` triples; each planner's TCP trace is drawn as a
    coloured line under ``/replay/<label>``, with a translucent ghost of the arm at each
    fraction of its duration in ``ghosts``; the bobbin follows the task's state (in the claw in
    segment 2). The animation slider in Meshcat's controls plays it back. Returns the
    animation's length (s).
    """
    meshcat = cell.meshcat
    if meshcat is None:
        raise RuntimeError("record_replay needs a Cell built with meshcat=.")
    draw_cell_data(cell, meshcat)
    meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    t0 = 0.0
    for k, (label, task, traj) in enumerate(items):
        ts = np.arange(0.0, traj.duration + 1.0 / fps, 1.0 / fps)
        qs = traj.positions(ts)
        color = TRACE_COLORS[k % len(TRACE_COLORS)]
        draw_tcp_trace(cell, meshcat, f"/replay/{label}/tcp_trace", qs, color)
        for g, frac in enumerate(ghosts):
            q_ghost = traj.positions(np.array([frac * traj.duration]))[0]
            draw_ghost(cell, meshcat, f"/replay/{label}/ghost{g}", q_ghost, Rgba(color.r(), color.g(), color.b(), 0.25))
        draw_frame(meshcat, "/cell/goal", task.goal_pose)
        query = task.query(cell)
        for t, q in zip(ts, qs):
            cell.publish(q, time=t0 + t)
            _record_objects(cell, meshcat, q, t0 + t, query)
        t0 += traj.duration + pause
    meshcat.StopRecording()
    meshcat.PublishRecording()
    return t0


def _record_objects(cell: Cell, meshcat: Meshcat, q: np.ndarray, t: float, query: CellQuery) -> None:
    for path, (name, X_WO) in object_poses(cell, query, q).items():
        full = f"/cell/objects/{path}"
        if not meshcat.HasPath(f"{full}/body"):
            draw_object(meshcat, full, cell, name, RigidTransform())
        meshcat.SetTransform(full, X_WO, time_in_recording=t)
