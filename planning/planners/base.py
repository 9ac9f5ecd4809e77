"""What every planner returns, and the interface the comparison harness calls."""

from __future__ import annotations

import abc
import enum
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from typing import Any

import numpy as np

from planning.cell.model import Cell
from planning.cell.query import CellQuery
from planning.failures import FailureKind, StopReason, parse_enum
from planning.tasks import Task

#: The longest wall-clock safety net per plan (s): one day. OMPL's timed termination overflows
#: from about 1e10 s and then stops a planner after one check, which reads as ``no_path``; the
#: harness refuses longer limits and the OMPL planners clamp them.
MAX_TIME_LIMIT = 86_400.0


class PlannerUnavailable(RuntimeError):
    """The planner cannot run here (e.g. its trained policy file is absent); says why."""


class PathKind(str, enum.Enum):
    """How a :class:`PlanResult`'s waypoints are joined (a ``str``: ``"linear"`` compares equal)."""

    LINEAR = "linear"  # straight joint-space segments, densified before timing
    SPLINE = "spline"  # knots of a natural cubic spline through them


@dataclass
class PlanResult:
    """A planner's answer to one task.

    Attributes:
        path: joint waypoints (rad), shape (n, 6), start first; None if no path was found.
        planning_time: wall-clock seconds spent planning (simplification excluded).
        ik_calls: inverse-kinematics solver calls the plan needed (the goal's included).
        collision_checks: configuration collision checks made while planning.
        path_kind: a :class:`PathKind`: ``LINEAR`` if consecutive waypoints are joined by
            straight joint-space segments (to be densified before timing), ``SPLINE`` if the
            waypoints are knots of a spline through them.
        raw_path: the path before simplification, when it was simplified.
        simplify_time: seconds spent simplifying (0 if not simplified).
        message: why no path was found, or other notes.
        failure_kind: when no path was found, why: a :class:`planning.failures.FailureKind` (or
            its string value; ``no_path`` if not given): e.g. ``budget_exhausted``,
            ``time_limit``, ``rollout_collision``, ``rollout_stalled``. An unknown value is
            refused here (ValueError naming it), never read as ``no_path``.
        stopped_by: what ended the search, a :class:`planning.failures.StopReason` (or its
            value): ``solution``, ``budget`` (a deterministic budget) or ``time`` (the wall
            clock, a safety net); None if not applicable. Unknown values are refused.
        progress: an anytime planner's best solution cost over the search, as (time s since
            the search started, cost: joint path length in rad, NaN before a first solution),
            for OMPL's benchmark ``progress`` table; empty for the others.
        fallback: for a planner that hands over to another where its own attempt fails (a
            hybrid), whether it did; None for a planner without one. The table counts them.
        extra: the planner's own notes for the record (scalars only), e.g. the initial guess.
    """

    path: np.ndarray | None
    planning_time: float
    ik_calls: int = 0
    collision_checks: int = 0
    path_kind: PathKind | str = PathKind.LINEAR
    raw_path: np.ndarray | None = None
    simplify_time: float = 0.0
    message: str = ""
    failure_kind: FailureKind | str | None = None
    stopped_by: StopReason | str | None = None
    progress: list[tuple[float, float]] = field(default_factory=list)
    fallback: bool | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.failure_kind = parse_enum(FailureKind, self.failure_kind, "failure kind")
        self.stopped_by = parse_enum(StopReason, self.stopped_by, "stop reason")

    @property
    def found(self) -> bool:
        return self.path is not None


