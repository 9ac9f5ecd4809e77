"""Planning toolkit for robot cells: the Drake cell model, tasks, IK, planners, the pipeline
every planner's path goes through, and the comparison of planners."""

from planning.cell.model import Cell, Clearance
from planning.cell.query import EMPTY_QUERY, AttachedObject, CellQuery, FixedObject, ObjectPose, Shape
from planning.errors import CellModelError, ConfigurationError, UnknownMoveError

__all__ = [
    "EMPTY_QUERY",
    "AttachedObject",
    "Cell",
    "CellModelError",
    "CellQuery",
    "Clearance",
    "ConfigurationError",
    "FixedObject",
    "ObjectPose",
    "Shape",
    "UnknownMoveError",
]
