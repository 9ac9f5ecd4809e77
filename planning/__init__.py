"""Planning toolkit for the textile cell: the Drake cell model, tasks, IK, planners and metrics."""

from planning.cell import BobbinMode, BobbinState, Clearance, TextileCell
from planning.errors import CellModelError, ConfigurationError, UnknownSegmentError

__all__ = [
    "BobbinMode",
    "BobbinState",
    "CellModelError",
    "Clearance",
    "ConfigurationError",
    "TextileCell",
    "UnknownSegmentError",
]
