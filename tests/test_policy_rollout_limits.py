"""A learned planner's rollout runs to the step limit its policy was trained with, and the hint
for a missing policy gives the settings the shipped policies needed."""

import shutil

import pytest

from planning.cell.config import SHIPPED_CELLS
from planning.cell.model import Cell
from planning.planners.base import PlannerUnavailable
from rl.planner import SHIPPED_TRAINING_SETTINGS, PolicyPlanner


@pytest.mark.parametrize("name", list(SHIPPED_CELLS))
def test_a_rollout_runs_to_the_policys_own_step_limit(name):
    cell = Cell(SHIPPED_CELLS[name])
    planner = PolicyPlanner(cell, policy="hm-ddpg")
    planner.prepare(2)
    trained = planner._nets[2].meta["provenance"]["max_steps"]
    assert trained == 400 and planner._envs[2].max_steps == trained
    mine = PolicyPlanner(cell, policy="hm-ddpg", max_steps=50)
    mine.prepare(2)
    assert mine._envs[2].max_steps == 50


def test_a_missing_policy_names_the_settings_the_shipped_ones_needed(tmp_path):
    d = tmp_path / "cell"
    shutil.copytree(SHIPPED_CELLS["machine-tending"], d, ignore=shutil.ignore_patterns("policies", "regions"))
    with pytest.raises(PlannerUnavailable) as err:
        PolicyPlanner(Cell(d), policy="hm-ddpg").prepare(1)
    assert SHIPPED_TRAINING_SETTINGS == "--gamma 0.9 --max-steps 400"
    assert f"--algo hm-ddpg {SHIPPED_TRAINING_SETTINGS} --export" in str(err.value)
