"""The toolkit installs with its cells: every file of models/ (the textile cell, and the
machine-tending cell in models/machine_tending/) is in the wheel."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # builds a wheel
def test_the_wheel_ships_every_model_file(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(tmp_path), str(ROOT)],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("*.whl")
    shipped = {n.removeprefix("cell_models/") for n in zipfile.ZipFile(wheel).namelist() if n.startswith("cell_models/")}
    # Caches the toolkit writes into a cell folder (.cache/: prepared models, sphere models) are
    # derived and ignored by git, not part of the cell.
    files = {
        p.relative_to(ROOT / "models").as_posix()
        for p in (ROOT / "models").rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and ".cache" not in p.parts
    }
    assert files and files <= shipped, sorted(files - shipped)
    assert {"cell.yaml", "ur5_claw.urdf", "textile_cell.sdf", "policies/hm-ddpg-segment2.pt"} <= shipped
    assert {
        "machine_tending/cell.yaml",
        "machine_tending/iiwa_gripper.urdf",
        "machine_tending/machine_tending.sdf",
        "machine_tending/test_sets/segment_2.json",
    } <= shipped
