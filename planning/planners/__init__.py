"""Planners: each turns a Task into a joint path. Look them up by name in the registry."""

from planning.planners.base import Planner, PlannerUnavailable, PlanResult
from planning.planners.registry import available_planners, load_planner, planner_entry, register_planner

__all__ = [
    "PlanResult",
    "Planner",
    "PlannerUnavailable",
    "available_planners",
    "load_planner",
    "planner_entry",
    "register_planner",
]
