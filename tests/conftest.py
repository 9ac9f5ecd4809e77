"""Shared fixtures: one real Drake cell per test session (loading it takes ~0.2 s); every
test's planner registrations undone after it."""

import numpy as np
import pytest

from planning.cell import TextileCell
from planning.planners.registry import registry_snapshot, restore_registry


@pytest.fixture(autouse=True)
def _undo_planner_registrations():
    """The registry as it was before the test, whatever the test registered or replaced."""
    saved = registry_snapshot()
    yield
    restore_registry(saved)


@pytest.fixture(scope="session")
def cell() -> TextileCell:
    return TextileCell()


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
