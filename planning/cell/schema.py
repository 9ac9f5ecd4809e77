"""The schema of ``cell.yaml``: every key a cell folder's data file may hold, its type, shape and
units, validated with pydantic.

:func:`validate_cell_file` checks a parsed ``cell.yaml`` against :class:`CellFile` and turns
every problem into one :class:`~planning.errors.CellModelError` that names the file and each
key's path (``moves[1].carried``); an unknown key is refused with the nearest valid one ("did
you mean ``carried``?"). Values stay in the file's units here (degrees in the ``_deg`` keys, m,
rad/s^2, rad/s^3); :mod:`planning.cell.config` converts them to SI units and radians.

:func:`schema_reference` writes the reference page of the docs (``docs/cell-yaml.md``) from the
same classes, so the page cannot drift from what is checked.
"""

from __future__ import annotations

import difflib
import math
import types
import typing
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, model_validator
from pydantic.fields import FieldInfo
from pydantic_core import PydanticCustomError

from planning.errors import CellModelError

#: Jerk limits (rad/s^3) = this x the acceleration limits when ``cell.yaml`` names none.
DEFAULT_JERK_FACTOR = 10.0
#: Clearance (m) the searching planners keep from the environment when ``cell.yaml`` names none.
DEFAULT_PLANNING_MARGIN = 0.01

#: A finite number (an integer is taken as the same number; a bool, a string or NaN is refused).
Number = Annotated[float, Strict(), Field(allow_inf_nan=False)]
#: A finite number > 0.
PositiveNumber = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0)]
#: A point or offset in the world frame W (m).
Vector3 = Annotated[list[Number], Field(min_length=3, max_length=3)]
#: One number per joint of the arm (the cell checks the count against its model).
JointVector = Annotated[list[Number], Field(min_length=1)]
#: A whole number (a bool or a float is refused).
WholeNumber = Annotated[int, Strict()]


class KeyedMapping(BaseModel):
    """A mapping of ``cell.yaml`` whose keys are exactly its fields: an unknown key is refused
    with the nearest valid one."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            valid = list(cls.model_fields)
            for key in data:
                if key not in cls.model_fields:
                    near = difflib.get_close_matches(str(key), valid, n=1, cutoff=0.5)
                    hint = f"did you mean '{near[0]}'? " if near else ""
                    raise PydanticCustomError(
                        "unknown_key",
                        "unknown key: {hint}the keys here are {valid}",
                        {"key": str(key), "hint": hint, "valid": ", ".join(valid)},
                    )
        return data


class Box(KeyedMapping):
    """An axis-aligned box in the world frame W (m); a flat one has ``low[2] == high[2]``."""

    low: Vector3 = Field(description="lowest corner, W (m)")
    high: Vector3 = Field(description="highest corner, W (m), not below `low` in any axis")

    @model_validator(mode="after")
    def _ordered(self) -> Box:
        if any(h < lo for lo, h in zip(self.low, self.high)):
            raise ValueError(f"high < low in some axis: low={self.low}, high={self.high}")
        return self


class Pose(KeyedMapping):
    """A rigid transform: translation (m) and roll-pitch-yaw (degrees, extrinsic X-Y-Z)."""

    xyz: Vector3 = Field(default=[0.0, 0.0, 0.0], description="translation (m)")
    rpy_deg: Vector3 = Field(default=[0.0, 0.0, 0.0], description="roll, pitch, yaw (degrees)")


class IkSettings(KeyedMapping):
    """The numeric IK's settings (arms without an analytic IK)."""

    nominal_deg: JointVector | None = Field(
        default=None,
        description="posture the IK is pulled towards, one entry per joint (degrees; m for a prismatic joint); default: a UR5's elbow-up posture on a UR5, "
        "else the middle of the joint limits",
    )
    seeds: WholeNumber = Field(default=8, ge=1, description="initial guesses tried per solve")
    seed_spread: PositiveNumber = Field(default=0.6, description="spread of the initial guesses around the nominal posture (rad)")


class BoredCylinder(KeyedMapping):
    """The textile layout's yarn bobbin: a cylinder with a central bore (m)."""

    radius: PositiveNumber = Field(description="outer radius (m); the collision geometry is the solid envelope")
    height: PositiveNumber = Field(description="height (m)")
    bore_radius: PositiveNumber = Field(description="bore radius (m), drawn in the viewer")
    grip_depth: PositiveNumber = Field(description="how deep the claw tip sits in the bore when held, from the top (m)")


