"""The cell's named data (``models/cell.yaml``): home pose, regions, heights, teach points.

Everything is converted to SI units and radians on load; keys ending in ``_deg`` are the only
place degrees appear.
"""

from __future__ import annotations

import importlib.resources
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from planning.cell.model_files import resolve_uri
from planning.cell.moves import CarriedObject, Move, SpotBox
from planning.cell.query import ObjectPose, Shape
from planning.cell.schema import (
    DEFAULT_JERK_FACTOR,
    DEFAULT_PLANNING_MARGIN,
    CellFile,
    EndpointSpec,
    IkSettings,
    Pose,
    validate_cell_file,
)
from planning.cell.textile import TextileLayout, read_layout
from planning.errors import CellModelError, UnknownMoveError

#: The folder of the shipped textile cell: the package ``cell_models`` (the repository's
#: models/, installed as package data).
DEFAULT_MODEL_DIR = Path(str(importlib.resources.files("cell_models")))

#: The shipped example cells by name: the textile cell (the default) and a machine-tending
#: cell with a 7-joint arm. Every command's ``--models`` takes one of these names or a folder.
SHIPPED_CELLS: dict[str, Path] = {
    "textile": DEFAULT_MODEL_DIR,
    "machine-tending": DEFAULT_MODEL_DIR / "machine_tending",
}


def shipped_cell(name: str) -> Path:
    """The folder of the shipped cell called ``name`` (:data:`SHIPPED_CELLS`).

    Raises:
        CellModelError: no shipped cell has that name.
    """
    if name not in SHIPPED_CELLS:
        raise CellModelError(f"no shipped cell is called {name!r}; the shipped cells are {', '.join(SHIPPED_CELLS)}.")
    return SHIPPED_CELLS[name]


@dataclass(frozen=True)
class CellConfig:
    """Named data of the cell, in SI units and radians, frame W."""

    model_dir: Path
    arm_model: Path
    environment_model: Path
    #: Folders of the packages the models name (``package://NAME/...``), absolute.
    package_map: dict[str, Path]
    #: Arm joints held fixed (m for a slide, rad for a revolute joint).
    fixed_joints: dict[str, float]
    tcp_frame: str
    base_frame: str
    home: np.ndarray
    acceleration_limits: np.ndarray
    jerk_limits: np.ndarray
    tool_down_rpy: np.ndarray
    #: The cell's tasks (:mod:`planning.cell.moves`): its moves, numbered from 1, the objects they
    #: carry or have standing, the spot boxes (W, m) their endpoints are drawn in, and the
    #: named configurations (rad; ``home`` among them).
    moves: tuple[Move, ...]
    objects: dict[str, CarriedObject]
    spots: dict[str, SpotBox]
    configurations: dict[str, np.ndarray]
    #: The textile cell's own layout (:mod:`planning.cell.textile`; None for a cell that lists
    #: its moves): the carried object's bore the viewer draws, Regions 1 and 2, the teach points.
    textile: TextileLayout | None = None
    planning_margin: float = DEFAULT_PLANNING_MARGIN
    #: Clearance (m) the searching planners keep between the arm's own links (0: contact, the
    #: shipped cells'); a planner setting, at most ``planning_margin`` where a planner uses it.
    planning_self_margin: float = 0.0
    #: The numeric IK's settings (``ik:`` in cell.yaml): the posture it is pulled towards (rad;
    #: None: the UR5's elbow-up posture on a UR5, the middle of the joint limits otherwise),
    #: how many initial guesses it tries and their spread around that posture (rad).
    ik_nominal: np.ndarray | None = None
    ik_seeds: int = IkSettings().seeds
    ik_seed_spread: float = IkSettings().seed_spread

    def move(self, key: int | str) -> Move:
        """The move numbered ``key`` (1, 2, ... as ``cell.yaml`` lists them; also as text) or
        named ``key``.

        Raises:
            UnknownMoveError: no such move; the message lists the cell's moves.
        """
        for m in self.moves:
            if str(key).strip() in (str(m.number), m.name) and not isinstance(key, bool):
                return m
        listed = ", ".join(f"{m.number} ({m.name})" for m in self.moves)
        raise UnknownMoveError(f"unknown segment {key!r}: this cell's segments (moves) are {listed}.")

    @property
    def test_set_dir(self) -> Path:
        """Where this cell's frozen test sets live: ``<model_dir>/test_sets``."""
        return self.model_dir / "test_sets"


