"""Shared fixtures: one real Drake cell per test session (loading it takes ~0.2 s); copies of the
shipped model folder; every test's planner registrations undone after it. A test marked by its
cost (``ray``, ``training``, ``browser``, ``notebook``) is ``slow`` too, so the unit layer is
``pytest -m "not slow"`` and ``pytest -m ray`` (say) picks the Ray tests alone."""

import shutil

import numpy as np
import pytest

from planning.cell.config import DEFAULT_MODEL_DIR
from planning.cell.model import Cell
from planning.planners.registry import registry_snapshot, restore_registry

#: The markers of costly tests, each of which makes a test slow as well (pyproject.toml lists them).
COSTLY = ("ray", "training", "browser", "notebook")


def pytest_collection_modifyitems(items) -> None:
    for item in items:
        if any(item.get_closest_marker(name) for name in COSTLY):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(autouse=True)
def _undo_planner_registrations():
    """The registry as it was before the test, whatever the test registered or replaced."""
    saved = registry_snapshot()
    yield
    restore_registry(saved)


@pytest.fixture(scope="session")
def cell() -> Cell:
    return Cell()


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture()
def models_without_policies(tmp_path):
    """The shipped cell folder without its policies."""
    d = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, d, ignore=shutil.ignore_patterns("policies"))
    return d


@pytest.fixture()
def models_without_policies_or_test_sets(tmp_path):
    """The shipped cell folder with its regions, without its policies and test sets."""
    d = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, d, ignore=shutil.ignore_patterns("test_sets", "policies"))
    return d
