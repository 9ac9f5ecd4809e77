"""Arms as their description packages ship them: example-robot-data's UR10 and Panda (STL
collision meshes, package:// URIs, a URDF's own world link, the Panda's prismatic fingers held
fixed) load as cells with only cell.yaml and a scene written (tests/cells/), and every classical
planner runs on them."""

import importlib.util
import shutil
from pathlib import Path

import pytest

from planning.cell.model import Cell
from planning.cell.query import EMPTY_QUERY
from planning.errors import CellModelError

CELLS = Path(__file__).resolve().parent / "cells"
CLASSICAL = "rrtconnect,rrt,rrtstar,prm,aorrtc,spline,kto,gcs"


def _share() -> Path:
    spec = importlib.util.find_spec("cmeel")
    if spec is None or not spec.submodule_search_locations:
        pytest.fail("example-robot-data is not installed: it is a dev dependency (pip install -e '.[dev]')")
    share = Path(list(spec.submodule_search_locations)[0]).parent / "cmeel.prefix" / "share" / "example-robot-data"
    assert (share / "robots").is_dir(), share
    return share


def cell_folder(tmp_path: Path, name: str) -> Path:
    """tests/cells/<name> copied, its package map pointed at the installed example-robot-data."""
    d = tmp_path / name
    shutil.copytree(CELLS / name, d)
    yml = d / "cell.yaml"
    yml.write_text(yml.read_text().replace("EXAMPLE_ROBOT_DATA", str(_share())))
    return d


@pytest.mark.parametrize("name, joints", [("ur10", 6), ("panda", 7)])
def test_the_arm_loads_with_its_meshes_converted_once(tmp_path, name, joints):
    d = cell_folder(tmp_path, name)
    cell = Cell(d)
    assert cell.num_joints == joints and not cell.in_collision(cell.home, EMPTY_QUERY)
    cached = sorted((d / ".cache" / "models").glob("*/meshes/*.obj"))
    assert cached, "the STL collision meshes were converted to OBJ in the cell's cache"
    stamp = {p: p.stat().st_mtime_ns for p in cached}
    again = Cell(d)
    assert again.fingerprint == cell.fingerprint
    assert {p: p.stat().st_mtime_ns for p in sorted((d / ".cache" / "models").glob("*/meshes/*.obj"))} == stamp  # reused


def test_the_package_meshes_are_part_of_the_fingerprint(tmp_path):
    d = cell_folder(tmp_path, "ur10")
    before = Cell(d).fingerprint
    copy = tmp_path / "erd"
    shutil.copytree(_share() / "robots" / "ur_description", copy / "robots" / "ur_description")
    yml = d / "cell.yaml"
    yml.write_text(yml.read_text().replace(str(_share()), str(copy)))
    assert Cell(d).fingerprint == before  # the same files elsewhere: the same cell
    mesh = copy / "robots" / "ur_description" / "meshes" / "ur10" / "collision" / "forearm.stl"
    mesh.write_bytes(mesh.read_bytes()[:-50] + bytes(50))
    assert Cell(d).fingerprint != before  # a mesh changed: another cell


def test_what_a_description_package_gets_wrong_is_named(tmp_path):
    d = cell_folder(tmp_path, "panda")
    yml = d / "cell.yaml"
    text = yml.read_text()
    yml.write_text(text.replace("package_map: {example-robot-data: ", "package_map: {robot-data: "))
    with pytest.raises(CellModelError, match="the package 'example-robot-data' is not in cell.yaml's package_map"):
        Cell(d)
    yml.write_text(text.replace("panda_finger_joint2: 0.02", "panda_finger_joint3: 0.02"))
    with pytest.raises(CellModelError, match="fixed_joints names 'panda_finger_joint3'"):
        Cell(d)
    yml.write_text(text.replace("fixed_joints: {panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}", ""))
    with pytest.raises(CellModelError, match="must be a list of 9 numbers"):  # the fingers count as joints then
        Cell(d)
    yml.write_text(text)
    scene = d / "scene.sdf"
    scene.write_text(scene.read_text().replace("<static>true</static>", ""))
    with pytest.raises(CellModelError, match="the scene's model 'panda_cell' can move"):
        Cell(d)


def test_cell_fingerprint_fails_for_a_cell_that_cannot_load(tmp_path, capsys):
    from planning.cli.fingerprint import main as cell_fingerprint

    d = cell_folder(tmp_path, "ur10")
    assert cell_fingerprint(["--models", str(d)]) == 0
    (d / "scene.sdf").write_text((d / "scene.sdf").read_text().replace("<static>true</static>", ""))
    assert cell_fingerprint(["--models", str(d)]) == 2
    assert "can move" in capsys.readouterr().err


@pytest.mark.slow  # about two minutes a cell, kto's share of it the most
@pytest.mark.parametrize("name", ["ur10", "panda"])
def test_every_classical_planner_runs_on_the_arm(tmp_path, name, capsys):
    from planning.cli.compare import main as plan_compare
    from planning.cli.tasks import main as cell_tasks
    from planning.compare import load_records

    d = cell_folder(tmp_path, name)
    assert cell_tasks(["--models", str(d), "--segment", "2", "--tasks", "8", "--no-progress"]) == 0
    out = tmp_path / "run"
    assert (
        plan_compare(
            [
                "--models",
                str(d),
                "--segment",
                "2",
                "--planners",
                CLASSICAL,
                "--trials",
                "5",
                "--workers",
                "1",
                "--no-progress",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "gcs: not run:" in text and "cell-regions" in text  # no regions grown for it
    _, records = load_records(out / "trials.json")
    ran = {r.planner for r in records}
    assert ran == set(CLASSICAL.split(",")) - {"gcs"}
    assert all(r.certified for r in records if r.success)
    for planner in ("rrtconnect", "prm", "spline"):
        assert sum(r.success for r in records if r.planner == planner) >= 3, planner
