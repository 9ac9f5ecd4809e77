"""MotionBenchMaker's problem sets (Chamzas et al., RA-L 2022) as shipped in the source archive
of ``vamp-planner==0.6.4`` (Apache-2.0; the robot models are robowflex_resources', BSD-3-Clause),
imported as a cell folder: one published move per problem set, each set's problems its test set.

The archive is fetched once, at set-up (``make mbm-data``: ``pip download --no-deps --no-binary
vamp-planner vamp-planner==0.6.4`` into ``.cache/mbm/``); nothing is downloaded at run time.
Inside it, ``resources/<robot>/`` holds the robot (URDF, SRDF, meshes under ``meshes/``, named
``package://meshes/...``) and ``problems.tar.bz2`` (``problems/<set>_<robot>/sceneNNNN.yaml``
and ``requestNNNN.yaml``, 100 problems a set).
"""

from __future__ import annotations

import os
import re
import shutil
import tarfile
import tempfile
from dataclasses import dataclass
from pathlib import Path

from planning.errors import CellModelError
from planning.files import atomic_path
from planning.imports.cell_folder import ImportSource, write_cell
from planning.imports.moveit import MoveItProblem, read_problem
from planning.imports.robot import import_robot
from planning.scenarios import SCENARIO_DIR

#: The archive's name and where ``make mbm-data`` puts it (the repository's ``.cache/mbm/``, or
#: ``$CELL_PLANNING_DATA``).
ARCHIVE_NAME = "vamp_planner-0.6.4.tar.gz"
#: The problem sets of every robot but Baxter, in MotionBenchMaker's order.
PROBLEM_SETS = ("table_pick", "table_under_pick", "box", "bookshelf_small", "bookshelf_tall", "bookshelf_thin", "cage")
LICENCE = (
    "the problems and the archive Apache-2.0 (VAMP, KavrakiLab); the robot models BSD-3-Clause (robowflex_resources); "
    "the scenarios BSD-3-Clause (motion_bench_maker's configs, KavrakiLab)"
)
#: The scenarios transcribed from MotionBenchMaker's configs (``<robot>/<set>.yaml``): copied into
#: an imported cell's ``scenarios/`` so that tasks like a set's problems can be drawn for training.
SCENARIOS = Path(__file__).resolve().parent / "scenarios"


@dataclass(frozen=True)
class RobotSpec:
    """What the archive does not say about a robot: its planning group, the named state that is
    its home, and joint acceleration limits (rad/s^2) with their source."""

    group: str
    home_state: str
    acceleration_limits: tuple[float, ...]
    acceleration_source: str


#: The robots ``cell-import mbm`` takes.
ROBOTS: dict[str, RobotSpec] = {
    "panda": RobotSpec(
        "panda_arm", "ready", (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0), "Franka Emika's robot and interface specifications"
    ),
    "ur5": RobotSpec("manipulator", "home", (3.0, 3.0, 3.0, 3.0, 3.0, 3.0), "conservative (UR publishes no per-joint limits)"),
}


def default_archive() -> Path:
    """Where ``make mbm-data`` puts the archive: ``$CELL_PLANNING_DATA/mbm/`` if set, else the
    repository's ``.cache/mbm/``."""
    root = os.environ.get("CELL_PLANNING_DATA")
    base = Path(root) if root else Path(__file__).resolve().parents[2] / ".cache"
    return base / "mbm" / ARCHIVE_NAME


def extract_robot(archive_path: Path, robot: str, into: Path) -> Path:
    """``resources/<robot>/`` of the archive, extracted into ``into``; its folder.

    Raises:
        CellModelError: no archive there (the message says how to fetch it), or not that archive.
    """
    archive_path = Path(archive_path)
    if not archive_path.is_file():
        raise CellModelError(
            f"{archive_path} does not exist: fetch MotionBenchMaker's problem sets once with `make mbm-data` (or pass --archive)."
        )
    prefix = f"resources/{robot}/"
    with tarfile.open(archive_path) as archive:
        members = [m for m in archive.getmembers() if prefix in m.name and (m.isfile() or m.isdir())]
        urdf = [m for m in members if m.name.endswith(f"{prefix}{robot}.urdf")]
        if not urdf:
            raise CellModelError(f"{archive_path}: holds no {prefix}{robot}.urdf; is it {ARCHIVE_NAME}?")
        top = urdf[0].name[: -len(f"{prefix}{robot}.urdf")]
        archive.extractall(into, members=[m for m in members if m.name.startswith(top + prefix)], filter="data")
    folder = Path(into) / top / prefix
    with tarfile.open(folder / "problems.tar.bz2") as problems:
        problems.extractall(folder, filter="data")
    return folder


