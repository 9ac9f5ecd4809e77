"""Shared fixtures: one real Drake cell per test session (loading it takes ~0.2 s); copies of the
shipped model folder; every test's planner registrations undone after it. A test marked by its
cost (``ray``, ``training``, ``browser``, ``notebook``) is ``slow`` too, so the unit layer is
``pytest -m "not slow"`` and ``pytest -m ray`` (say) picks the Ray tests alone."""

import shutil
from pathlib import Path

import numpy as np
import pytest
from helpers_mbm import pack_mbm_archive

from planning.cell.config import DEFAULT_MODEL_DIR
from planning.cell.model import Cell
from planning.cli.cell_import import main as cell_import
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


@pytest.fixture(scope="session")
def mbm_panda(tmp_path_factory) -> Path:
    """A cell folder of the Panda's table_pick problems the repository ships
    (``tests/data/mbm``), imported by ``cell-import mbm``."""
    tmp = tmp_path_factory.mktemp("mbm-panda")
    out = tmp / "panda-cell"
    assert cell_import(["mbm", "--robot", "panda", "--archive", str(pack_mbm_archive(tmp)), "--out", str(out), "--sets", "table_pick"]) == 0
    return out
