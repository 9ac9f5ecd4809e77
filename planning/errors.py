"""Errors a user of the toolkit can act on: each says what was wrong and what was expected."""


class CellModelError(ValueError):
    """A model file of the cell is missing or malformed."""


class ConfigurationError(ValueError):
    """A joint configuration is unusable (wrong length, not finite, or outside the limits)."""


class UnknownMoveError(ValueError):
    """A segment number or name that the cell does not define."""


class PublishedTasksError(ValueError):
    """New tasks were asked of a move whose tasks are the published problems of its test set (a
    benchmark's): they are loaded (``load_test_set``), never drawn."""
