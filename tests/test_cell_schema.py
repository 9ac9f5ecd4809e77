"""``cell.yaml`` against its schema (planning.cell.schema): typo'd keys refused with the nearest
valid one, values checked with their key path, the reference page made from the schema."""

from pathlib import Path

import pytest
import yaml

from planning.cell.config import SHIPPED_CELLS, load_cell_config
from planning.cell.schema import schema_reference, validate_cell_file
from planning.errors import CellModelError

ROOT = Path(__file__).resolve().parents[1]


def _cell_yaml(name: str) -> dict:
    return yaml.safe_load((SHIPPED_CELLS[name] / "cell.yaml").read_text())


def _refused(data: dict, *words: str) -> str:
    with pytest.raises(CellModelError) as err:
        validate_cell_file(data, Path("cell.yaml"))
    for w in words:
        assert w in str(err.value), str(err.value)
    return str(err.value)


@pytest.mark.parametrize("name", list(SHIPPED_CELLS))
def test_the_shipped_cells_follow_the_schema(name):
    validate_cell_file(_cell_yaml(name), Path("cell.yaml"))
    load_cell_config(SHIPPED_CELLS[name])


@pytest.mark.parametrize("name", list(SHIPPED_CELLS))
def test_a_typo_in_the_planning_margin_is_refused_with_the_right_key(name):
    data = _cell_yaml(name)
    data["planing_margin"] = data.pop("planning_margin", 0.03)
    _refused(data, "'planing_margin': unknown key", "did you mean 'planning_margin'?")


def test_a_typo_in_the_carried_object_is_refused_with_the_right_key():
    data = _cell_yaml("machine-tending")
    move = data["moves"][1]
    move["carry"] = move.pop("carried")
    _refused(data, "'moves[1].carry': unknown key", "did you mean 'carried'?")


def test_a_typo_in_the_textile_layout_is_refused_with_the_right_key():
    data = _cell_yaml("textile")
    data["bobbin"]["grip_dept"] = data["bobbin"].pop("grip_depth")
    _refused(data, "'bobbin.grip_dept': unknown key", "did you mean 'grip_depth'?")
    data = _cell_yaml("textile")
    data["carry"] = "part"  # no key near it: the valid keys are listed
    _refused(data, "'carry': unknown key", "the keys here are arm_model")


@pytest.mark.parametrize(
    "name, path, value, words",
    [
        ("textile", ("home_deg", 1), float("nan"), "'home_deg[1]': Input should be a finite number"),
        ("textile", ("home_deg", 1), "ninety", "'home_deg[1]'"),
        ("textile", ("tool_down_rpy_deg",), [180.0, 0.0], "'tool_down_rpy_deg': List should have at least 3 items"),
        ("textile", ("bobbin", "radius"), -0.04, "'bobbin.radius': Input should be greater than 0"),
        ("textile", ("region_1", "high"), [-0.7, -0.2, 0.0], "'region_1': high < low"),
        ("textile", ("planning_margin",), 0.5, "'planning_margin': Input should be less than or equal to 0.1"),
        ("textile", ("planning_margin",), True, "'planning_margin'"),
        ("machine-tending", ("ik", "seeds"), 1.5, "'ik.seeds': Input should be a valid integer"),
        ("machine-tending", ("ik", "seeds"), 0, "'ik.seeds': Input should be greater than or equal to 1"),
        ("machine-tending", ("objects", "blank", "shape"), "cube", "'objects.blank.shape': Input should be 'box'"),
        ("machine-tending", ("moves", 0, "goal", "offsets", 0), [0.0, 0.05], "'moves[0].goal.offsets[0]'"),
        ("machine-tending", ("moves", 2, "reward_route"), "curved", "'moves[2].reward_route'"),
        ("machine-tending", ("moves", 1, "test_set_seed"), -1, "'moves[1].test_set_seed'"),
    ],
)
def test_each_value_is_checked_with_its_key_path(name, path, value, words):
    data = _cell_yaml(name)
    holder = data
    for part in path[:-1]:
        holder = holder[part]
    holder[path[-1]] = value
    _refused(data, words, "docs/cell-yaml.md")


def test_the_two_layouts_are_not_mixed():
    data = _cell_yaml("machine-tending")
    data["bobbin"] = _cell_yaml("textile")["bobbin"]
    _refused(data, "bobbin belong to the textile layout")
    data = _cell_yaml("textile")
    del data["region_2"]
    _refused(data, "needs region_2 (or list the cell's moves)")
    data = _cell_yaml("textile")
    del data["teach_points"][3]
    _refused(data, "teach_points needs an entry for segment 3")


def test_an_endpoint_is_a_configuration_or_a_spot():
    data = _cell_yaml("machine-tending")
    data["moves"][0]["start"] = {"configuration": "home", "spot": "conveyor"}
    _refused(data, "'moves[0].start': an endpoint must name a configuration, or a spot")


def test_the_reference_page_is_made_from_the_schema():
    page = (ROOT / "docs" / "cell-yaml.md").read_text()
    assert page == schema_reference(), "docs/cell-yaml.md is stale: run `make docs`"
    for key in ("planning_margin", "carried", "offsets", "grip_depth", "seed_spread"):
        assert f"| `{key}` |" in page
