"""Budgets, not the clock, decide (#35 item 4): the same comparison run alone and beside three
busy loops (a loaded 2-core machine) makes the same records of every budgeted planner; RRT on
the machine-tending cell's second move at 40k checks is the case the 5 s clock used to decide
(its searches fail there)."""

import subprocess
import sys

import pytest

from planning.cell.config import SHIPPED_CELLS
from planning.cell.model import Cell
from planning.compare import ComparisonSettings, compare_planners
from planning.compare.records import TIMING_FIELDS
from planning.planners.registry import register_planner


def _records(cell):
    # RRT at its budget of issue 35 (40k checks), where the search fails: the case the clock once
    # decided (the shipped 1M checks solve most of these tasks).
    register_planner("rrt", "planning.planners.ompl:OmplPlanner", algorithm="rrt", max_checks=40_000, replace=True)
    settings = ComparisonSettings(trials=2, seed=11, workers=1)
    comparison = compare_planners(cell, ["rrt", "rrtconnect"], 2, settings, progress=False)
    return [{k: v for k, v in vars(r).items() if k not in TIMING_FIELDS} for r in comparison.records]


@pytest.mark.slow  # plans with 40k-check budgets twice, once on a loaded machine
def test_the_same_records_alone_and_beside_three_busy_loops():
    cell = Cell(SHIPPED_CELLS["machine-tending"])
    alone = _records(cell)
    loops = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(3)]
    try:
        loaded = _records(cell)
    finally:
        for p in loops:
            p.kill()
            p.wait()
    assert loaded == alone
    assert any(r["stopped_by"] == "budget" for r in alone)  # a search the budget ended, which the clock once decided
