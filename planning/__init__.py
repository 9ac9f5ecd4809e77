"""Planning toolkit for the textile cell: the Drake cell model, tasks, IK, planners and metrics."""

from planning.cell import BobbinMode, BobbinState, Clearance, TextileCell
from planning.errors import CellModelError, ConfigurationError, UnknownSegmentError
from planning.query import EMPTY_QUERY, AttachedObject, CellQuery, FixedObject, ObjectPose, Shape

__all__ = [
    "EMPTY_QUERY",
    "AttachedObject",
    "BobbinMode",
    "BobbinState",
    "CellModelError",
    "CellQuery",
    "Clearance",
    "ConfigurationError",
    "FixedObject",
    "ObjectPose",
    "Shape",
    "TextileCell",
    "UnknownSegmentError",
]
