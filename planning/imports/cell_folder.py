"""An imported cell folder: the robot copied in (:mod:`planning.imports.robot`), an empty scene,
``cell.yaml`` with one published move per problem set, and each move's test set holding its
published problems (:mod:`planning.imports.moveit`), each task with its own obstacles.

A problem is valid as the benchmark's is: its start and goal free of contact. A problem whose
start or goal is in collision in the imported geometry is kept as it is published; the
comparison reports it as ``invalid_start`` or ``invalid_goal``. The searching planners keep the
imported cell's planning margin (:data:`IMPORTED_PLANNING_MARGIN`) everywhere else and
:data:`IMPORTED_SELF_MARGIN` between the arm's own links, and near an end that is free but closer
than that (:data:`planning.planners.validity.END_RELAX_RADIUS`) half the end's own clearance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from planning.cell.fingerprint import FINGERPRINT_KEY
from planning.errors import CellModelError
from planning.imports.moveit import MoveItProblem
from planning.imports.robot import ImportedRobot

#: The planning margin (m) of an imported cell: less than the shipped cells' 10 mm, as the field's
#: problem sets are judged at contact (a cage's bars, a shelf's boards, grasps beside their
#: objects), and enough for the certificate to prove the paths (its floor is 0.1 mm). On the
#: Panda's `cage`, rrtconnect-fast solved 99 of 100 at 2 mm, 90 at 10 mm, every success certified.
IMPORTED_PLANNING_MARGIN = 0.002
#: The clearance (m) an imported cell's planners keep between the arm's own links: without it the
#: anytime planners' shortest paths fold the UR5's forearm onto its wrist to within 0.1 mm (9 of
#: AORRTC's 77 `table_under_pick` paths), closer than the certificate proves.
IMPORTED_SELF_MARGIN = 0.001
#: The scene every imported problem's obstacles are added to: nothing but the world.
EMPTY_SCENE = """<?xml version="1.0"?>
<sdf version="1.9">
  <model name="scene">
    <static>true</static>
    <link name="scene_base"/>
  </model>
</sdf>
"""


@dataclass(frozen=True)
class ImportSource:
    """Where an import came from, for ``cell.yaml``'s header and the test sets' ``meta``."""

    description: str  # e.g. "MotionBenchMaker's Panda problems (vamp-planner 0.6.4)"
    command: str  # the command that remakes the folder
    licence: str  # of the data and models


def _yaml_header(source: ImportSource, robot: ImportedRobot) -> str:
    return (
        f"# Imported by `{source.command}`: {source.description}.\n"
        f"# Licence of the data and models: {source.licence}.\n"
        f"# The robot's root link {robot.root_link} is W; units m and rad, except keys ending in _deg.\n"
        "# A problem is valid when its start and goal are free of contact (the benchmark's validity); the planners\n"
        "# keep planning_margin elsewhere, and near an end closer than that, half the end's own clearance.\n"
    )


def write_cell(
    out: Path,
    robot: ImportedRobot,
    sets: dict[str, list[MoveItProblem]],
    *,
    home: dict[str, float],
    acceleration_limits: dict[str, float],
    source: ImportSource,
) -> Path:
    """Write ``cell.yaml``, the scene and one test set per problem set into ``out`` (which holds
    the robot already); ``home`` and ``acceleration_limits`` by joint (rad, rad/s^2). Returns
    ``out``.

    Raises:
        CellModelError: a problem names joints the group does not have, or lacks one of them.
    """
    from planning.cell.model import Cell
    from planning.tasks import Task, save_tasks

    out = Path(out)
    joints = robot.joints
    (out / "scene.sdf").write_text(EMPTY_SCENE)
    cell_yaml = {
        "arm_model": robot.urdf.as_posix(),
        "environment_model": "scene.sdf",
        "tcp_frame": robot.tip_link,
        "base_frame": robot.root_link,
        "home_deg": [round(math.degrees(home[j]), 6) for j in joints],
        "acceleration_limits": [float(acceleration_limits[j]) for j in joints],
        "tool_down_rpy_deg": [180.0, 0.0, 0.0],
        "planning_margin": IMPORTED_PLANNING_MARGIN,
        "planning_self_margin": IMPORTED_SELF_MARGIN,
        "moves": [{"name": name, "tasks": "published", "reward_route": "straight"} for name in sets],
    }
    (out / "cell.yaml").write_text(_yaml_header(source, robot) + yaml.safe_dump(cell_yaml, sort_keys=False, width=140))
    cell = Cell(out)
    if cell.joint_names != joints:
        raise CellModelError(f"{out}: the cell's joints {cell.joint_names} are not the planning group's {joints}.")
    for number, (name, problems) in enumerate(sets.items(), 1):
        tasks = []
        for p in problems:
            start, goal = _ordered(p.start, joints, p.name, "start"), _ordered(p.goal, joints, p.name, "goal")
            tasks.append(Task(number, f"{name}-{p.name}", start, cell.tcp_pose(goal), goal, np.zeros((0, 3)), 0, p.obstacles))
        meta = {
            "segment": number,
            "n": len(tasks),
            "source": source.description,
            "command": source.command,
            FINGERPRINT_KEY: cell.fingerprint,
        }
        save_tasks(tasks, cell.config.test_set_dir / f"segment_{number}.json", **meta)
    return out


def _ordered(values: dict[str, float], joints: tuple[str, ...], problem: str, which: str) -> np.ndarray:
    missing = [j for j in joints if j not in values]
    if missing:
        raise CellModelError(f"problem {problem}: its {which} gives no position for {', '.join(missing)}.")
    return np.array([values[j] for j in joints], dtype=float)
