"""MoveIt planning problems read as plain data: a planning scene (``moveit_msgs/PlanningScene``
as YAML) and a motion plan request (``moveit_msgs/MotionPlanRequest`` as YAML), as MoveIt's
tools and MotionBenchMaker write them.

What is read, and what is refused with a message that says so (never silently dropped):

- the scene's ``world.collision_objects``: each primitive (box, cylinder, sphere) at its pose in
  the world frame, named ``<object id>`` (``<id>#<k>`` for the k-th primitive of an object with
  several); meshes and planes are refused; an object's own ``pose`` (newer MoveIt) is composed
  with its primitives' poses;
- the frames: the scene's fixed frame transforms and the robot's virtual joint must be the
  identity (the robot's root link is the world frame W);
- the request's ``start_state.joint_state`` and a goal of joint constraints only (one
  ``goal_constraints`` entry; position and orientation goals are refused).

MoveIt's units are the toolkit's: m, rad. A MoveIt cylinder's ``dimensions`` are ``[height,
radius]``; the toolkit's cylinder size is ``(radius, length)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from planning.cell.query import FixedObject, ObjectPose, Shape
from planning.errors import CellModelError


@dataclass(frozen=True)
class MoveItProblem:
    """One planning problem: start and goal joint positions by joint name (rad, or m for a
    prismatic joint) and the scene's obstacles (W)."""

    name: str
    start: dict[str, float]
    goal: dict[str, float]
    obstacles: tuple[FixedObject, ...]


def _load(path: Path) -> dict:
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise CellModelError(f"{path}: cannot be read as YAML ({type(exc).__name__}: {exc}).") from exc
    if not isinstance(data, dict):
        raise CellModelError(f"{path}: expected a YAML mapping (a MoveIt message), got {type(data).__name__}.")
    return data


def _transform(pose: dict | None, where: str) -> RigidTransform:
    """A ``geometry_msgs/Pose`` (``position``, ``orientation`` as x, y, z, w) or a transform
    (``translation``, ``rotation``) as a RigidTransform; identity when ``pose`` is None."""
    if pose is None:
        return RigidTransform()
    try:
        xyz = [float(v) for v in pose.get("position", pose.get("translation", [0.0, 0.0, 0.0]))]
        x, y, z, w = (float(v) for v in pose.get("orientation", pose.get("rotation", [0.0, 0.0, 0.0, 1.0])))
    except (TypeError, ValueError, AttributeError) as exc:
        raise CellModelError(f"{where}: not a pose (position [x, y, z], orientation [x, y, z, w]): {pose!r} ({exc}).") from None
    norm = float(np.sqrt(x * x + y * y + z * z + w * w))
    if len(xyz) != 3 or not np.isfinite(norm) or norm < 1e-9 or not np.all(np.isfinite(xyz)):
        raise CellModelError(f"{where}: not a pose (position [x, y, z], a non-zero orientation [x, y, z, w]): {pose!r}.")
    return RigidTransform(RotationMatrix(Quaternion(w / norm, x / norm, y / norm, z / norm)), xyz)


def _shape(primitive: dict, where: str) -> Shape:
    kind = str(primitive.get("type", "")).lower()
    dims = [float(v) for v in primitive.get("dimensions", [])]
    try:
        if kind == "box":
            return Shape("box", tuple(dims))
        if kind == "cylinder":
            if len(dims) != 2:
                raise ValueError(f"a cylinder's dimensions are [height, radius], got {dims}")
            return Shape("cylinder", (dims[1], dims[0]))
        if kind == "sphere":
            return Shape("sphere", tuple(dims))
    except ValueError as exc:
        raise CellModelError(f"{where}: {exc}.") from None
    raise CellModelError(f"{where}: primitive type {kind!r} is not supported (box, cylinder and sphere are).")


def _identity(X: RigidTransform, where: str) -> None:
    if not X.IsNearlyEqualTo(RigidTransform(), 1e-9):
        raise CellModelError(f"{where} is not the identity: the importer takes the robot's root link as the world frame.")