class Planner(abc.ABC):
    """A planner turns a :class:`~planning.tasks.Task` into a joint path.

    Subclasses are built with the shared cell and keyword options; :meth:`plan` must be
    deterministic for a given ``seed``. A subclass that names a frozen dataclass in
    :attr:`options_class` gets its options as an instance of it (checked, typed, each stored
    once, an unknown name refused); without one they stay a plain dict.
    """

    #: Registry name, set by the registry when the planner is loaded.
    name: str = ""
    #: Whether the planner plans to the task's goal configuration (``Task.goal_q``, which IK
    #: found from the goal pose): the harness then charges that IK's time to it
    #: (``TrialRecord.ik_time``). A planner that needs no IK (a policy rollout) sets False.
    uses_task_goal: bool = True
    #: The frozen dataclass of this planner's options, or None (options kept as a dict).
    options_class: type | None = None
    #: This planner's options: an ``options_class`` instance (subclasses narrow the type).
    options: Any

    def __init__(self, cell: Cell, **options) -> None:
        self.cell = cell
        if self.options_class is None:
            self.options = dict(options)
            return
        try:
            self.options = self.options_class(**options)
        except TypeError as exc:
            known = ", ".join(f.name for f in fields(self.options_class))
            raise ValueError(f"{type(self).__name__}: {exc} ({f'its options: {known}' if known else 'it takes no options'}).") from None

    def _resolve_margin(self) -> float:
        """The clearance (m) this planner keeps from the environment: its ``margin`` option, or
        the cell's ``planning_margin`` when that is None; written back into the options (so
        ``run.json`` records the value used). For options classes with a ``margin`` field."""
        option = self.options.margin
        margin = float(self.cell.config.planning_margin if option is None else option)
        self.options = replace(self.options, margin=margin)
        return margin

    def planning_query(self, task: Task, margin: float) -> CellQuery:
        """The query a planner keeping ``margin`` (m) from the environment plans ``task`` in:
        its objects, ``margin``, and the cell's ``planning_self_margin`` (m) between the arm's
        own links (at most ``margin``: a planner at contact keeps contact from itself too)."""
        return task.query(self.cell, margin=margin, self_margin=min(float(margin), self.cell.config.planning_self_margin))

    def prepare(self, segment: int) -> None:  # noqa: B027 (most planners need no preparation)
        """Called once before a run's trials on ``segment``; raise PlannerUnavailable if the
        planner cannot run there (e.g. no trained policy for it)."""

    @abc.abstractmethod
    def plan(self, task: Task, *, seed: int, time_limit: float, simplify: bool) -> PlanResult:
        """Plan ``task`` within ``time_limit`` seconds, seeded by ``seed``.

        ``simplify`` says whether the harness will shortcut the result: it applies one
        shortcutter to every planner's path (:mod:`planning.pipeline.shortcut`), so a planner need not
        simplify its own, and one that does is compared on its raw path's length too."""

    def describe(self) -> str:
        """Settings, for the records (the SQLite plannerConfigs table among them)."""
        items = asdict(self.options) if is_dataclass(self.options) and not isinstance(self.options, type) else self.options
        return ", ".join(f"{k}={v}" for k, v in sorted(items.items()))


def count(default: int | None, *, least: int, optional: bool = False):
    """A :class:`PlannerOptions` field holding a whole number >= ``least`` (None allowed if
    ``optional``: no such limit)."""
    return field(default=default, metadata={"check": ("count", least, optional)})


def distance(default: float | None = None):
    """A :class:`PlannerOptions` field holding a distance >= 0 (m); None: the cell's default."""
    return field(default=default, metadata={"check": ("distance",)})


def step(default: float | None = None):
    """A :class:`PlannerOptions` field holding a positive joint-space step (rad); None: a default."""
    return field(default=default, metadata={"check": ("step",)})


def seconds(default: float):
    """A :class:`PlannerOptions` field holding a positive, finite duration (s)."""
    return field(default=default, metadata={"check": ("seconds",)})


def weight(default: float):
    """A :class:`PlannerOptions` field holding a non-negative cost weight."""
    return field(default=default, metadata={"check": ("weight",)})


def _number(v) -> float | None:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if np.isfinite(x) and not isinstance(v, bool) else None


@dataclass(frozen=True)
class PlannerOptions:
    """Base of the planners' frozen options dataclasses: every field declared with
    :func:`count`, :func:`distance`, :func:`step` or :func:`weight` is checked when the options
    are made (a subclass that checks more calls ``super().__post_init__()``).

    Raises:
        ValueError: a field's value is outside its range; the message names the field.
    """

    def __post_init__(self) -> None:
        for f in fields(self):
            check = f.metadata.get("check")
            if check is None:
                continue
            v = getattr(self, f.name)
            kind = check[0]
            if kind == "count":
                least, optional = check[1], check[2]
                if v is None and optional:
                    continue
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < least:
                    raise ValueError(f"{f.name} must be a whole number >= {least}, got {v!r}.")
            elif v is None and kind in ("distance", "step"):
                continue
            elif kind == "distance" and not ((x := _number(v)) is not None and x >= 0.0):
                raise ValueError(f"{f.name} must be a non-negative distance in m, got {v!r}.")
            elif kind == "step" and not ((x := _number(v)) is not None and x > 0.0):
                raise ValueError(f"{f.name} must be a positive step in rad, got {v!r}.")
            elif kind == "seconds" and not ((x := _number(v)) is not None and 0.0 < x < float("inf")):
                raise ValueError(f"{f.name} must be a positive, finite number of seconds, got {v!r}.")
            elif kind == "weight" and not ((x := _number(v)) is not None and x >= 0.0):
                raise ValueError(f"{f.name} must be a non-negative weight, got {v!r}.")