class ObjectSpec(KeyedMapping):
    """An object a move can carry or have standing on a spot."""

    shape: Literal["box", "cylinder", "capsule", "sphere"] = Field(description="collision shape, centred on the object's frame")
    size: Annotated[list[PositiveNumber], Field(min_length=1, max_length=3)] = Field(
        description="box: x, y, z; cylinder and capsule: radius, length; sphere: radius (m)"
    )
    base_to_centre: Pose | None = Field(default=None, description="the shape's centre in the object's base frame (standing on a spot)")
    grasp: Pose | None = Field(default=None, description="the shape's centre in the TCP frame while carried")


class EndpointSpec(KeyedMapping):
    """Where a move starts or ends: a named configuration, or a TCP pose above a sampled spot."""

    configuration: str | None = Field(default=None, description="a named configuration (`home` or a key of `configurations_deg`)")
    spot: str | None = Field(default=None, description="a key of `spots`: a point is drawn in its box")
    offsets: list[Vector3] = Field(default=[], description="offsets added in turn to the drawn point, W (m); the tool points down")

    @model_validator(mode="after")
    def _one_kind(self) -> EndpointSpec:
        if (self.configuration is None) == (self.spot is None):
            raise ValueError("an endpoint must name a configuration, or a spot with offsets (m), not both or neither")
        if self.configuration is not None and self.offsets:
            raise ValueError("offsets belong to a spot endpoint, not to a configuration")
        return self


class Standing(KeyedMapping):
    """An object standing on a spot during a move (an obstacle)."""

    object: str = Field(description="a key of `objects`")
    spot: str = Field(description="a key of `spots`: the object stands at the drawn point")


class MoveSpec(KeyedMapping):
    """One move: the unit of a task (``--segment N`` picks the N-th)."""

    name: str | None = Field(default=None, description="its name (default `move-N`); names differ")
    tasks: Literal["drawn", "published"] = Field(
        default="drawn",
        description="drawn: its tasks are drawn from `start` and `goal`; published: its tasks are the problems of its test set "
        "(each with its start, goal and obstacles, e.g. an imported benchmark's), and it has no `start`, `goal` or `standing`",
    )
    start: EndpointSpec | None = Field(default=None, description="where it starts (a drawn move's)")
    goal: EndpointSpec | None = Field(default=None, description="where it ends (a drawn move's)")
    carried: str | None = Field(default=None, description="a key of `objects`: carried in the tool by its grasp")
    standing: list[Standing] = Field(default=[], description="objects standing on spots during the move")
    teach_points: list[Vector3] = Field(default=[], description="Cartesian via points of a taught route, W (m)")
    test_set_seed: WholeNumber | None = Field(default=None, ge=0, description="seed of the frozen test set (default 1,000,000 + N)")
    reward_route: Literal["taught", "straight"] = Field(default="taught", description="the route the learned planner's reward follows")

    @model_validator(mode="after")
    def _endpoints_of_its_kind(self) -> MoveSpec:
        if self.tasks == "drawn" and (self.start is None or self.goal is None):
            raise ValueError("a move with drawn tasks needs a start and a goal (or say `tasks: published`)")
        if self.tasks == "published" and (self.start is not None or self.goal is not None or self.standing):
            raise ValueError(
                "a move with published tasks takes its starts, goals and obstacles from its test set: give no start, goal or standing"
            )
        return self


#: The keys of the textile layout (the shipped textile cell's): a cell with ``moves`` has none of them.
TEXTILE_KEYS = ("bobbin", "region_1", "region_2", "approach_height_b", "approach_height_c", "retreat_height_c", "teach_points")
#: The keys of a cell that lists its moves.
MOVE_KEYS = ("objects", "spots", "moves")


