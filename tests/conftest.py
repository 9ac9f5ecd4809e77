"""Shared fixtures: one real Drake cell per test session (loading it takes ~0.2 s)."""

import numpy as np
import pytest

from planning.cell import TextileCell


@pytest.fixture(scope="session")
def cell() -> TextileCell:
    return TextileCell()


@pytest.fixture()
def free_cell(cell: TextileCell) -> TextileCell:
    """The shared cell with no bobbin in its collision model."""
    cell.remove_bobbin()
    return cell


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
