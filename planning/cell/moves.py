"""A cell's tasks as named moves: where each starts and ends, and what is carried or standing.

A :class:`Move` goes from a start :class:`Endpoint` to a goal :class:`Endpoint`. An endpoint is a
named configuration (``home``), or a TCP pose on a sampled spot: a point drawn uniformly in one
of the cell's spot boxes (W, m), to which the endpoint's offsets are added in turn (W, m), with
the cell's tool orientation. A move may carry an object (attached to the tool by its grasp
transform) and have objects standing on its spots (obstacles). Its teach points (W, m) are the
Cartesian via points a route through it follows (the spline planner, kto's initial guess, the
learned planner's route reward).

The textile cell's segments 1-3 are three moves (:mod:`planning.cell.textile` reads them from
the keys of the original ``cell.yaml`` layout): home to above a bobbin standing on spot B; the
bobbin carried from above B to above spot C; from above the placed bobbin back home. A segment
is a move: the command line's ``--segment`` (the paper's word) names a move. Moves are numbered from 1
in the order ``cell.yaml`` lists them; ``--segment N`` picks move N.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planning.cell.query import AttachedObject, FixedObject, ObjectPose, Shape

Vector3 = tuple[float, float, float]


@dataclass(frozen=True)
class CarriedObject:
    """An object a move can carry or have standing on a spot.

    Attributes:
        name: its name (body pairs name it so; ``<name>(held)`` when carried).
        shape: its collision shape, centred on the object's frame O.
        base_to_centre: O in its base frame B: standing on a spot, B sits at the spot (W, m).
        grasp: O in the TCP frame T while it is carried.
    """

    name: str
    shape: Shape
    base_to_centre: ObjectPose
    grasp: ObjectPose

    def standing_at(self, spot: np.ndarray) -> FixedObject:
        """The object standing with its base at ``spot`` (W, m), as a fixed object."""
        centre = np.asarray(spot, dtype=float) + list(self.base_to_centre.xyz)
        return FixedObject(self.name, self.shape, ObjectPose(tuple(centre.tolist()), self.base_to_centre.rpy))

    def held(self) -> AttachedObject:
        """The object in the tool, as an attached object."""
        return AttachedObject(f"{self.name}(held)", self.shape, self.grasp)

    def footprint(self) -> tuple[np.ndarray, np.ndarray]:
        """Offsets (m) from a spot to the low and high corners of the object's axis-aligned
        bounding box when it stands there (for an unrotated box, cylinder, capsule or sphere)."""
        kind, size = self.shape.kind, self.shape.size
        if kind == "box":
            half = np.array(size) / 2
        elif kind == "cylinder":
            half = np.array([size[0], size[0], size[1] / 2])
        elif kind == "capsule":
            half = np.array([size[0], size[0], size[1] / 2 + size[0]])
        else:
            half = np.array([size[0]] * 3)
        centre = np.array(self.base_to_centre.xyz)
        return centre - half, centre + half


@dataclass(frozen=True)
class Endpoint:
    """Where a move starts or ends: a named configuration, or a TCP pose on a sampled spot."""

    configuration: str | None = None
    spot: str | None = None
    offsets: tuple[Vector3, ...] = ()

    def __post_init__(self) -> None:
        if (self.configuration is None) == (self.spot is None):
            raise ValueError("an endpoint is either a named configuration or a pose on a spot, not both or neither.")

    def position(self, spot: np.ndarray) -> np.ndarray:
        """The TCP position (W, m) on the drawn ``spot``: the spot plus each offset in turn."""
        p = np.asarray(spot, dtype=float)
        for offset in self.offsets:
            p = p + list(offset)
        return p


@dataclass(frozen=True)
class Move:
    """One named move of the cell (see the module docstring)."""

    number: int
    name: str
    start: Endpoint | None  # None for a published move
    goal: Endpoint | None
    carried: str | None = None
    standing: tuple[tuple[str, str], ...] = ()  # (object, spot)
    teach_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    #: Test-set draws and training tasks of this move are seeded from this (the set's fixed seed).
    test_set_seed: int = 0
    #: The route the learned planner's reward follows: "taught" (start, IK of the teach points,
    #: goal) or "straight" (the straight joint move).
    reward_route: str = "taught"
    #: Its tasks are the problems of its test set (a benchmark's), not drawn: it has no start or
    #: goal endpoint, and each task brings its own obstacles.
    published: bool = False

    def __post_init__(self) -> None:
        if self.published != (self.start is None and self.goal is None) or (self.start is None) != (self.goal is None):
            raise ValueError("a move has a start and a goal endpoint, unless its tasks are published (then neither).")

    @property
    def spot_names(self) -> tuple[str, ...]:
        """The spots the move draws, in the order they are drawn: its start's, its goal's, then
        those its standing objects use (none for a published move)."""
        names: list[str] = []
        ends = () if self.start is None or self.goal is None else (self.start.spot, self.goal.spot)
        for name in (*ends, *(spot for _, spot in self.standing)):
            if name is not None and name not in names:
                names.append(name)
        return tuple(names)

    def describe(self) -> dict:
        """Everything that defines the move, as plain data (the cell's fingerprint hashes it)."""

        def end(e: Endpoint | None) -> dict | None:
            return None if e is None else {"configuration": e.configuration, "spot": e.spot, "offsets": list(e.offsets)}

        return {
            "number": self.number,
            "name": self.name,
            **({"tasks": "published"} if self.published else {}),
            "start": end(self.start),
            "goal": end(self.goal),
            "carried": self.carried,
            "standing": [list(s) for s in self.standing],
            "teach_points": np.asarray(self.teach_points, dtype=float).tolist(),
            "test_set_seed": self.test_set_seed,
            "reward_route": self.reward_route,
        }


@dataclass(frozen=True)
class SpotBox:
    """The axis-aligned box in the world frame W (m) a spot is drawn in. A flat box has
    ``low[2] == high[2]``."""

    low: np.ndarray
    high: np.ndarray

    def contains(self, point: np.ndarray, tol: float = 1e-9) -> bool:
        """True if ``point`` (W, m) lies inside the box (boundary included)."""
        p = np.asarray(point, dtype=float)
        return bool(np.all(p >= self.low - tol) and np.all(p <= self.high + tol))

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """A uniformly drawn point of the box (W, m)."""
        return self.low + rng.random(3) * (self.high - self.low)