class CellFile(KeyedMapping):
    """``cell.yaml``. Frame W is the arm's base frame, z up. Units: m, rad/s^2, rad/s^3, and
    degrees in the keys that end in ``_deg``.

    A cell lists its ``moves`` (with ``objects`` and ``spots``), or uses the textile layout
    (``bobbin``, ``region_1``/``region_2``, the heights and ``teach_points``: segments 1-3)."""

    arm_model: str = Field(description="the arm's URDF or SDF, relative to the folder, or a `package://` URI of `package_map`")
    package_map: dict[str, str] = Field(
        default={},
        description="folders of the packages the models name by `package://NAME/...` URIs, absolute or relative to the cell folder",
    )
    fixed_joints: dict[str, Number] = Field(
        default={}, description="arm joints held fixed at a position (m for a slide, rad for a revolute joint), e.g. a gripper's fingers"
    )
    environment_model: str = Field(description="the scene's SDF (static models), relative to the folder, or a `package://` URI")
    tcp_frame: str = Field(description="the tool centre point's frame in the arm model")
    base_frame: str = Field(description="the arm's frame welded to W")
    home_deg: JointVector = Field(description="home configuration, one entry per joint (degrees; m for a prismatic joint)")
    configurations_deg: dict[str, JointVector] = Field(
        default={}, description="more named configurations (degrees; m for a prismatic joint)"
    )
    acceleration_limits: JointVector = Field(description="joint acceleration limits, one per joint (rad/s^2, or m/s^2 for a slide)")
    jerk_limits: JointVector | None = Field(
        default=None, description=f"joint jerk limits (rad/s^3); default {DEFAULT_JERK_FACTOR:g} x the acceleration limits"
    )
    tool_down_rpy_deg: Vector3 = Field(description="roll-pitch-yaw of the TCP frame in W when the tool points down (degrees)")
    planning_margin: Number = Field(
        default=DEFAULT_PLANNING_MARGIN,
        ge=0.0,
        le=0.1,
        description="clearance the searching planners keep (m), 0 to 0.1; a planner setting",
    )
    planning_self_margin: Number = Field(
        default=0.0,
        ge=0.0,
        le=0.1,
        description="clearance the searching planners keep between the arm's own links (m), 0 to 0.1 (default 0: contact); a planner setting",
    )
    ik: IkSettings | None = Field(default=None, description="the numeric IK's settings")
    objects: dict[str, ObjectSpec] = Field(default={}, description="objects the moves carry or have standing")
    spots: dict[str, Box] = Field(default={}, description="boxes in W (m) the moves' endpoints are drawn in")
    moves: list[MoveSpec] | None = Field(default=None, min_length=1, description="the cell's moves, numbered from 1 in this order")
    bobbin: BoredCylinder | None = Field(default=None, description="textile layout: the bobbin")
    region_1: Box | None = Field(default=None, description="textile layout: where the bobbin's base centre lies on the table (W, m)")
    region_2: Box | None = Field(default=None, description="textile layout: where the bobbin's base centre is placed (W, m)")
    approach_height_b: PositiveNumber | None = Field(default=None, description="textile layout: TCP above the bobbin's top at B (m)")
    approach_height_c: PositiveNumber | None = Field(default=None, description="textile layout: held bobbin's base above spot C (m)")
    retreat_height_c: PositiveNumber | None = Field(default=None, description="textile layout: TCP above the placed bobbin's top (m)")
    teach_points: dict[Literal[1, 2, 3], list[Vector3]] | None = Field(
        default=None, description="textile layout: via points by segment 1, 2, 3, W (m)"
    )

    @model_validator(mode="after")
    def _one_layout(self) -> CellFile:
        given = self.model_fields_set
        if self.moves is not None:
            textile = [k for k in TEXTILE_KEYS if k in given]
            if textile:
                raise ValueError(f"{', '.join(textile)} belong to the textile layout; a cell that lists its moves uses objects and spots")
            return self
        missing = [k for k in TEXTILE_KEYS if getattr(self, k) is None]
        if missing:
            raise ValueError(f"without 'moves' this is the textile layout, which needs {', '.join(missing)} (or list the cell's moves)")
        listed = [k for k in MOVE_KEYS if k in given]
        if listed:
            raise ValueError(f"{', '.join(listed)} need 'moves'; the textile layout has its own keys")
        assert self.teach_points is not None
        absent = [s for s in (1, 2, 3) if s not in self.teach_points]
        if absent:
            raise ValueError(f"teach_points needs an entry for segment {', '.join(map(str, absent))} (a list of [x, y, z])")
        return self


