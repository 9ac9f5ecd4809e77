"""The library checks what the CLIs check: test sets, regions and policies read without naming a
cell are checked against the cell whose folder holds them, and rl-eval names the cell it uses."""

import shutil

import pytest

from planning.cell.config import SHIPPED_CELLS
from planning.cell.fingerprint import StaleArtifactError
from planning.cell.model import Cell
from planning.regions.iris import load_regions
from planning.tasks import load_test_set
from rl.evaluation import play_test_set
from rl.policy import load_policy

#: For each shipped cell: its scene file and one obstacle's pose there, and the pose moved 3 cm.
EDITS = {
    "textile": ("textile_cell.sdf", "<pose>-0.76 -0.62 0.06 0 0 0</pose>", "<pose>-0.73 -0.62 0.06 0 0 0</pose>"),
    "machine-tending": ("machine_tending.sdf", "<pose>0.35 0.86 0.50 0 0 0</pose>", "<pose>0.38 0.86 0.50 0 0 0</pose>"),
}


@pytest.fixture(params=list(EDITS))
def edited(request, tmp_path):
    """A copy of a shipped cell with one obstacle moved: its artifacts were made for the original."""
    d = tmp_path / "edited"
    shutil.copytree(SHIPPED_CELLS[request.param], d, ignore=shutil.ignore_patterns("__pycache__", "__init__.py", "machine_tending"))
    scene, old, new = EDITS[request.param]
    text = (d / scene).read_text()
    assert old in text
    (d / scene).write_text(text.replace(old, new, 1))
    return d


def test_a_stale_test_set_is_refused_without_a_cell(edited):
    with pytest.raises(StaleArtifactError, match="test set was made for another cell"):
        load_test_set(2, directory=edited / "test_sets")
    with pytest.raises(StaleArtifactError):
        load_test_set(2, path=edited / "test_sets" / "segment_2.json")


def test_stale_regions_are_refused_without_a_fingerprint(edited):
    with pytest.raises(StaleArtifactError, match="region file was made for another cell"):
        load_regions(2, edited)


def test_a_stale_policy_is_refused_when_played_without_a_cell(edited):
    policy = load_policy(next((edited / "policies").glob("hm-ddpg-segment2.pt")))
    with pytest.raises(StaleArtifactError, match="policy was made for another cell"):
        play_test_set(policy, 2, episodes=1, max_steps=5)


@pytest.mark.parametrize("name", list(SHIPPED_CELLS))
def test_a_policy_plays_in_the_cell_whose_folder_holds_it(name, capsys):
    from rl.cli.eval import main as rl_eval

    folder = SHIPPED_CELLS[name]
    policy = load_policy(folder / "policies" / "hm-ddpg-segment2.pt")
    played = play_test_set(policy, 2, episodes=2, max_steps=5)  # no cell named: the folder's
    assert len(played) == 2 and all(r.task_id.startswith("test-s2-") for r in played)
    assert rl_eval(["--policy", str(folder / "policies" / "hm-ddpg-segment2"), "--episodes", "2", "--max-steps", "5", "--no-progress"]) == 0
    assert f"cell {folder} (fingerprint {Cell(folder).fingerprint})" in capsys.readouterr().err
