"""The scene in the observation: a fixed-size encoding of a task's own objects.

A move whose tasks each carry their own objects (MotionBenchMaker's problem sets: a scenario's
objects at varied poses) cannot be learnt from the joints and the goal alone: the same start and
goal need another path when a shelf moves. Such a move's observation (:class:`rl.env.CellEnv`)
ends with :data:`FEATURES_PER_OBJECT` floats per object, in the order of :attr:`SceneLayout.names`:

- the object's centre in W (3, m),
- its orientation as the first two columns of R_WO (6; a continuous encoding of a rotation,
  Zhou et al., CVPR 2019, where a quaternion's sign and Euler angles' wrap are not),
- its half extents along its own axes (3, m: a box's half sizes; a cylinder's radius, radius and
  half length; a capsule's with the caps; a sphere's radius three times).

Why the objects' poses and sizes and not per-link distances from the cell's clearance queries: a
scenario's objects are the same list in every task (only their poses vary), so a fixed-size
encoding is exact and costs nothing per step (it is constant in an episode), where a distance
query costs 0.1-1 ms a step and tells a link only about its nearest obstacle, not where the way
round it lies. A move whose tasks carry no objects of their own (the shipped cells': their
standing objects are the same in every task) has an empty layout, and its observation is the
paper's Eq. 11 alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.cell.query import FixedObject
from planning.tasks import Task

#: Floats per object: centre (3), two rotation columns (6), half extents (3).
FEATURES_PER_OBJECT = 12
#: Bounds of the encoding (the observation space's): centres within 4 m of W's origin, half
#: extents up to 4 m; the rotation columns are unit vectors.
POSITION_BOUND = 4.0
EXTENT_BOUND = 4.0


def half_extents(obj: FixedObject) -> np.ndarray:
    """The half extents (m) of ``obj``'s shape along its own axes (see the module docstring)."""
    s = [float(x) for x in obj.shape.size]
    kind = obj.shape.kind
    if kind == "box":
        return 0.5 * np.array(s)
    if kind == "cylinder":
        return np.array([s[0], s[0], 0.5 * s[1]])
    if kind == "capsule":
        return np.array([s[0], s[0], 0.5 * s[1] + s[0]])
    return np.array([s[0], s[0], s[0]])  # sphere


@dataclass(frozen=True)
class SceneLayout:
    """Which objects a move's observation encodes, in order (their names, sorted).

    Attributes:
        names: the objects every task of the move carries; empty for a move whose tasks carry
            none (its observation has no scene part).
    """

    names: tuple[str, ...] = ()

    @classmethod
    def of_tasks(cls, tasks: list[Task]) -> SceneLayout:
        """The layout of a move from its tasks (its test set): the names of the first task's own
        objects, sorted.

        Raises:
            ValueError: a task whose objects are not the same names (not a fixed scenario)."""
        if not tasks:
            return cls()
        layout = cls(tuple(sorted(o.name for o in tasks[0].obstacles)))
        for task in tasks[1:]:
            layout.check(task)
        return layout

    @property
    def size(self) -> int:
        """Floats the encoding adds to the observation."""
        return FEATURES_PER_OBJECT * len(self.names)

    def check(self, task: Task) -> None:
        """Raise ValueError, naming the difference, unless ``task`` carries exactly these objects."""
        have = sorted(o.name for o in task.obstacles)
        if tuple(have) != self.names:
            missing = sorted(set(self.names) - set(have))
            extra = sorted(set(have) - set(self.names))
            raise ValueError(
                f"task {task.task_id} carries other objects than this move's scene layout (missing {missing or 'none'}, "
                f"extra {extra or 'none'}): a scene-aware observation needs every task of a move to carry the same objects."
            )

    def encode(self, task: Task) -> np.ndarray:
        """The encoding of ``task``'s objects (``size`` floats; see the module docstring)."""
        if not self.names:
            return np.zeros(0)
        self.check(task)
        by_name = {o.name: o for o in task.obstacles}
        out = np.empty((len(self.names), FEATURES_PER_OBJECT))
        for i, name in enumerate(self.names):
            obj = by_name[name]
            X = obj.X_WO.matrix()
            out[i, :3] = X[:3, 3]
            out[i, 3:9] = X[:3, :2].T.ravel()
            out[i, 9:] = half_extents(obj)
        return out.ravel()

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The encoding's lower and upper bounds (for the observation space)."""
        low = np.tile(np.concatenate([[-POSITION_BOUND] * 3, [-1.0] * 6, [0.0] * 3]), len(self.names))
        high = np.tile(np.concatenate([[POSITION_BOUND] * 3, [1.0] * 6, [EXTENT_BOUND] * 3]), len(self.names))
        return low, high
