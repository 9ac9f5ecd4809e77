"""Planning tasks of a cell: one task is a start and a goal of one of its moves (its
"segments", :mod:`planning.cell.moves`), drawn by a seeded sampler; the frozen test sets.

The textile cell's segments: 1, A -> B (home to the approach pose above a bobbin on the table,
spot B in Region 1); 2, B -> C (the bobbin held in the claw, to the placing approach above the
platform, spot C in Region 2); 3, C -> A (after the release, from above the placed bobbin home).

A task is kept only if its start and goal configurations are collision-free IK solutions in
the move's query (its carried and standing objects). Success of any planner is judged against the task's goal pose with
:data:`POSITION_TOLERANCE` and :data:`ORIENTATION_TOLERANCE`.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform

from planning.cell.config import DEFAULT_MODEL_DIR
from planning.cell.ik import solve_ik
from planning.cell.model import Cell
from planning.cell.moves import Endpoint, Move
from planning.cell.poses import pose_from_dict, pose_to_dict
from planning.cell.query import CellQuery, FixedObject
from planning.errors import PublishedTasksError, UnknownMoveError
from planning.scenarios import Scenario, load_scenario, scenario_path

#: Success: TCP within this distance of the goal position (m). Same for every planner.
POSITION_TOLERANCE = 0.01
#: Success: TCP within this rotation angle of the goal orientation (rad, 5 degrees).
ORIENTATION_TOLERANCE = float(np.radians(5.0))

#: Tasks per segment in a shipped frozen test set (each move's seed: ``Move.test_set_seed``).
TEST_SET_SIZE = 500
TEST_SET_DIR = DEFAULT_MODEL_DIR / "test_sets"
#: A training task whose bobbin spots lie within this distance (m) of a test task's is redrawn.
TEST_SET_EXCLUSION_RADIUS = 0.005


def move_number(value: int | str) -> int:
    """A move (segment) number from an int or its text, at least 1 (which moves a cell has,
    :meth:`planning.cell.config.CellConfig.move` says). Raises UnknownMoveError."""
    try:
        if isinstance(value, bool) or (isinstance(value, float) and not float(value).is_integer()):
            raise ValueError(value)
        n = int(value)
    except (TypeError, ValueError, OverflowError):
        raise UnknownMoveError(f"unknown segment {value!r}: a segment is a move's number, 1, 2, ...") from None
    if n < 1:
        raise UnknownMoveError(f"unknown segment {value!r}: a segment is a move's number, 1, 2, ...")
    return n


#: Joint angles closer than this (rad) are the same configuration: a task from one to the
#: other is refused.
SAME_CONFIGURATION_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Task:
    """One planning query.

    Attributes:
        segment: the number of the cell's move (:mod:`planning.cell.moves`) it is a task of, from 1.
        task_id: a stable name, e.g. ``"test-s2-0007"``.
        start_q: start configuration (rad).
        goal_pose: goal pose X_WT of the TCP (W).
        goal_q: a collision-free IK solution of ``goal_pose`` (rad); home A for segment 3.
        spots: the drawn spots (W, m), in the order the move names them: the textile cell's B
            for segment 1, B and C for segment 2, C for segment 3.
        goal_ik_calls: IK solver calls it took to find ``goal_q`` (0 when the goal is a joint
            configuration, as home A is); planners that plan to ``goal_q`` report them.
        obstacles: the task's own fixed objects (W), beside its move's: a published problem's
            scene (an imported benchmark's); none for a drawn task.
    """

    segment: int
    task_id: str
    start_q: np.ndarray
    goal_pose: RigidTransform
    goal_q: np.ndarray
    spots: np.ndarray
    goal_ik_calls: int = 0
    obstacles: tuple[FixedObject, ...] = ()

    def __post_init__(self) -> None:
        """Hold read-only copies of the configurations and spots, so no planner can change the
        task every planner shares (``task.goal_q[5] += 0.3`` raises); refuse a task whose start
        is its goal: there is no motion to plan, and a zero-length path cannot be timed, so every
        planner would be recorded as failing it."""
        for name in ("start_q", "goal_q", "spots"):
            value = np.array(getattr(self, name), dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        start, goal = self.start_q, self.goal_q
        if start.shape == goal.shape and np.all(np.abs(start - goal) <= SAME_CONFIGURATION_TOLERANCE):
            raise ValueError(
                f"task {self.task_id}: its start configuration equals its goal configuration (within "
                f"{SAME_CONFIGURATION_TOLERANCE:g} rad): there is nothing to plan; give a goal elsewhere."
            )

    def copy(self) -> Task:
        """The same task with a pose of its own (the arrays are read-only already): what a
        planner is handed, so that nothing it does reaches the harness's task."""
        return replace(self, goal_pose=RigidTransform(self.goal_pose))

    def query(self, cell: Cell, *, margin: float = 0.0, self_margin: float = 0.0) -> CellQuery:
        """The collision query this task is planned in: its move's carried and standing
        objects on its spots (:meth:`Cell.move_query`) and its own obstacles, with clearance
        ``margin`` (m) from the environment and ``self_margin`` (m) between the arm's links."""
        query = cell.move_query(cell.config.move(int(self.segment)), self.spots, margin=margin)
        query = replace(query, self_margin=self_margin) if self_margin else query
        return replace(query, fixed=query.fixed + self.obstacles) if self.obstacles else query

    def to_dict(self) -> dict:
        """JSON-friendly form; floats round-trip exactly."""
        return {
            "segment": int(self.segment),
            "task_id": self.task_id,
            "start_q": self.start_q.tolist(),
            "goal_pose": pose_to_dict(self.goal_pose),
            "goal_q": self.goal_q.tolist(),
            "spots": self.spots.tolist(),
            "goal_ik_calls": self.goal_ik_calls,
            **({"obstacles": [o.to_dict() for o in self.obstacles]} if self.obstacles else {}),
        }

    @classmethod
    def from_dict(cls, d: dict) -> Task:
        """Inverse of :meth:`to_dict`."""
        return cls(
            segment=move_number(d["segment"]),
            task_id=str(d["task_id"]),
            start_q=np.asarray(d["start_q"], dtype=float),
            goal_pose=pose_from_dict(d["goal_pose"]),
            goal_q=np.asarray(d["goal_q"], dtype=float),
            spots=np.asarray(d["spots"], dtype=float),
            goal_ik_calls=int(d.get("goal_ik_calls", 0)),
            obstacles=tuple(FixedObject.from_dict(o) for o in d.get("obstacles", ())),
        )


# ---------------------------------------------------------------------- named goal poses


def endpoint_pose(cell: Cell, endpoint: Endpoint, spots: dict[str, np.ndarray]) -> RigidTransform:
    """The TCP pose X_WT of a pose endpoint of a move with its spots drawn (by name, W, m): its
    spot plus its offsets, with the cell's tool orientation."""
    if endpoint.spot is None:
        raise ValueError("a configuration endpoint has no pose of its own: take the cell's FK of the configuration.")
    return RigidTransform(cell.tool_down, endpoint.position(spots[endpoint.spot]))


# ---------------------------------------------------------------------- sampling


def _check_configuration_endpoints(cell: Cell, move: Move) -> None:
    """Refuse at once a move whose start or goal is a named configuration in collision with the
    cell or with the object it carries: no draw of its spots can free it.

    Raises:
        CellModelError: naming the configuration, the move and the colliding pairs.
    """
    from planning.errors import CellModelError

    carried_only = cell.move_query(replace(move, standing=()), {})
    for end, which in ((move.start, "start"), (move.goal, "goal")):
        if end is None or end.configuration is None:
            continue
        q = cell.config.configurations[end.configuration]
        if cell.in_collision(q, carried_only):
            pairs = "; ".join(f"{a} with {b}" for a, b in cell.colliding_pairs(q, carried_only))
            raise CellModelError(
                f"{cell.config.model_dir / 'cell.yaml'}: the {which} of move {move.number} ({move.name}) is the configuration "
                f"'{end.configuration}', which is in collision ({pairs}) whatever spots are drawn; choose a free configuration."
            )


class TaskSampler:
    """Draws tasks of any segment from one seed.

    Every random choice (bobbin spots, IK initial guesses) comes from one
    ``numpy.random.Generator`` seeded with ``seed``, so a seed gives the same task sequence.

    Args:
        cell: the cell.
        seed: the seed.
        exclude: tasks that must never be drawn, besides (``exclude_test_sets``) the cell's frozen test sets; a
            draw whose spots lie within :data:`TEST_SET_EXCLUSION_RADIUS` of one is redrawn.
        max_attempts: draws per task before giving up with an error.
        id_prefix: prefix of the generated task ids.
        ik_method: the IK of the start and goal poses (:func:`planning.cell.ik.solve_ik`):
            ``"numeric"`` by default, the IK that made the frozen test sets and the training
            tasks of the shipped policies, so both regenerate bit-for-bit; ``"auto"`` takes the
            closed form on a UR5 (a few of its goal configurations may then lie on another
            branch).
    """

    def __init__(
        self,
        cell: Cell,
        seed: int,
        *,
        exclude: Iterable[Task] | None = None,
        exclude_test_sets: bool = True,
        max_attempts: int = 200,
        id_prefix: str | None = None,
        ik_method: str = "numeric",
    ) -> None:
        self.cell = cell
        self.ik_method = ik_method
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.max_attempts = max_attempts
        self.id_prefix = id_prefix if id_prefix is not None else f"seed{self.seed}"
        self.drawn = 0  # tasks drawn so far (numbers the task ids)
        self._excluded: dict[int, np.ndarray] = {}
        self._exclude_test_sets = exclude_test_sets
        self._test_sets_read: set[int] = set()
        self._add_excluded(list(exclude) if exclude is not None else [])
        self._scenarios: dict[int, Scenario | None] = {}
        self._published: dict[int, list[np.ndarray]] = {}

    def _add_excluded(self, tasks: list[Task]) -> None:
        for t in tasks:
            key = int(t.segment)
            row = t.spots.reshape(1, -1)
            self._excluded[key] = row if key not in self._excluded else np.vstack([self._excluded[key], row])

    def _is_excluded(self, segment: int, spots: np.ndarray) -> bool:
        if self._exclude_test_sets and segment not in self._test_sets_read:
            # A move's test set is read when its first task is drawn (and must be this cell's).
            self._test_sets_read.add(segment)
            path = test_set_path(segment, self.cell.config.test_set_dir)
            if path.is_file():
                self._add_excluded(load_test_set(segment, path, cell=self.cell))
        rows = self._excluded.get(int(segment))
        if rows is None:
            return False
        return bool(np.min(np.linalg.norm(rows - spots.reshape(1, -1), axis=1)) < TEST_SET_EXCLUSION_RADIUS)

    def _ik(self, pose: RigidTransform, query: CellQuery) -> tuple[np.ndarray | None, int]:
        res = solve_ik(self.cell, pose, query, rng=self.rng, method=self.ik_method)
        return res.q, res.solver_calls

    def sample(self, segment: int) -> Task:
        """Draw one task of move ``segment`` (:mod:`planning.cell.moves`): its spots in the order
        the move names them, then the IK of its start pose and of its goal pose, each
        collision-free in the move's query and keeping the cell's planning margin (a start or
        goal the searching planners would call invalid is drawn again); a configuration
        endpoint is taken as it is, a goal one checked for collision. Raises RuntimeError after ``max_attempts`` failed draws."""
        cell, cfg = self.cell, self.cell.config
        move = cfg.move(int(segment))
        seg = int(move.number)
        if move.start is None or move.goal is None:
            scenario = self._scenarios.get(seg) if seg in self._scenarios else load_scenario(cfg.model_dir, move.name, cell.num_joints)
            self._scenarios[seg] = scenario
            if scenario is None:
                raise PublishedTasksError(
                    f"move {seg} ({move.name}) of {cfg.model_dir} has published tasks: its problems are its test set "
                    f"({test_set_path(seg, cfg.test_set_dir)}), and no new ones can be drawn without a scenario "
                    f"({scenario_path(cfg.model_dir, move.name)}, see planning.scenarios); load them with load_test_set."
                )
            return self._sample_scenario(seg, scenario)
        start_end, goal_end = move.start, move.goal
        _check_configuration_endpoints(cell, move)
        for _ in range(self.max_attempts):
            drawn = {name: cfg.spots[name].sample(self.rng) for name in move.spot_names}
            spots = np.vstack([drawn[name] for name in move.spot_names]) if drawn else np.zeros((0, 3))
            if self._is_excluded(seg, spots):
                continue
            query = cell.move_query(move, drawn)
            keeps_margin = query.with_margin(cfg.planning_margin)
            if start_end.configuration is not None:
                start_q = cfg.configurations[start_end.configuration]
            else:
                start, _ = self._ik(endpoint_pose(cell, start_end, drawn), query)
                if start is None or cell.in_collision(start, keeps_margin):
                    continue
                start_q = start
            if goal_end.configuration is not None:
                goal_q, calls = cfg.configurations[goal_end.configuration], 0
                goal = cell.tcp_pose(goal_q)
                if cell.in_collision(goal_q, query):
                    continue
            else:
                goal = endpoint_pose(cell, goal_end, drawn)
                goal_ik, calls = self._ik(goal, query)
                if goal_ik is None or cell.in_collision(goal_ik, keeps_margin):
                    continue
                goal_q = goal_ik
            task = Task(seg, f"{self.id_prefix}-s{seg}-{self.drawn:04d}", start_q, goal, goal_q, spots, calls)
            self.drawn += 1
            return task
        raise RuntimeError(
            f"no reachable, collision-free task for segment {seg} ({move.name}) in {self.max_attempts} draws: "
            "check its spots and offsets in cell.yaml."
        )

    def _sample_scenario(self, seg: int, scenario: Scenario) -> Task:
        """A task of the published move ``seg`` drawn from its scenario: a scene, a target, the
        IK of its grasp; the start and goal free of contact in the scene (the benchmark's
        validity), the scene never one of the published problems'."""
        cell = self.cell
        if seg not in self._published:
            # A scene is refused when every object lies within TEST_SET_EXCLUSION_RADIUS of its
            # place in one of the published problems (the test set is never trained on).
            path = test_set_path(seg, cell.config.test_set_dir)
            published = load_test_set(seg, path, cell=cell) if path.is_file() else []
            self._published[seg] = [_scene_centres(t.obstacles, scenario) for t in published if t.obstacles]
        for _ in range(self.max_attempts):
            scene = scenario.draw_scene(self.rng)
            centres = _scene_centres(scene, scenario)
            if any(np.max(np.linalg.norm(centres - other, axis=1)) < TEST_SET_EXCLUSION_RADIUS for other in self._published[seg]):
                continue
            target = scenario.targets[int(self.rng.integers(len(scenario.targets)))]
            goal = scenario.grasp_pose(scene, target)
            query = CellQuery(fixed=scene)
            if cell.in_collision(scenario.start_q, query):
                continue
            goal_q, calls = self._ik(goal, query)
            if goal_q is None:
                continue
            task = Task(seg, f"{self.id_prefix}-s{seg}-{self.drawn:04d}", scenario.start_q, goal, goal_q, np.zeros((0, 3)), calls, scene)
            self.drawn += 1
            return task
        raise RuntimeError(
            f"no collision-free task of segment {seg} from its scenario {scenario.path} in {self.max_attempts} draws: "
            "check its objects, variations and grasp."
        )

    def sample_many(self, segment: int, n: int) -> list[Task]:
        """``n`` tasks of one segment, in draw order."""
        return [self.sample(segment) for _ in range(n)]


def _scene_centres(objects: tuple[FixedObject, ...], scenario: Scenario) -> np.ndarray:
    """The centres (W, m) of a scene's objects, in the scenario's order."""
    by_name = {o.name: o for o in objects}
    return np.array([by_name[o.name].X_WO.xyz if o.name in by_name else (np.inf,) * 3 for o in scenario.objects])


# ---------------------------------------------------------------------- frozen test sets


def test_set_path(segment: int, directory: Path | None = None) -> Path:
    """Where the frozen test set of ``segment`` is stored."""
    return (directory or TEST_SET_DIR) / f"segment_{move_number(segment)}.json"


def test_set_fingerprint(segment: int, directory: Path | None = None) -> str:
    """The fingerprint of the frozen test set of ``segment`` in ``directory``: a hash of its
    file's bytes (:data:`planning.cell.fingerprint.FINGERPRINT_LENGTH` hex digits; "" when there is
    none). A set remade with other tasks, or for an edited cell, has another one."""
    import hashlib

    from planning.cell.fingerprint import FINGERPRINT_LENGTH

    path = test_set_path(segment, directory)
    if not path.is_file():
        return ""
    return hashlib.sha256(path.read_bytes()).hexdigest()[:FINGERPRINT_LENGTH]


def generate_test_set(cell: Cell, segment: int, n: int = TEST_SET_SIZE, seed: int | None = None, *, progress: bool = False) -> list[Task]:
    """Regenerate a frozen test set: ``n`` tasks from the segment's fixed seed, or ``seed``
    (bit-for-bit the same for the same cell); a progress bar with ``progress``."""
    seg = cell.config.move(move_number(segment)).number
    if seed is None:
        seed = cell.config.move(seg).test_set_seed
    sampler = TaskSampler(cell, seed, exclude_test_sets=False, id_prefix="test")
    draws = range(n)
    if progress:
        from tqdm import tqdm

        draws = tqdm(draws, desc=f"segment {int(seg)} tasks", unit="task", leave=False)
    return [sampler.sample(seg) for _ in draws]


def write_test_set(cell: Cell, segment: int, *, n: int = TEST_SET_SIZE, seed: int | None = None, progress: bool = False) -> Path:
    """Draw ``n`` tasks of ``segment`` (from its fixed test-set seed, or ``seed``) and write them
    as the cell's frozen test set, with the cell's fingerprint (``cell-tasks``); its path."""
    from planning.cell.fingerprint import FINGERPRINT_KEY

    seg = cell.config.move(move_number(segment)).number
    seed = cell.config.move(seg).test_set_seed if seed is None else int(seed)
    tasks = generate_test_set(cell, seg, n, seed, progress=progress)
    path = test_set_path(seg, cell.config.test_set_dir)
    save_tasks(tasks, path, segment=int(seg), seed=seed, n=n, **{FINGERPRINT_KEY: cell.fingerprint})
    return path


def save_tasks(tasks: list[Task], path: Path, **meta) -> None:
    """Write tasks as JSON, atomically (:func:`planning.files.atomic_path`); ``meta`` (e.g. the
    cell's fingerprint, ``cell_fingerprint=cell.fingerprint``) goes beside them."""
    from planning.files import write_atomic

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps({"meta": meta, "tasks": [t.to_dict() for t in tasks]}, indent=1))


