"""Drawing the cell's named data in Drake's Meshcat: regions, the bobbin, goal frames.

The arm and the static cell are drawn by the ``MeshcatVisualizer`` inside the
:class:`~planning.cell.TextileCell` diagram (``TextileCell(meshcat=...)``); the objects here are
the ones that live outside the model files (they move with the task). Paths are under
``/cell/``.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Cylinder, Meshcat, Rgba
from pydrake.math import RigidTransform, RotationMatrix

from planning.cell import BobbinMode, TextileCell
from planning.cell_config import Region

REGION_COLORS = {1: Rgba(0.2, 0.6, 1.0, 0.35), 2: Rgba(0.2, 0.9, 0.3, 0.35)}
BOBBIN_COLOR = Rgba(0.95, 0.92, 0.75, 1.0)
BORE_COLOR = Rgba(0.1, 0.1, 0.1, 1.0)


def draw_region(meshcat: Meshcat, path: str, region: Region, rgba: Rgba, thickness: float = 0.004) -> None:
    """A translucent box for a region (a flat region is drawn ``thickness`` m tall, on top)."""
    size = np.maximum(region.high - region.low, [1e-3, 1e-3, thickness])
    center = (region.low + region.high) / 2 + [0.0, 0.0, size[2] / 2]
    meshcat.SetObject(path, Box(*size), rgba)
    meshcat.SetTransform(path, RigidTransform(center))


def draw_bobbin(meshcat: Meshcat, path: str, cell: TextileCell, X_WB: RigidTransform) -> None:
    """The bobbin (with its bore drawn darker) with its centre at pose ``X_WB``."""
    spec = cell.config.bobbin
    meshcat.SetObject(f"{path}/body", Cylinder(spec.radius, spec.height), BOBBIN_COLOR)
    meshcat.SetObject(f"{path}/bore", Cylinder(spec.bore_radius, spec.height * 1.01), BORE_COLOR)
    meshcat.SetTransform(path, X_WB)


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


def set_overview_camera(meshcat: Meshcat) -> None:
    """Point Meshcat's camera at the whole cell from the front-right."""
    meshcat.SetCameraPose(*OVERVIEW_CAMERA)


def draw_cell_data(cell: TextileCell, meshcat: Meshcat) -> None:
    """Both regions of the cell."""
    draw_region(meshcat, "/cell/region_1", cell.config.region_1, REGION_COLORS[1])
    draw_region(meshcat, "/cell/region_2", cell.config.region_2, REGION_COLORS[2])


def draw_bobbin_state(cell: TextileCell, meshcat: Meshcat, q: np.ndarray) -> None:
    """The bobbin as the cell's collision model has it (resting, or in the claw at ``q``)."""
    state = cell.bobbin
    if state.mode is BobbinMode.ABSENT:
        meshcat.Delete("/cell/bobbin")
        return
    if state.mode is BobbinMode.HELD:
        X = cell.held_bobbin_pose(q)
    else:
        X = RigidTransform(state.base_center + [0.0, 0.0, cell.config.bobbin.height / 2])
    # Drake's Cylinder is along z; the bobbin stands along z of X.
    draw_bobbin(meshcat, "/cell/bobbin", cell, X)