def load_cell_config(model_dir: str | Path | None = None, filename: str = "cell.yaml", *, slides: Sequence[bool] = ()) -> CellConfig:
    """Read ``<model_dir>/<filename>``, validate it against the schema
    (:class:`planning.cell.schema.CellFile`) and convert it to SI units and radians.

    ``slides`` marks the arm's prismatic joints (in joint order; the cell knows them once its
    model is loaded): their entries of the per-joint ``_deg`` lists are positions in m, kept as
    they are; every other entry is an angle in degrees, converted to rad.

    Raises:
        CellModelError: the file is missing or is not YAML, a key is unknown (the message names
            the nearest valid one), absent or malformed (its key path named), or a move names a
            configuration, spot or object the cell lacks.
    """
    model_dir = Path(model_dir) if model_dir is not None else DEFAULT_MODEL_DIR
    path = model_dir / filename
    if not path.is_file():
        raise CellModelError(
            f"cell data file not found: {path}. Pass the folder that holds cell.yaml and the arm and scene "
            f"models it names (the shipped cell's is {DEFAULT_MODEL_DIR})."
        )
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise CellModelError(f"{path}: not valid YAML ({exc}).") from exc
    spec = validate_cell_file(data, path)

    package_map = {}
    for name, folder in spec.package_map.items():
        resolved = (model_dir / folder).resolve()
        if not resolved.is_dir():
            raise CellModelError(f"{path}: 'package_map.{name}' names {resolved}, which is not a folder.")
        package_map[name] = resolved

    def model_file(key: str, name: str) -> Path:
        try:
            f = resolve_uri(name, model_dir, package_map)
        except CellModelError as exc:
            raise CellModelError(f"{path}: '{key}': {exc}") from None
        if not f.is_file():
            raise CellModelError(f"{path}: '{key}' names {f}, which does not exist.")
        return f

    acceleration = np.array(spec.acceleration_limits)
    ik = spec.ik or IkSettings()
    common: dict[str, Any] = dict(
        model_dir=model_dir,
        arm_model=model_file("arm_model", spec.arm_model),
        environment_model=model_file("environment_model", spec.environment_model),
        package_map=package_map,
        fixed_joints={k: float(v) for k, v in spec.fixed_joints.items()},
        tcp_frame=spec.tcp_frame,
        base_frame=spec.base_frame,
        home=_joint_values(spec.home_deg, slides),
        acceleration_limits=acceleration,
        jerk_limits=np.array(spec.jerk_limits) if spec.jerk_limits is not None else DEFAULT_JERK_FACTOR * acceleration,
        tool_down_rpy=np.radians(spec.tool_down_rpy_deg),
        planning_margin=float(spec.planning_margin),
        planning_self_margin=float(spec.planning_self_margin),
        ik_nominal=_joint_values(ik.nominal_deg, slides) if ik.nominal_deg is not None else None,
        ik_seeds=ik.seeds,
        ik_seed_spread=float(ik.seed_spread),
    )
    configurations: dict[str, np.ndarray] = {"home": common["home"]}
    for name, value in spec.configurations_deg.items():
        configurations[str(name)] = _joint_values(value, slides)
    if spec.moves is not None:
        objects, spots, moves = _moves(spec, configurations, path)
        return CellConfig(**common, moves=moves, objects=objects, spots=spots, configurations=configurations)
    textile, objects, spots, moves = read_layout(spec)
    return CellConfig(**common, moves=moves, objects=objects, spots=spots, configurations=configurations, textile=textile)


