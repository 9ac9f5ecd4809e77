"""MotionBenchMaker's problems as the vamp-planner 0.6.4 archive lays them out, from the three
problems and the Panda model the repository ships (tests/data/mbm)."""

import io
import tarfile
from pathlib import Path

from helpers_cli import TESTS_DIR

DATA = TESTS_DIR / "data" / "mbm"
TOP = "vamp_planner-0.6.4/resources/panda"


def pack_mbm_archive(into: Path, problems: Path = DATA / "problems") -> Path:
    """The shipped files as the archive holds them (the collision meshes standing in for the
    visual ones the URDF names), written to ``into``; returns the archive's path."""
    inner = io.BytesIO()
    with tarfile.open(fileobj=inner, mode="w:bz2") as t:
        t.add(problems, arcname="problems")
    archive = into / "vamp_planner-0.6.4.tar.gz"
    with tarfile.open(archive, "w:gz") as t:
        for name in ("panda.urdf", "panda.srdf"):
            t.add(DATA / "panda" / name, arcname=f"{TOP}/{name}")
        for mesh in sorted((DATA / "panda" / "meshes" / "collision").iterdir()):
            for kind in ("collision", "visual"):
                t.add(mesh, arcname=f"{TOP}/meshes/{kind}/{mesh.name}")
        info = tarfile.TarInfo(f"{TOP}/problems.tar.bz2")
        info.size = len(inner.getvalue())
        t.addfile(info, io.BytesIO(inner.getvalue()))
    return archive
