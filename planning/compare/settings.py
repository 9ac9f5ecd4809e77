"""How a comparison runs: :class:`ComparisonSettings`, checked once at the edge (the CLI or a
notebook), frozen, stored in a run's ``run.json`` and handed whole to every worker; the timings
a trial may use (:data:`TIMINGS`) and where trials may run (:data:`BACKENDS`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from planning.cell.model import Cell
from planning.pipeline.jerk_timing import smooth_with_ruckig
from planning.pipeline.timing import TimedPath
from planning.planners.base import MAX_TIME_LIMIT

#: Where trials run when not in this process (:mod:`planning.compare.backends`): ``auto`` (Ray
#: where it is installed, else a process pool), ``ray`` or ``pool``.
BACKENDS = ("auto", "ray", "pool")
#: Seeds must fit SQLite's signed 64-bit INTEGER (the benchmark database stores them).
MAX_SEED = 2**63 - 1


class SettingsError(ValueError):
    """A comparison setting is unusable: ``field`` names it, the message says what it must be."""

    def __init__(self, field: str, requirement: str) -> None:
        super().__init__(f"{field} {requirement}")
        self.field, self.requirement = field, requirement


@dataclass(frozen=True)
class TimingStage:
    """One way ``run_trial`` times a path: TOPP-RA always, then ``smooth`` (if any) turns its
    trajectory into another under the cell's jerk limits, which is re-checked the same way,
    jerk included."""

    name: str
    description: str
    smooth: Callable[[TimedPath, Cell], TimedPath] | None = None


def _ruckig(traj: TimedPath, cell: Cell) -> TimedPath:
    return smooth_with_ruckig(traj, cell.velocity_limits, cell.acceleration_limits, cell.jerk_limits)


#: The timings by name (``plan-compare --timing``): a stage added here is a valid timing of
#: the settings, the CLI and the records.
TIMINGS: dict[str, TimingStage] = {
    "toppra": TimingStage("toppra", "time-optimal TOPP-RA within the velocity and acceleration limits"),
    "ruckig": TimingStage("ruckig", "TOPP-RA, then Ruckig's jerk-limited smoothing within cell.yaml's jerk_limits", _ruckig),
}


#: The settings a run's records depend on: what ``run.json`` stores and a resumed run must
#: match. ``workers``, ``address`` and ``backend`` say where trials run, not what they are.
RECORDED_SETTINGS = ("trials", "seed", "time_limit", "simplify", "timing", "planner_options")


@dataclass(frozen=True)
class ComparisonSettings:
    """How a comparison runs, checked here once for the library and the CLI alike.

    Attributes:
        trials: tasks drawn from the frozen test set (at least 1; at most the set's size,
            which :func:`select_tasks` checks against the set).
        seed: fixes the tasks and every planner's randomness; 0 .. 2^63 - 1 (SQLite's INTEGER).
        time_limit: wall-clock safety net per plan (s, > 0 and at most :data:`MAX_TIME_LIMIT`:
            OMPL's timed termination overflows near 1e10 s and then ends a plan at once).
        simplify: shortcut every path with the one shortcutter before timing.
        timing: one of :data:`TIMINGS`.
        workers: worker processes (1: in this process).
        address: a Ray cluster to run the trials on (``host:port``, ``ray://...``, ``auto``;
            None: a local Ray with ``workers`` CPUs when ``workers`` > 1). The settings read no
            environment variable: ``plan-compare`` takes ``RAY_ADDRESS`` as its ``--address``.
        backend: ``auto`` (Ray where it is installed, else a process pool), ``ray`` or
            ``pool`` (:mod:`planning.compare.backends`).
        planner_options: options by planner name, over its registered ones (e.g.
            ``{"rrtconnect": {"max_checks": 200000}}``; ``plan-compare --planner-option
            rrtconnect.max_checks=200000``); each planner's options class checks them.

    Raises:
        SettingsError: a value outside these ranges (its ``field`` names which).
    """

    trials: int
    seed: int = 0
    time_limit: float = 5.0
    simplify: bool = True
    timing: str = "toppra"
    workers: int = 1
    address: str | None = None
    backend: str = "auto"
    planner_options: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        def whole(v) -> bool:
            return not isinstance(v, bool) and isinstance(v, (int, np.integer))

        if not whole(self.trials) or self.trials < 1:
            raise SettingsError("trials", f"must be at least 1, got {self.trials!r}.")
        if not whole(self.seed) or not 0 <= int(self.seed) <= MAX_SEED:
            raise SettingsError("seed", f"must be an integer from 0 to {MAX_SEED} (it is stored in SQLite), got {self.seed!r}.")
        try:
            limit_ok = math.isfinite(float(self.time_limit)) and float(self.time_limit) > 0
        except (TypeError, ValueError):
            limit_ok = False
        if not limit_ok:
            raise SettingsError("time_limit", f"must be a positive number of seconds, got {self.time_limit!r}.")
        if float(self.time_limit) > MAX_TIME_LIMIT:
            raise SettingsError(
                "time_limit",
                f"must be at most {MAX_TIME_LIMIT:g} s (one day), got {self.time_limit!r}: "
                f"it is a safety net, the planners stop on their check budgets.",
            )
        if self.timing not in TIMINGS:
            raise SettingsError("timing", f"must be one of {', '.join(TIMINGS)}, got {self.timing!r} (unknown timing).")
        if not whole(self.workers) or self.workers < 1:
            raise SettingsError("workers", f"must be at least 1, got {self.workers!r}.")
        if self.address is not None and (not isinstance(self.address, str) or not self.address.strip()):
            raise SettingsError("address", f"must be a Ray cluster's address (host:port, ray://..., auto), got {self.address!r}.")
        if self.backend not in BACKENDS:
            raise SettingsError("backend", f"must be one of {', '.join(BACKENDS)}, got {self.backend!r}.")
        options = self.planner_options
        if not isinstance(options, dict) or not all(isinstance(k, str) and isinstance(v, dict) for k, v in options.items()):
            raise SettingsError("planner_options", f"must map planner names to their options, got {options!r}.")
        for name, given in options.items():
            for key, value in given.items():
                if not isinstance(key, str) or not (value is None or isinstance(value, (bool, int, float, str))) or value != value:
                    raise SettingsError("planner_options", f"{name}.{key} must be a number, a truth value, a word or None, got {value!r}.")

    def to_json(self) -> dict:
        """The recorded settings (:data:`RECORDED_SETTINGS`) as JSON values."""
        return {name: getattr(self, name) for name in RECORDED_SETTINGS}

    def options_of(self, planner: str) -> dict[str, Any]:
        """The options given for ``planner`` (none: its registered ones)."""
        return dict(self.planner_options.get(planner, {}))

    @classmethod
    def from_json(cls, data: dict, **where) -> ComparisonSettings:
        """The settings :meth:`to_json` wrote (other keys ignored), run where ``where`` says
        (``workers``, ``address``, ``backend``).

        Raises:
            SettingsError: a value outside the ranges; KeyError: a recorded setting is missing.
        """
        known = {f.name for f in fields(cls)}
        unknown = set(where) - known
        if unknown:
            raise TypeError(f"unknown settings {sorted(unknown)}; the settings are {sorted(known)}.")
        optional: dict[str, Any] = {"planner_options": {}}  # recorded since #35: an older run.json ran with none
        recorded: dict[str, Any] = {
            name: data[name] if name in data or name not in optional else optional[name] for name in RECORDED_SETTINGS
        }
        return cls(**recorded, **where)
