"""The second shipped cell, machine tending: a 7-joint arm takes a blank from a conveyor, carries
it over a cabinet and through a machine's open door onto a fixture, and retreats. It is found by
name, its artifacts are made for it, and every planner row of a small comparison on all three
moves is there and re-checked by the same pipeline."""

import argparse
import json

import numpy as np
import pytest

from planning.cell.analytic_ik import ur5_tcp_offset
from planning.cell.config import DEFAULT_MODEL_DIR, SHIPPED_CELLS, shipped_cell
from planning.cell.fingerprint import artifact_status
from planning.cell.model import Cell
from planning.cli.options import cell_folder_arg
from planning.errors import CellModelError

MACHINE_TENDING = SHIPPED_CELLS["machine-tending"]
#: The learned policies the cell ships: HM-DDPG for every move, SAC for the carrying move.
SHIPPED_POLICIES = {"hm-ddpg-segment1", "hm-ddpg-segment2", "hm-ddpg-segment3", "sac-segment2"}


@pytest.fixture(scope="module")
def cell():
    return Cell(MACHINE_TENDING)


def test_shipped_cells_are_found_by_name_and_a_folder_wins(tmp_path, monkeypatch):
    assert cell_folder_arg("machine-tending") == MACHINE_TENDING == shipped_cell("machine-tending")
    assert cell_folder_arg("textile") == DEFAULT_MODEL_DIR
    monkeypatch.chdir(tmp_path)
    (tmp_path / "textile").mkdir()
    assert cell_folder_arg("textile").resolve() == (tmp_path / "textile").resolve()
    with pytest.raises(argparse.ArgumentTypeError, match="neither a folder nor a shipped cell.*machine-tending"):
        cell_folder_arg("nowhere")
    with pytest.raises(CellModelError, match="no shipped cell is called 'nowhere'"):
        shipped_cell("nowhere")


def test_it_differs_from_the_textile_cell_in_arm_layout_and_task(cell):
    textile = Cell()
    assert cell.num_joints == 7 and textile.num_joints == 6
    assert ur5_tcp_offset(cell) is None  # numeric IK: no closed form for this arm
    assert [m.name for m in cell.config.moves] == ["pick-approach", "load-machine", "retreat"]
    assert cell.config.move("load-machine").carried == "blank"
    assert cell.config.objects["blank"].shape.kind == "box"
    assert cell.fingerprint != textile.fingerprint
    # The carrying move's straight joint move runs into the cabinet on its test tasks: a planner must go round.
    from planning.tasks import load_test_set

    tasks = load_test_set(2, cell=cell)[:10]
    assert not any(cell.edge_collision_free(t.start_q, t.goal_q, t.query(cell)) for t in tasks)


def test_every_shipped_artifact_is_made_for_it(cell):
    status = {p.relative_to(MACHINE_TENDING).as_posix(): found for p, found in artifact_status(MACHINE_TENDING)}
    expected = {f"test_sets/segment_{n}.json" for n in (1, 2, 3)} | {f"regions/segment_{n}.yaml" for n in (1, 2, 3)}
    expected |= {f"policies/{stem}.json" for stem in SHIPPED_POLICIES}
    assert set(status) == expected
    assert set(status.values()) == {cell.fingerprint}
    for n in (1, 2, 3):
        assert len(json.loads((MACHINE_TENDING / f"test_sets/segment_{n}.json").read_text())["tasks"]) == 100


@pytest.mark.slow  # every planner on two tasks of each move (about a minute)
def test_every_planner_runs_on_every_move_of_the_second_cell(tmp_path, capsys):
    from helpers_cli import compare_cli

    from planning.compare.writers import load_records

    planners = ["rrtconnect", "spline", "kto", "gcs", "hm-ddpg", "sac", "hm-ddpg+rrtconnect"]
    code, out = compare_cli(
        [
            "--models",
            "machine-tending",
            "--segment",
            "all",
            "--planners",
            ",".join(planners),
            "--trials",
            "2",
            "--seed",
            "5",
            "--out",
            str(tmp_path),
        ],
        capsys,
    )
    assert code == 0, out.err
    for n in (1, 2, 3):
        meta, records = load_records(tmp_path / f"segment-{n}" / "trials.json")
        ran = set(planners) - ({"sac"} if n != 2 else set())  # SAC's policy is for the carrying move
        assert {r.planner for r in records} == ran and len(records) == 2 * len(ran)
        for r in records:
            if r.success:  # the same stages for every planner: a success was re-checked and timed
                assert r.duration > 0 and np.isfinite(r.min_clearance) and r.min_clearance >= 0
        assert all(r.success for r in records if r.planner == "rrtconnect")
        assert meta["cell_fingerprint"] == Cell(MACHINE_TENDING).fingerprint


@pytest.mark.slow  # seconds of planning or rollouts: make test runs it
def test_rl_eval_plays_the_whole_test_set_by_default(tmp_path, capsys):
    """The default episode count is the cell's test set (100 tasks here), not the textile cell's 500."""
    from rl.cli.eval import main as evaluate

    out = tmp_path / "eval.json"
    assert (
        evaluate(
            ["--policy", str(MACHINE_TENDING / "policies" / "hm-ddpg-segment1"), "--max-steps", "400", "--json", str(out), "--no-progress"]
        )
        == 0
    )
    (row,) = json.loads(out.read_text())["results"]
    assert row["noise"] == "none" and row["episodes"] == 100
