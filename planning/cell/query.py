"""What a collision query of the cell sees besides the arm and the scene: a value, passed in.

A :class:`CellQuery` says which extra objects are present and how much clearance the arm must
keep from the environment: an object carried by the tool (:class:`AttachedObject`, moving with
the TCP frame T), objects standing in the world (:class:`FixedObject`, W), and a margin (m).
Every collision, clearance and IK query of :class:`planning.cell.model.Cell` takes one; the
cell keeps no query state between calls, so a result depends only on ``(q, query)``::

    query = task.query(cell)                       # the task's held or resting bobbin
    free = cell.edge_collision_free(task.start_q, task.goal_q, query)
    free_with_margin = cell.in_collision(q, query.with_margin(0.01))

Queries are frozen and compare by value (two equal queries give the same answers). Units: m,
rad; poses as translation (m) and roll-pitch-yaw (rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, Sphere
from pydrake.geometry import Shape as DrakeShape
from pydrake.math import RigidTransform, RollPitchYaw

#: The primitive shapes an object can have, and what their ``size`` holds (m).
SHAPE_SIZES = {
    "box": ("x", "y", "z"),  # full edge lengths
    "cylinder": ("radius", "length"),  # along the object's z axis, centred on its frame
    "capsule": ("radius", "length"),  # length of the cylindrical part
    "sphere": ("radius",),
}


def _finite(values, what: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be numbers, got {values!r}.") from None
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{what} must be finite, got {list(out)}.")
    return out


@dataclass(frozen=True)
class Shape:
    """A primitive collision shape centred on its object's frame: ``kind`` one of
    :data:`SHAPE_SIZES`, ``size`` its dimensions there (m, all positive)."""

    kind: str
    size: tuple[float, ...]

    def __post_init__(self) -> None:
        if self.kind not in SHAPE_SIZES:
            raise ValueError(f"unknown shape {self.kind!r}; use one of {', '.join(SHAPE_SIZES)}.")
        names = SHAPE_SIZES[self.kind]
        size = _finite(self.size, f"a {self.kind}'s size")
        if len(size) != len(names) or not all(s > 0 for s in size):
            raise ValueError(f"a {self.kind} needs {len(names)} positive sizes ({', '.join(names)}; m), got {list(size)}.")
        object.__setattr__(self, "size", size)

    def drake(self) -> DrakeShape:
        """The pydrake geometry of this shape."""
        if self.kind == "box":
            return Box(*self.size)
        if self.kind == "cylinder":
            return Cylinder(*self.size)
        if self.kind == "capsule":
            return Capsule(*self.size)
        return Sphere(*self.size)


@dataclass(frozen=True)
class ObjectPose:
    """A rigid transform as numbers that compare by value: ``xyz`` (m) and roll-pitch-yaw (rad)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("xyz", "rpy"):
            v = _finite(getattr(self, name), f"a pose's {name}")
            if len(v) != 3:
                raise ValueError(f"a pose's {name} needs 3 numbers, got {list(v)}.")
            object.__setattr__(self, name, v)

    def transform(self) -> RigidTransform:
        """This pose as a ``RigidTransform`` (an exact identity rotation when ``rpy`` is 0)."""
        if not any(self.rpy):
            return RigidTransform(list(self.xyz))
        return RigidTransform(RollPitchYaw(list(self.rpy)), list(self.xyz))

    def matrix(self) -> np.ndarray:
        """This pose as a 4x4 homogeneous transform (m), Drake's roll-pitch-yaw convention
        (R = Rz(yaw) Ry(pitch) Rx(roll)), computed without pydrake (a tenth of the cost of
        :meth:`transform`, for code that needs the numbers per task)."""
        r, p, y = self.rpy
        cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
        X = np.eye(4)
        X[:3, :3] = [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
        X[:3, 3] = self.xyz
        return X


@dataclass(frozen=True)
class AttachedObject:
    """An object carried by the tool: it moves with the TCP frame T and is checked against the
    environment and the arm, the TCP's own body exempt (it holds the object).

    Attributes:
        name: how body pairs name it (e.g. ``"bobbin(held)"``).
        shape: its collision shape.
        X_TO: its frame in T.
    """

    name: str
    shape: Shape
    X_TO: ObjectPose = field(default_factory=ObjectPose)


@dataclass(frozen=True)
class FixedObject:
    """An object standing in the world (an obstacle for the arm and anything it carries).

    Attributes:
        name: how body pairs name it (e.g. ``"bobbin"``).
        shape: its collision shape.
        X_WO: its frame in W.
    """

    name: str
    shape: Shape
    X_WO: ObjectPose = field(default_factory=ObjectPose)

    def to_dict(self) -> dict:
        """JSON-friendly form: name, shape kind and size (m), pose xyz (W, m) and rpy (rad)."""
        return {
            "name": self.name,
            "shape": self.shape.kind,
            "size": list(self.shape.size),
            "xyz": list(self.X_WO.xyz),
            "rpy": list(self.X_WO.rpy),
        }

    @classmethod
    def from_dict(cls, d: dict) -> FixedObject:
        """Inverse of :meth:`to_dict`. Raises ValueError for a malformed object."""
        try:
            return cls(str(d["name"]), Shape(str(d["shape"]), tuple(d["size"])), ObjectPose(tuple(d["xyz"]), tuple(d["rpy"])))
        except (KeyError, TypeError) as exc:
            raise ValueError(f"a fixed object needs name, shape, size, xyz and rpy, got {d!r} ({exc}).") from None


@dataclass(frozen=True)
class CellQuery:
    """The state a collision query is made in.

    Attributes:
        attached: the object the tool carries, if any.
        fixed: objects added to the world.
        margin: clearance (m) the arm and its attached object must keep from the environment
            (the scene and the fixed objects). 0 is plain contact.
        self_margin: clearance (m) the arm's links (and its attached object) must keep from
            each other, where the cell checks the pair; 0 is plain contact.
    """

    attached: AttachedObject | None = None
    fixed: tuple[FixedObject, ...] = ()
    margin: float = 0.0
    self_margin: float = 0.0

    def __post_init__(self) -> None:
        if self.attached is not None and not isinstance(self.attached, AttachedObject):
            raise TypeError(f"attached must be an AttachedObject or None, got {type(self.attached).__name__}.")
        fixed = tuple(self.fixed)
        for f in fixed:
            if not isinstance(f, FixedObject):
                raise TypeError(f"fixed must hold FixedObjects, got {type(f).__name__}.")
        object.__setattr__(self, "fixed", fixed)
        for name in ("margin", "self_margin"):
            m = float(getattr(self, name))
            if not (math.isfinite(m) and m >= 0.0):
                raise ValueError(f"{name} must be a non-negative distance in m, got {getattr(self, name)!r}.")
            object.__setattr__(self, name, m)

    def with_margin(self, margin: float) -> CellQuery:
        """The same objects with clearance ``margin`` (m) from the environment, and a self margin
        of at most that (``with_margin(0.0)``: plain contact everywhere, the geometric distances)."""
        return replace(self, margin=margin, self_margin=min(self.self_margin, float(margin)))

    def with_fixed(self, *objects: FixedObject) -> CellQuery:
        """The same query with ``objects`` added to the world."""
        return replace(self, fixed=self.fixed + tuple(objects))


#: No extra object, no margin: the cell's scene as modelled.
EMPTY_QUERY = CellQuery()
