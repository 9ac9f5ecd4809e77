"""Shared fixtures: one real Drake cell per test session (loading it takes ~0.2 s)."""

import numpy as np
import pytest

from planning.cell import BobbinMode, TextileCell


@pytest.fixture(scope="session")
def cell() -> TextileCell:
    return TextileCell()


@pytest.fixture()
def free_cell(cell: TextileCell) -> TextileCell:
    """The shared cell outside any ``holding`` block: no bobbin in its collision model."""
    assert cell.bobbin.mode is BobbinMode.ABSENT
    return cell


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