def read_sets(folder: Path, robot: str, sets: tuple[str, ...]) -> dict[str, list[MoveItProblem]]:
    """The problems of each set (``problems/<set>_<robot>/``), in their numbers' order."""
    out: dict[str, list[MoveItProblem]] = {}
    for name in sets:
        d = folder / "problems" / f"{name}_{robot}"
        if not d.is_dir():
            known = sorted(p.name.removesuffix(f"_{robot}") for p in (folder / "problems").iterdir())
            raise CellModelError(f"no problem set {name!r} for the {robot}; its sets are {', '.join(known)}.")
        numbers = sorted(m.group(1) for p in d.iterdir() if (m := re.fullmatch(r"scene(\d+)\.yaml", p.name)))
        out[name] = [read_problem(d / f"scene{n}.yaml", d / f"request{n}.yaml", n) for n in numbers]
    return out


def import_mbm(
    robot: str, out: Path, *, archive: Path | None = None, sets: tuple[str, ...] = PROBLEM_SETS, limit: int | None = None
) -> Path:
    """Import MotionBenchMaker's sets ``sets`` for ``robot`` (a key of :data:`ROBOTS`) into the
    new cell folder ``out``: the robot, ``cell.yaml`` and the test sets; ``limit`` keeps the
    first problems of each set only (a quick look). Returns ``out``.

    Raises:
        CellModelError: an unknown robot or set, no archive, or a problem the importer refuses.
    """
    if robot not in ROBOTS:
        raise CellModelError(f"no robot {robot!r} in MotionBenchMaker's importer; it takes {', '.join(ROBOTS)}.")
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise CellModelError(f"{out} exists and is not an empty folder: give a new --out (an import never writes over a folder).")
    spec = ROBOTS[robot]
    archive = Path(archive) if archive is not None else default_archive()
    command = f"cell-import mbm --robot {robot} --out {out}" + (f" --limit {limit}" if limit is not None else "")
    source = ImportSource(f"MotionBenchMaker's {robot} problems from {archive.name} ({', '.join(sets)})", command, LICENCE)
    with tempfile.TemporaryDirectory(prefix="mbm-") as tmp, atomic_path(out, directory=True) as cell_dir:
        folder = extract_robot(archive, robot, Path(tmp))
        problems = read_sets(folder, robot, tuple(sets))
        if limit is not None:
            problems = {k: v[:limit] for k, v in problems.items()}
        cell_dir.mkdir()
        imported = import_robot(
            folder / f"{robot}.urdf", folder / f"{robot}.srdf", cell_dir, package_map={"meshes": folder / "meshes"}, group=spec.group
        )
        if len(spec.acceleration_limits) != len(imported.joints):
            raise CellModelError(
                f"the {robot}'s group has {len(imported.joints)} joints, its acceleration limits {len(spec.acceleration_limits)}."
            )
        home = imported.named_states.get(spec.home_state)
        if home is None:
            raise CellModelError(f"the {robot}'s SRDF has no state {spec.home_state!r}; its states: {', '.join(imported.named_states)}.")
        write_cell(
            cell_dir, imported, problems, home=home, acceleration_limits=dict(zip(imported.joints, spec.acceleration_limits)), source=source
        )
        for name in sets:  # the scenarios the toolkit has transcribed (planning.scenarios): tasks like the set's can be drawn
            known = SCENARIOS / robot / f"{name}.yaml"
            if known.is_file():
                (cell_dir / SCENARIO_DIR).mkdir(exist_ok=True)
                shutil.copyfile(known, cell_dir / SCENARIO_DIR / known.name)
        shutil.rmtree(cell_dir / ".cache", ignore_errors=True)  # the models prepared at the temporary path
    return out