def read_scene(path: Path) -> tuple[FixedObject, ...]:
    """The obstacles of a planning-scene YAML (see the module docstring).

    Raises:
        CellModelError: the file is not a scene, or holds what the importer refuses (named).
    """
    scene = _load(path)
    for k, frame in enumerate(scene.get("fixed_frame_transforms") or []):
        _identity(
            _transform((frame or {}).get("transform"), f"{path}: fixed_frame_transforms[{k}]"), f"{path}: fixed_frame_transforms[{k}]"
        )
    multi = ((scene.get("robot_state") or {}).get("multi_dof_joint_state") or {}).get("transforms") or []
    for k, t in enumerate(multi):
        _identity(_transform(t, f"{path}: the robot's virtual joint"), f"{path}: the robot's virtual joint (transforms[{k}])")
    out: list[FixedObject] = []
    for k, obj in enumerate(((scene.get("world") or {}).get("collision_objects")) or []):
        where = f"{path}: world.collision_objects[{k}]"
        name = str(obj.get("id") or f"object{k}")
        frame = ((obj.get("header") or {}).get("frame_id")) or ""
        if frame not in ("", "world", "/world"):
            raise CellModelError(f"{where} ({name}) is given in frame {frame!r}; only the world frame is supported.")
        for other in ("meshes", "planes"):
            if obj.get(other):
                raise CellModelError(f"{where} ({name}) holds {other}; only primitives (box, cylinder, sphere) are supported.")
        primitives = obj.get("primitives") or []
        poses = obj.get("primitive_poses") or []
        if len(primitives) != len(poses):
            raise CellModelError(f"{where} ({name}): {len(primitives)} primitives but {len(poses)} primitive_poses.")
        X_WB = _transform(obj.get("pose"), where)
        for j, (prim, pose) in enumerate(zip(primitives, poses)):
            X = X_WB @ _transform(pose, f"{where}.primitive_poses[{j}]")
            label = name if len(primitives) == 1 else f"{name}#{j}"
            rpy = RollPitchYaw(X.rotation()).vector()
            out.append(FixedObject(label, _shape(prim, f"{where}.primitives[{j}]"), ObjectPose(tuple(X.translation()), tuple(rpy))))
    names = [o.name for o in out]
    if len(set(names)) != len(names):
        raise CellModelError(f"{path}: two collision objects share a name ({sorted(n for n in names if names.count(n) > 1)[0]!r}).")
    return tuple(out)


def read_request(path: Path) -> tuple[dict[str, float], dict[str, float]]:
    """The start joint positions and the goal joint constraints of a motion-plan-request YAML,
    by joint name (rad, or m).

    Raises:
        CellModelError: no start joint state, or a goal that is not joint constraints alone.
    """
    request = _load(path)
    state = ((request.get("start_state") or {}).get("joint_state")) or {}
    names, positions = state.get("name") or [], state.get("position") or []
    if not names or len(names) != len(positions):
        raise CellModelError(f"{path}: start_state.joint_state needs as many positions as names, got {len(names)} and {len(positions)}.")
    start = {str(n): float(v) for n, v in zip(names, positions)}
    goals = request.get("goal_constraints") or []
    if len(goals) != 1:
        raise CellModelError(f"{path}: needs exactly one goal_constraints entry, got {len(goals)}.")
    goal_spec = goals[0] or {}
    other = [k for k in ("position_constraints", "orientation_constraints", "visibility_constraints") if goal_spec.get(k)]
    if other:
        raise CellModelError(f"{path}: the goal holds {', '.join(other)}; only joint-constraint goals are supported.")
    joints = goal_spec.get("joint_constraints") or []
    if not joints:
        raise CellModelError(f"{path}: the goal has no joint_constraints.")
    goal = {str(c["joint_name"]): float(c["position"]) for c in joints}
    return start, goal


def read_problem(scene: Path, request: Path, name: str) -> MoveItProblem:
    """The problem of one scene file and one request file (see :func:`read_scene`, :func:`read_request`)."""
    start, goal = read_request(request)
    return MoveItProblem(name, start, goal, read_scene(scene))