def make_test_sets_command(model_dir: Path | None, segment: int | None = None) -> str:
    """The command that makes the frozen test set(s) of the cell in ``model_dir``."""
    models = f" --models {model_dir}" if model_dir is not None else ""
    seg = f" --segment {move_number(segment)}" if segment is not None else ""
    return f"cell-tasks{models}{seg}"


def load_test_set(segment: int, path: Path | None = None, *, directory: Path | None = None, cell: Cell | None = None) -> list[Task]:
    """The frozen test set of ``segment``.

    Read from ``path``, else from ``directory/segment_N.json``, else from ``cell``'s own folder
    (``cell.config.test_set_dir``), else from the shipped ``models/test_sets``. The set must have
    been made for ``cell`` (its fingerprint, :mod:`planning.cell.fingerprint`), or without one for the
    cell whose folder holds it (``<cell>/test_sets/``); a file elsewhere is taken as it is.

    Raises:
        FileNotFoundError: no test set there (the message says how to make one).
        planning.cell.fingerprint.StaleArtifactError: the set was made for another cell.
        ValueError: the file is damaged or holds tasks of another segment.
    """
    seg = move_number(segment)
    if directory is None and cell is not None:
        directory = cell.config.test_set_dir
    path = Path(path) if path is not None else test_set_path(seg, directory)
    model_dir = Path(directory).parent if directory is not None else None
    if not path.is_file():
        raise FileNotFoundError(
            f"frozen test set for segment {int(seg)} not found at {path}; make it with `{make_test_sets_command(model_dir, seg)}`."
        )
    try:
        doc = json.loads(path.read_text())
        tasks = [Task.from_dict(d) for d in doc["tasks"]]
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable test set ({type(exc).__name__}: {exc}); regenerate it.") from exc
    from planning.cell.fingerprint import check_artifact, fingerprint_of

    if cell is not None:
        check_artifact(path, fingerprint_of(doc), cell.fingerprint, make_test_sets_command(cell.config.model_dir, seg), "test set")
    elif (path.resolve().parent.parent / "cell.yaml").is_file():  # a set in a cell folder: checked against that cell
        from planning.cell.config import load_cell_config
        from planning.cell.fingerprint import cell_fingerprint

        folder = path.resolve().parent.parent
        check_artifact(
            path, fingerprint_of(doc), cell_fingerprint(load_cell_config(folder)), make_test_sets_command(folder, seg), "test set"
        )
    if any(t.segment != seg for t in tasks):
        raise ValueError(f"{path} holds tasks of another segment than {int(seg)}.")
    return tasks
