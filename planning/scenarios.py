"""Scenarios: how a published move's scenes vary, so that tasks like its problems can be drawn.

A published move (an imported benchmark's problem set) has no spots to draw: its problems are
its test set. A scenario file, ``<cell>/scenarios/<move name>.yaml``, says how such a move's
scenes are made, as MotionBenchMaker's scene and problem configurations do (Chamzas et al.,
RA-L 2022): the scenario's objects at their nominal poses, the scene's offset, a variation of
the whole scene about W and variations of objects in their own frames, the grasp of a target
object, and the start configuration. :class:`planning.tasks.TaskSampler` draws a published
move's tasks from it, every start and goal checked, the published problems never drawn.

The file (units m and rad, except keys ending in ``_deg``)::

    objects:                     # the nominal scene, in the scene's frame
      - {name: Can1, shape: cylinder, size: [0.03, 0.12], xyz: [0.85, 0, 0.8], rpy: [0, 0, 0]}  # as a task's
    offset: {xyz: [0.1, 0.1, -0.5], rpy: [0, 0, 0]}      # the scene in W: X_W = offset X_scene
    world_variation: {xyz: [0.1, 0.1, 0.1], rpy: [0, 0, 1.57]}   # uniform half ranges, about W
    object_variations:                                   # uniform half ranges, each object's own frame
      - {names: [Can1], xyz: [0.05, 0.05, 0], rpy: [0, 0, 0]}
    targets: [Can1]              # the object grasped: one drawn per task
    grasp: {xyz: [-0.12, 0, 0.025], rpy: [...]}          # the TCP's pose in the target's frame
    start_deg: [0, -45, 0, -135, 0, 90, 45]

A scene is ``X_WO = V_world offset X_O V_O``: the nominal pose moved by the offset, then the whole
scene by one draw of the world variation (applied about W's origin), then each object by a draw
of its own variation (in its frame); each draw is uniform in [-h, h] per coordinate (roll, pitch,
yaw for the rotation). The goal is the IK of the target's grasp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from pydrake.math import RigidTransform, RollPitchYaw

from planning.cell.query import FixedObject, ObjectPose
from planning.errors import CellModelError

#: Where a cell folder keeps its scenarios: ``scenarios/<move name>.yaml``.
SCENARIO_DIR = "scenarios"


@dataclass(frozen=True)
class Variation:
    """Uniform half ranges of a pose's draw (m for ``xyz``; rad for roll, pitch, yaw)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def draw(self, rng: np.random.Generator) -> RigidTransform:
        """One pose drawn uniformly within the half ranges."""
        xyz = rng.uniform(-1.0, 1.0, 3) * np.array(self.xyz)
        rpy = rng.uniform(-1.0, 1.0, 3) * np.array(self.rpy)
        return RigidTransform(RollPitchYaw(rpy), xyz)


@dataclass(frozen=True)
class Scenario:
    """A published move's scenario (see the module docstring).

    Attributes:
        objects: the nominal objects (poses in the scene's frame).
        offset: the scene's pose in W.
        world_variation: the whole scene's variation, about W.
        object_variations: (object names, variation) pairs, in each object's frame.
        targets: the objects a task's grasp may be of (one drawn per task).
        grasp: the TCP's pose in the target's frame.
        start_q: the start configuration (rad).
        path: the file it was read from (for messages).
    """

    objects: tuple[FixedObject, ...]
    offset: RigidTransform
    world_variation: Variation
    object_variations: tuple[tuple[tuple[str, ...], Variation], ...]
    targets: tuple[str, ...]
    grasp: RigidTransform
    start_q: np.ndarray
    path: Path

    def draw_scene(self, rng: np.random.Generator) -> tuple[FixedObject, ...]:
        """The objects of one scene drawn from the scenario (W)."""
        world = self.world_variation.draw(rng).multiply(self.offset)
        local = {}
        for names, variation in self.object_variations:
            for name in names:
                local[name] = variation.draw(rng)
        out = []
        for obj in self.objects:
            X = world.multiply(obj.X_WO.transform())
            if obj.name in local:
                X = X.multiply(local[obj.name])
            out.append(FixedObject(obj.name, obj.shape, _pose(X)))
        return tuple(out)

    def grasp_pose(self, scene: tuple[FixedObject, ...], target: str) -> RigidTransform:
        """The TCP's goal pose X_WT (W) for the grasp of ``target`` in ``scene``."""
        obj = next(o for o in scene if o.name == target)
        return obj.X_WO.transform().multiply(self.grasp)