def _joint_values(values: Sequence[float], slides: Sequence[bool]) -> np.ndarray:
    """A per-joint ``_deg`` list in the toolkit's units: rad for a revolute joint (from
    degrees), m for a prismatic one (``slides[j]``: as written)."""
    out = np.radians(np.asarray(values, dtype=float))
    for j, slide in enumerate(slides[: len(out)]):
        if slide:
            out[j] = float(values[j])
    return out


def _pose(pose: Pose | None) -> ObjectPose:
    if pose is None:
        return ObjectPose()
    x, y, z = pose.xyz
    roll, pitch, yaw = np.radians(pose.rpy_deg).tolist()
    return ObjectPose((x, y, z), (roll, pitch, yaw))


def _moves(spec: CellFile, configurations: dict, path: Path) -> tuple[dict, dict, tuple]:
    """``objects``, ``spots`` and ``moves`` of a cell that lists its moves (:mod:`planning.cell.moves`),
    each name a move uses checked against the cell's."""
    from planning.cell.moves import Endpoint

    objects: dict[str, CarriedObject] = {}
    for name, o in spec.objects.items():
        try:
            shape = Shape(o.shape, tuple(o.size))
        except ValueError as exc:
            raise CellModelError(f"{path}: 'objects.{name}': {exc}") from None
        objects[str(name)] = CarriedObject(str(name), shape, _pose(o.base_to_centre), _pose(o.grasp))
    spots = {str(k): SpotBox(np.array(v.low), np.array(v.high)) for k, v in spec.spots.items()}

    def endpoint(e: EndpointSpec | None, key: str) -> Endpoint | None:
        if e is None:
            return None  # a published move's
        if e.configuration is not None:
            if e.configuration not in configurations:
                raise CellModelError(
                    f"{path}: '{key}' names configuration {e.configuration!r}; the cell has "
                    f"{', '.join(configurations)} (configurations_deg adds more)."
                )
            return Endpoint(configuration=e.configuration)
        if e.spot not in spots:
            raise CellModelError(f"{path}: '{key}' names spot {e.spot!r}; the spots are {', '.join(spots) or 'none'}.")
        return Endpoint(spot=e.spot, offsets=tuple(tuple(o) for o in e.offsets))  # type: ignore[misc]

    moves = []
    assert spec.moves is not None
    for i, m in enumerate(spec.moves, 1):
        key = f"moves[{i - 1}]"
        if m.carried is not None and m.carried not in objects:
            raise CellModelError(f"{path}: '{key}.carried' names object {m.carried!r}; the objects are {', '.join(objects) or 'none'}.")
        for j, s in enumerate(m.standing):
            if s.object not in objects or s.spot not in spots:
                raise CellModelError(
                    f"{path}: '{key}.standing[{j}]' names object {s.object!r} on spot {s.spot!r}; the objects are "
                    f"{', '.join(objects) or 'none'}, the spots {', '.join(spots) or 'none'}."
                )
        moves.append(
            Move(
                i,
                m.name if m.name is not None else f"move-{i}",
                endpoint(m.start, f"{key}.start"),
                endpoint(m.goal, f"{key}.goal"),
                carried=m.carried,
                standing=tuple((s.object, s.spot) for s in m.standing),
                teach_points=np.array(m.teach_points, dtype=float).reshape(-1, 3),
                test_set_seed=m.test_set_seed if m.test_set_seed is not None else 1_000_000 + i,
                reward_route=m.reward_route,
                published=m.tasks == "published",
            )
        )
    names = [m.name for m in moves]
    if len(set(names)) != len(names):
        raise CellModelError(f"{path}: move names must differ, got {names}.")
    return objects, spots, tuple(moves)
