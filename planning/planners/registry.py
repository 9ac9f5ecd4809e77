"""Planners by name. Entries are import strings, loaded only when asked for.

So ``plan-compare --planners rrtconnect`` never imports torch, and a cell engineer can add a
planner without editing the harness::

    from planning.planners import register_planner
    register_planner("my-planner", "my_package.my_module:MyPlanner", some_option=3)

or, for every run, from an installed package's entry point in the group
:data:`ENTRY_POINT_GROUP`, as Gymnasium loads plug-in environments (the learned planners of
this project's ``rl`` package register that way, so ``planning`` never names ``rl``)::

    [project.entry-points."planning.planners"]
    my_package = "my_package.plugin:register"   # a function that calls register_planner(...)

The registry holds the built-in planners, then those of the entry points (in the order of
their names), then any registered at run time. A planner class takes ``(cell, **options)`` and
implements :class:`planning.planners.base.Planner`.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import warnings
from dataclasses import dataclass, field

from planning.cell.model import Cell
from planning.planners.base import Planner

#: The entry-point group whose functions register planners (each is called once, with no arguments).
ENTRY_POINT_GROUP = "planning.planners"


@dataclass(frozen=True)
class PlannerEntry:
    """Registry entry: ``target`` is ``"module:Class"``; ``options`` go to the constructor."""

    target: str
    options: dict = field(default_factory=dict)
    description: str = ""


#: Every sampling planner's check budget: a million states checked. With the sphere filter
#: (:class:`planning.planners.ompl.OmplOptions`) an OMPL check costs 10-20 us here where most
#: states are free, so a search the budget ends takes seconds, not minutes: the hard problems of
#: MotionBenchMaker's narrow sets need 0.4-1M checks. The same for every cell: a straight crossing
#: of the joint box at the edge step is 650-770 checks for every shipped and imported cell.
SEARCH_BUDGET = 1_000_000
#: The anytime planners' refinement after their first solution (checks).
REFINE_BUDGET = 10_000

_REGISTRY: dict[str, PlannerEntry] = {
    "rrtconnect": PlannerEntry(
        "planning.planners.ompl:OmplPlanner", {"algorithm": "rrtconnect", "max_checks": SEARCH_BUDGET}, "OMPL RRT-Connect (1M checks)"
    ),
    "rrtconnect-ik": PlannerEntry(
        "planning.planners.ompl:OmplPlanner",
        {"algorithm": "rrtconnect", "max_checks": SEARCH_BUDGET, "goal_branches": True},
        "OMPL RRT-Connect to every collision-free IK branch of the goal pose (1M checks)",
    ),
    "rrtconnect-fast": PlannerEntry(
        "planning.planners.sphere_rrtconnect:SphereRrtConnect",
        {"max_checks": SEARCH_BUDGET},
        "RRT-Connect over the cell's sphere model, compiled (numba; 1M sphere checks); proven on the Drake geometry",
    ),
    "rrt": PlannerEntry("planning.planners.ompl:OmplPlanner", {"algorithm": "rrt", "max_checks": SEARCH_BUDGET}, "OMPL RRT (1M checks)"),
    "rrtstar": PlannerEntry(
        "planning.planners.ompl:OmplPlanner",
        {"algorithm": "rrtstar", "max_checks": SEARCH_BUDGET, "refine_checks": REFINE_BUDGET},
        "OMPL RRT* (anytime: a first solution within 1M checks, then 10k checks of refinement)",
    ),
    "prm": PlannerEntry(
        "planning.planners.ompl:OmplPlanner",
        {"algorithm": "prm", "max_checks": SEARCH_BUDGET},
        "OMPL PRM (first solution within 1M checks; not seed-deterministic: OMPL grows its roadmap in a thread)",
    ),
    "aorrtc": PlannerEntry(
        "planning.planners.ompl:OmplPlanner",
        {"algorithm": "aorrtc", "max_checks": SEARCH_BUDGET, "refine_checks": REFINE_BUDGET},
        "OMPL AORRTC (anytime: a first solution within 1M checks, then 10k checks of refinement)",
    ),
    "spline": PlannerEntry("planning.planners.spline:SplinePlanner", {}, "cubic spline through IK of the teach points"),
    "gcs": PlannerEntry(
        "planning.planners.gcs:GcsPlanner", {}, "Drake GcsTrajectoryOptimization over the shipped IrisZo regions (Clarabel)"
    ),
    "kto": PlannerEntry("planning.planners.kto:KtoPlanner", {}, "Drake KinematicTrajectoryOptimization from the taught route (SNOPT)"),
}
_PLUGINS_LOADED = False


def _load_plugins() -> None:
    """Call every :data:`ENTRY_POINT_GROUP` entry point's function once (a failing one is
    skipped with a warning that names it: one broken plug-in must not take the others down)."""
    global _PLUGINS_LOADED
    if _PLUGINS_LOADED:
        return
    _PLUGINS_LOADED = True
    for ep in sorted(importlib.metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        try:
            ep.load()()
        except Exception as exc:  # noqa: BLE001 - reported, and the other plug-ins still load
            warnings.warn(
                f"planner plug-in {ep.name!r} ({ep.value}) failed to register: {type(exc).__name__}: {exc}", RuntimeWarning, stacklevel=2
            )


def register_planner(name: str, target: str, *, description: str = "", replace: bool = False, **options) -> None:
    """Add a planner under ``name``; ``target`` is ``"module:Class"``.

    Raises:
        ValueError: ``target`` is not ``module:Class``, ``name`` is empty or has a comma (it
            could not be named in ``--planners``), or ``name`` is taken and ``replace`` is not
            given (a built-in or earlier row is never replaced by accident).
    """
    if ":" not in target:
        raise ValueError(f"planner target must look like 'package.module:ClassName', got {target!r}.")
    if not name.strip() or "," in name or name != name.strip():
        raise ValueError(f"planner name must be non-empty, without commas or surrounding spaces, got {name!r}.")
    _load_plugins()  # first, so a plug-in's entry never replaces this one
    if name in _REGISTRY and not replace:
        raise ValueError(f"planner name {name!r} is taken ({_REGISTRY[name].target}); choose another name (see --list-planners).")
    _REGISTRY[name] = PlannerEntry(target, dict(options), description)


def register_from_spec(spec: str) -> str:
    """Register a planner from ``"NAME=MODULE:CLASS"`` (``plan-compare --register``); its name.

    Raises:
        ValueError: ``spec`` is not of that form, or :func:`register_planner` refuses it.
    """
    name, sep, target = spec.partition("=")
    if not sep or not name:
        raise ValueError(f"--register expects NAME=MODULE:CLASS, got {spec!r}.")
    register_planner(name, target)
    return name


def planner_names(spec: str | None) -> list[str]:
    """The planners a comma-separated ``spec`` names (every registered one for None), checked:
    registered, at least one, none twice.

    Raises:
        ValueError: an empty list, an unknown name (the message lists the valid ones) or a
            name given twice.
    """
    names = [n.strip() for n in spec.split(",") if n.strip()] if spec is not None else available_planners()
    if not names:
        raise ValueError(
            f"{spec!r} names no planner; give comma-separated names, e.g. rrtconnect,spline (or leave --planners out for all)."
        )
    unknown = [n for n in names if n not in available_planners()]
    if unknown:
        raise ValueError(f"unknown planner(s) {', '.join(unknown)}; valid planners: {', '.join(available_planners())}.")
    check_planner_names(names)
    return names


def check_planner_names(names: list[str]) -> None:
    """Raise ValueError if ``names`` is empty or names a planner twice (its trials would count twice)."""
    if not names:
        raise ValueError("no planner named: give at least one planner name (see --list-planners).")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"planner(s) named more than once: {', '.join(twice)}; each planner runs once per task.")


def registry_snapshot() -> dict[str, PlannerEntry]:
    """A copy of the registry (to hand to worker processes, or to restore after a test)."""
    _load_plugins()
    return dict(_REGISTRY)


def restore_registry(entries: dict[str, PlannerEntry]) -> None:
    """Make the registry exactly ``entries`` (see :func:`registry_snapshot`); the plug-ins are
    not loaded again."""
    global _PLUGINS_LOADED
    _PLUGINS_LOADED = True
    _REGISTRY.clear()
    _REGISTRY.update(entries)


def available_planners() -> list[str]:
    """Registered planner names, in registration order."""
    _load_plugins()
    return list(_REGISTRY)


def planner_entry(name: str) -> PlannerEntry:
    """The registry entry of ``name``. Raises KeyError listing the valid names."""
    _load_plugins()
    if name not in _REGISTRY:
        raise KeyError(f"unknown planner {name!r}; valid planners: {', '.join(_REGISTRY)}.")
    return _REGISTRY[name]


def _planner_class(name: str) -> tuple[PlannerEntry, type]:
    """The entry registered as ``name`` and the class it names.

    Raises:
        KeyError: ``name`` is not registered; ImportError: the class cannot be imported.
    """
    entry = planner_entry(name)
    module_name, _, class_name = entry.target.partition(":")
    try:
        return entry, getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError) as exc:
        raise ImportError(f"planner {name!r}: cannot import {entry.target} ({exc}).") from exc


def check_planner_options(name: str, options: dict) -> None:
    """Refuse ``options`` the planner registered as ``name`` does not take, before any work: its
    options class is built with them over the registered ones (a planner without one takes any).

    Raises:
        KeyError: ``name`` is not registered; ValueError: its class cannot be imported, an
            unknown option (the message lists the planner's options) or a bad value.
    """
    from dataclasses import fields

    try:
        entry, cls = _planner_class(name)
    except ImportError as exc:
        raise ValueError(f"{exc} Its options cannot be checked.") from None
    options_class = getattr(cls, "options_class", None)
    if options_class is None:
        return
    try:
        options_class(**(entry.options | options))
    except TypeError as exc:
        known = ", ".join(f.name for f in fields(options_class))
        raise ValueError(f"planner {name!r}: {exc} (its options: {known}).") from None
    except ValueError as exc:
        raise ValueError(f"planner {name!r}: {exc}") from None


def load_planner(name: str, cell: Cell, **options) -> Planner:
    """Import and construct the planner registered as ``name``, with ``options`` over its
    registered ones.

    Raises:
        KeyError: ``name`` is not registered (the message lists the valid names).
        PlannerUnavailable: the planner cannot run here (e.g. its policy file is absent).
        ImportError: the target's module or class cannot be imported.
    """
    entry, cls = _planner_class(name)
    planner = cls(cell, **(entry.options | options))
    planner.name = name
    return planner