def _pose(X: RigidTransform) -> ObjectPose:
    return ObjectPose(tuple(X.translation()), tuple(RollPitchYaw(X.rotation()).vector()))


def scenario_path(model_dir: Path, move_name: str) -> Path:
    """Where the scenario of the move ``move_name`` of the cell in ``model_dir`` is kept."""
    return Path(model_dir) / SCENARIO_DIR / f"{move_name}.yaml"


def _triple(doc: dict, key: str, where: str, default: float = 0.0) -> tuple[float, float, float]:
    value = doc.get(key, [default] * 3)
    if not (isinstance(value, list) and len(value) == 3 and all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)):
        raise CellModelError(f"{where}: {key} must be three finite numbers, got {value!r}.")
    return (float(value[0]), float(value[1]), float(value[2]))


def _transform(doc: dict, where: str) -> RigidTransform:
    if not isinstance(doc, dict) or set(doc) - {"xyz", "rpy"}:
        raise CellModelError(f"{where}: a pose is {{xyz: [x, y, z], rpy: [roll, pitch, yaw]}} (m, rad), got {doc!r}.")
    return RigidTransform(RollPitchYaw(_triple(doc, "rpy", where)), list(_triple(doc, "xyz", where)))


def _variation(doc: dict, where: str) -> Variation:
    if not isinstance(doc, dict) or set(doc) - {"xyz", "rpy", "names"}:
        raise CellModelError(f"{where}: a variation is {{xyz: [...], rpy: [...]}} (half ranges, m and rad), got {doc!r}.")
    xyz, rpy = _triple(doc, "xyz", where), _triple(doc, "rpy", where)
    if min(xyz + rpy) < 0:
        raise CellModelError(f"{where}: a variation's half ranges cannot be negative, got xyz {list(xyz)}, rpy {list(rpy)}.")
    return Variation(xyz, rpy)


#: The keys of a scenario file.
SCENARIO_KEYS = {"objects", "offset", "world_variation", "object_variations", "targets", "grasp", "start_deg"}


def load_scenario(model_dir: Path, move_name: str, num_joints: int) -> Scenario | None:
    """The scenario of a published move, or None when the cell folder has none for it.

    Raises:
        CellModelError: the file is not a scenario (the message names the key and what it needs).
    """
    path = scenario_path(model_dir, move_name)
    if not path.is_file():
        return None
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise CellModelError(f"{path}: not readable YAML ({exc}).") from exc
    if not isinstance(doc, dict):
        raise CellModelError(f"{path}: a scenario is a mapping of {sorted(SCENARIO_KEYS)}.")
    unknown = set(doc) - SCENARIO_KEYS
    missing = {"objects", "targets", "grasp", "start_deg"} - set(doc)
    if unknown or missing:
        raise CellModelError(
            f"{path}: unknown keys {sorted(unknown) or 'none'}, missing keys {sorted(missing) or 'none'}; a scenario has {sorted(SCENARIO_KEYS)}."
        )
    objects = []
    for i, o in enumerate(doc["objects"] or []):
        try:
            objects.append(FixedObject.from_dict(o if not isinstance(o, dict) or "rpy" in o else {**o, "rpy": [0.0, 0.0, 0.0]}))
        except (AttributeError, ValueError) as exc:
            raise CellModelError(f"{path}: objects[{i}]: {exc}") from None
    names = {o.name for o in objects}
    variations = []
    for i, v in enumerate(doc.get("object_variations") or []):
        where = f"{path}: object_variations[{i}]"
        listed = tuple(str(n) for n in (v.get("names") or [])) if isinstance(v, dict) else ()
        if not listed or set(listed) - names:
            raise CellModelError(f"{where}: names must list the scenario's objects ({sorted(names)}), got {listed!r}.")
        variations.append((listed, _variation(v, where)))
    targets = tuple(str(t) for t in doc["targets"] or [])
    if not targets or set(targets) - names:
        raise CellModelError(f"{path}: targets must name the scenario's objects ({sorted(names)}), got {list(targets)}.")
    start = doc["start_deg"]
    if not (isinstance(start, list) and len(start) == num_joints):
        raise CellModelError(f"{path}: start_deg must hold the arm's {num_joints} joint angles (degrees), got {start!r}.")
    return Scenario(
        objects=tuple(objects),
        offset=_transform(doc.get("offset") or {}, f"{path}: offset"),
        world_variation=_variation(doc.get("world_variation") or {}, f"{path}: world_variation"),
        object_variations=tuple(variations),
        targets=targets,
        grasp=_transform(doc["grasp"], f"{path}: grasp"),
        start_q=np.radians(np.array(start, dtype=float)),
        path=path,
    )
