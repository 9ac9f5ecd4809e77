"""Plain mistakes in a cell folder end in a message that names the key, the file and the fix,
at once: wrong joint counts, a named configuration outside the limits or in collision, a
read-only folder."""

import shutil

import pytest

from planning.cell.config import SHIPPED_CELLS
from planning.cell.model import Cell
from planning.cli.tasks import main as cell_tasks
from planning.errors import CellModelError

#: For each shipped cell: a configuration of its joint count added to configurations_deg.
EXTRA = {"textile": "[150.0, -100.0, 35.0, -100.0, -90.0, 0.0]", "machine-tending": "[-20.0, 30.0, 0.0, 80.0, 0.0, 70.0, 0.0]"}


@pytest.fixture(params=list(SHIPPED_CELLS))
def folder(request, tmp_path):
    d = tmp_path / "cell"
    shutil.copytree(SHIPPED_CELLS[request.param], d, ignore=shutil.ignore_patterns("policies", "machine_tending", "regions"))
    return request.param, d


def _set(folder, key, value):
    """Set the top-level ``key`` of the folder's cell.yaml to the YAML text ``value``."""
    yml = folder / "cell.yaml"
    kept = [line for line in yml.read_text().splitlines() if not line.startswith(f"{key}:")]
    if key == "configurations_deg":  # its entries are indented below it
        kept = [line for line in kept if not line.startswith("  ready:")]
    yml.write_text("\n".join(kept) + f"\n{key}: {value}\n")


@pytest.mark.parametrize("key", ["configurations_deg", "ik"])
def test_a_wrong_joint_count_names_the_key(folder, key, capsys):
    name, d = folder
    short = "[0.0, 10.0, 20.0]"
    _set(d, key, f"{{parked: {short}}}" if key == "configurations_deg" else f"{{nominal_deg: {short}}}")
    want = "'configurations_deg.parked' must be a list of" if key == "configurations_deg" else "'ik.nominal_deg' must be a list of"
    with pytest.raises(CellModelError, match=want):
        Cell(d)
    assert cell_tasks(["--models", str(d), "--segment", "1", "--tasks", "2", "--no-progress"]) == 2
    assert want in capsys.readouterr().err


def test_a_named_configuration_outside_the_limits_is_refused_at_load(folder):
    name, d = folder
    far = EXTRA[name].replace("[", "[400.0, ", 1).replace(", 0.0]", "]", 1)
    _set(d, "configurations_deg", f"{{parked: {far}}}")
    with pytest.raises(CellModelError, match="the configuration 'parked' is unusable: .*outside its limits"):
        Cell(d)


def test_a_goal_configuration_in_collision_is_refused_at_once_with_its_pairs(tmp_path, capsys):
    d = tmp_path / "cell"
    shutil.copytree(SHIPPED_CELLS["machine-tending"], d, ignore=shutil.ignore_patterns("policies", "regions"))
    yml = d / "cell.yaml"
    text = yml.read_text()
    text = text.replace("  ready: [-20.0, 30.0, 0.0, 80.0, 0.0, 70.0, 0.0]", "  ready: [-20.0, 90.0, 0.0, 80.0, 0.0, 70.0, 0.0]")
    yml.write_text(text.replace("    goal: {configuration: home}", "    goal: {configuration: ready}"))
    assert cell_tasks(["--models", str(d), "--segment", "3", "--tasks", "2", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "the goal of move 3 (retreat) is the configuration 'ready', which is in collision (" in err
    assert " with floor" in err or " with conveyor" in err  # the colliding pair, named