def _key_path(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part not in ("function-after", "function-before") and not str(part).startswith(("function-", "literal[")):
            out += ("." if out else "") + str(part)
    return out


def _message(err: Any) -> str:
    msg = str(err["msg"])
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    if err["type"] in ("float_type", "int_type", "list_type", "dict_type", "string_type", "model_type", "finite_number"):
        msg += f", got {err.get('input')!r}"
    elif err["type"] in ("too_short", "too_long"):
        msg += f", got {err.get('input')!r}"
    return msg


def validate_cell_file(data: Any, path: Path) -> CellFile:
    """``data`` (``cell.yaml`` parsed) checked against :class:`CellFile`.

    Raises:
        CellModelError: naming ``path`` and, for each problem, the key's path and what was
            expected (an unknown key with the nearest valid one).
    """
    if not isinstance(data, dict):
        raise CellModelError(f"{path}: expected a YAML mapping at the top level, got {type(data).__name__}.")
    try:
        return CellFile.model_validate(data)
    except ValidationError as exc:
        lines = []
        for err in exc.errors():
            loc = tuple(err["loc"]) + ((err["ctx"]["key"],) if err["type"] == "unknown_key" else ())
            where = _key_path(loc)
            lines.append(f"'{where}': {_message(err)}" if where else _message(err))
        lines = list(dict.fromkeys(lines))
        raise CellModelError(f"{path}: " + ("; ".join(lines)) + ". See docs/cell-yaml.md for every key.") from None


# --------------------------------------------------------------------------- the reference page

_MODELS: tuple[type[BaseModel], ...] = (CellFile, IkSettings, Box, BoredCylinder, ObjectSpec, Pose, MoveSpec, EndpointSpec, Standing)


def _type_name(annotation: Any) -> str:
    origin = get_origin(annotation)
    if origin is Annotated:
        base, *meta = get_args(annotation)
        name = _type_name(base)
        lo = hi = None
        for m in [x for item in meta for x in (item.metadata if isinstance(item, FieldInfo) else [item])]:
            lo = getattr(m, "min_length", lo)
            hi = getattr(m, "max_length", hi)
            if getattr(m, "gt", None) == 0:
                name = name.replace("number", "positive number")
        if lo is not None and lo == hi:
            name = f"{lo} x {name.removeprefix('list of ')}"
        return name
    if origin in (Union, types.UnionType):
        args = [a for a in get_args(annotation) if a is not type(None)]
        return " or ".join(_type_name(a) for a in args)
    if origin is list:
        return f"list of {_type_name(get_args(annotation)[0])}"
    if origin is dict:
        k, v = get_args(annotation)
        return f"mapping of {_type_name(k)} to {_type_name(v)}"
    if origin is Literal:
        return " or ".join(f"`{a}`" for a in get_args(annotation))
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return f"[{annotation.__name__}](#{annotation.__name__.lower().rstrip('_')})"
    return {float: "number", int: "whole number", str: "text"}.get(annotation, str(annotation))


def _default(field: Any) -> str:
    if field.is_required():
        return "required"
    d = field.default
    if d is None or d == [] or d == {}:
        return "optional"
    if isinstance(d, float) and math.isfinite(d):
        return f"default `{d:g}`"
    return f"default `{d}`"


def schema_reference() -> str:
    """The docs page of ``cell.yaml`` (Markdown), made from :class:`CellFile` and its parts."""
    out = [
        "# cell.yaml reference",
        "",
        "<!-- Generated from planning/cell/schema.py by `make docs` (planning.cell.schema.schema_reference); a test checks it. -->",
        "",
        "Every key a cell folder's `cell.yaml` may hold. An unknown key is refused with the nearest valid one, and every",
        "value is checked for its type, shape and range, with its key path in the message (`moves[1].carried`).",
        "Units: metres, rad/s^2, rad/s^3, and degrees in the keys that end in `_deg` (a prismatic joint's entry in those",
        "per-joint lists is its position in m); frame W is the arm's base frame, z up.",
        "",
    ]
    hints = {m: typing.get_type_hints(m, include_extras=True) for m in _MODELS}
    for model in _MODELS:
        doc = " ".join(line.strip() for line in (model.__doc__ or "").split("\n") if line.strip())
        out += [f"## {model.__name__}", "", doc, "", "| key | type | | meaning |", "| --- | --- | --- | --- |"]
        for name, field in model.model_fields.items():
            bounds = [f"{op} {getattr(m, attr)}" for m in field.metadata for attr, op in (("ge", ">="), ("le", "<=")) if hasattr(m, attr)]
            typ = _type_name(hints[model][name]) + (f" ({', '.join(bounds)})" if bounds else "")
            out.append(f"| `{name}` | {typ} | {_default(field)} | {field.description or ''} |")
        out.append("")
    return "\n".join(out)
