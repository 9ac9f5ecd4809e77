"""A cell as one Drake model: forward kinematics, collision and clearance queries.

Every part of the toolkit (tasks, IK, planners, the RL environment, metrics, the viewer) asks
the same :class:`Cell`; there is no second kinematic or collision model anywhere.

Frames: W is the world frame, which is the arm's DH base frame (z up). The TCP frame T sits at
the claw tip with z pointing out of the tool. Units: metres, radians, seconds.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker

from planning.cell.config import CellConfig, load_cell_config
from planning.cell.fingerprint import cell_fingerprint
from planning.cell.moves import Move
from planning.cell.query import EMPTY_QUERY, CellQuery
from planning.errors import CellModelError, ConfigurationError

#: Default joint-space step (rad, L2 norm over the six joints) between collision checks along
#: an edge. At the arm's full reach (~1 m lever) that is at most ~2 cm of TCP travel.
DEFAULT_EDGE_STEP = 0.02

#: Name of the collision group that holds a query's objects.
_OBJECT_GROUP = "query objects"


@dataclass(frozen=True)
class Clearance:
    """Minimum signed distance (m, negative = penetration) and the pair of bodies that realise it.

    ``distance`` is ``inf`` and the bodies are ``None`` when no pair is within the influence
    distance the query was made with.
    """

    distance: float
    body_a: str | None
    body_b: str | None


def _check_joint_limits_xml(path: Path) -> None:
    """Reject joint limits with lower > upper, or a velocity limit that is not positive, before
    Drake sees them: Drake's own checks end the interpreter (``SystemExit``) instead of raising
    an error. URDF ``<limit lower upper velocity>`` and SDF ``<axis><limit>`` are read."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return  # Drake's parser reports malformed files with a catchable error
    for joint in root.iter("joint"):
        pairs = []
        velocities = []
        for lim in joint.findall("limit"):
            pairs.append((lim.get("lower"), lim.get("upper")))
            velocities.append(lim.get("velocity"))
        for lim in joint.findall("axis/limit"):
            pairs.append((lim.findtext("lower"), lim.findtext("upper")))
            velocities.append(lim.findtext("velocity"))
        for v in velocities:
            try:
                bad = v is not None and not float(v) > 0
            except ValueError:
                bad = True
            if bad:
                raise CellModelError(
                    f"{path}: joint {joint.get('name')!r} has velocity limit {v}; "
                    f"every joint needs a positive, finite velocity limit (rad/s)."
                )
        for lo, hi in pairs:
            if lo is None or hi is None:
                continue
            try:
                lo_f, hi_f = float(lo), float(hi)
            except ValueError:
                raise CellModelError(f"{path}: joint {joint.get('name')!r} has non-numeric limits lower={lo!r} upper={hi!r}.") from None
            if not lo_f <= hi_f:
                raise CellModelError(f"{path}: joint {joint.get('name')!r} has lower limit {lo_f} > upper limit {hi_f}; swap them (rad).")


class Cell:
    """A robot cell: an arm with its tool, the scene around it and the objects its moves carry
    or have standing (the shipped default: the paper's textile cell).

    Loads the cell folder once. Collision queries use Drake's ``SceneGraphCollisionChecker`` over the
    whole plant. Each takes the state it is made in as a value, a :class:`planning.cell.query.CellQuery`
    (an attached object, fixed objects, a margin): the cell keeps none between calls, and one
    cell may be shared between threads (its queries take turns; see the collision section).

    Args:
        model_dir: folder with ``cell.yaml`` and the model files it names (default: shipped).
        edge_step: joint-space step (rad) between checks along edges, see ``DEFAULT_EDGE_STEP``.
        meshcat: if given, a ``MeshcatVisualizer`` is added to the same diagram (see
            :meth:`publish`).
    """

    def __init__(
        self,
        model_dir: str | Path | None = None,
        *,
        edge_step: float = DEFAULT_EDGE_STEP,
        meshcat: Meshcat | None = None,
    ) -> None:
        if not (np.isfinite(edge_step) and edge_step > 0):
            raise ValueError(f"edge_step must be a positive step in rad, got {edge_step!r}.")
        self.config: CellConfig = load_cell_config(model_dir)
        builder, arm = self._build_plant(model_dir)
        #: The arm's model instance in the plant (its bodies are the robot's).
        self.arm_instance = arm
        self._meshcat = meshcat
        if meshcat is not None:  # the diagram owns the visualizer
            MeshcatVisualizer.AddToBuilder(
                builder.builder(), builder.scene_graph(), meshcat, MeshcatVisualizerParams(role=Role.kIllustration)
            )
        diagram = builder.Build()
        self._checker = SceneGraphCollisionChecker(
            model=diagram,
            robot_model_instances=[arm],
            edge_step_size=float(edge_step),
            env_collision_padding=0.0,
            self_collision_padding=0.0,
        )
        self._lock = threading.RLock()
        self._applied: CellQuery = EMPTY_QUERY  # what the checker's collision model holds now
        self._pinned: CellQuery | None = None  # the query of an open checker_for block
        self._fingerprint: str | None = None
        # The checker owns the diagram from here on: use its plant.
        self.plant = self._checker.plant()
        self._context = self._checker.MakeStandaloneModelContext()
        self._plant_context = self._context.plant_context()
        self._tcp = self.plant.GetFrameByName(self.config.tcp_frame, arm)
        self._world = self.plant.world_frame()
        self._tcp_body_index = self._tcp.body().index()
        self._world_body_index = self.plant.world_body().index()
        self.joint_names: tuple[str, ...] = tuple(
            self.plant.get_joint(j).name() for j in self.plant.GetJointIndices(arm) if self.plant.get_joint(j).num_positions() == 1
        )
        self.lower_limits = self.plant.GetPositionLowerLimits().copy()
        self.upper_limits = self.plant.GetPositionUpperLimits().copy()
        self.velocity_limits = self.plant.GetVelocityUpperLimits().copy()
        self._lower_tol = self.lower_limits - 1e-9
        self._upper_tol = self.upper_limits + 1e-9
        self.acceleration_limits = self.config.acceleration_limits.copy()
        self.jerk_limits = self.config.jerk_limits.copy()
        self.tool_down = RotationMatrix(RollPitchYaw(self.config.tool_down_rpy))
        self._validate_model()

    def _build_plant(self, model_dir: str | Path | None) -> tuple[RobotDiagramBuilder, object]:
        """The diagram builder with the arm (welded at its base frame) and the scene, its plant
        finalised and checked: joints the toolkit plans over, a static scene, and every
        per-joint list of ``cell.yaml`` one entry a joint (a slide's entries of the ``_deg`` lists
        read as m). Returns the builder and the arm's model instance."""
        builder = RobotDiagramBuilder(time_step=0.0)
        parser = builder.parser()
        for name, folder in self.config.package_map.items():
            parser.package_map().Add(name, str(folder))
        arm = self._parse(parser, self.config.arm_model, self.config.fixed_joints)[0]
        scene = self._parse(parser, self.config.environment_model, {})
        plant = builder.plant()
        try:
            base = plant.GetFrameByName(self.config.base_frame, arm)
            plant.GetFrameByName(self.config.tcp_frame, arm)
        except RuntimeError as exc:
            raise CellModelError(
                f"{self.config.arm_model}: frames '{self.config.base_frame}' and '{self.config.tcp_frame}' "
                f"named in cell.yaml must exist in the arm model ({exc})."
            ) from exc
        root = self._weld_root(plant, arm, base)
        if root is not None:
            plant.WeldFrames(plant.world_frame(), root)
        plant.Finalize()
        slides = self._check_joints(plant, arm)
        if any(slides):  # their entries of the _deg lists are in m
            self.config = load_cell_config(model_dir, slides=slides)
        for instance in scene:
            if plant.num_positions(instance) > 0:
                raise CellModelError(
                    f"{self.config.environment_model}: the scene's model {plant.GetModelInstanceName(instance)!r} can move "
                    f"({plant.num_positions(instance)} positions): the scene must be static; mark it <static>true</static> "
                    f"or weld it to the world."
                )
        self._check_joint_lists(plant.num_positions())
        return builder, arm

    def _check_joints(self, plant, arm) -> list[bool]:
        """Refuse a joint that is not revolute or prismatic of one position; which positions are
        a prismatic joint's."""
        slides = [False] * plant.num_positions()
        for j in plant.GetJointIndices(arm):
            joint = plant.get_joint(j)
            if joint.num_positions() > 1 or (joint.num_positions() == 1 and joint.type_name() not in ("revolute", "prismatic")):
                raise CellModelError(
                    f"{self.config.arm_model}: joint {joint.name()} is a {joint.type_name()} joint ({joint.num_positions()} positions): "
                    f"the toolkit plans over revolute and prismatic joints of one position each; model it as such joints."
                )
            if joint.num_positions() == 1 and joint.type_name() == "prismatic":
                slides[joint.position_start()] = True
        return slides

    def _check_joint_lists(self, n: int) -> None:
        """Refuse a per-joint list of ``cell.yaml`` that does not hold ``n`` entries."""
        per_joint = [
            ("home_deg", self.config.home),
            ("acceleration_limits", self.config.acceleration_limits),
            ("jerk_limits", self.config.jerk_limits),
            *((f"configurations_deg.{k}", v) for k, v in self.config.configurations.items() if k != "home"),
        ]
        if self.config.ik_nominal is not None:
            per_joint.append(("ik.nominal_deg", self.config.ik_nominal))
        for key, values in per_joint:
            if len(values) != n:
                raise CellModelError(
                    f"{self.config.model_dir / 'cell.yaml'}: '{key}' must be a list of {n} numbers, one per "
                    f"joint of {self.config.arm_model.name} ({n} joints), got {len(values)}."
                )

    def _validate_model(self) -> None:
        """Limits and home pose that Drake would accept but the toolkit cannot work with."""
        path = self.config.arm_model
        for name, lim in (("velocity", self.velocity_limits), ("acceleration", self.acceleration_limits), ("jerk", self.jerk_limits)):
            bad = np.flatnonzero(~(np.isfinite(lim) & (lim > 0)))
            if bad.size:
                j = int(bad[0])
                where = path if name == "velocity" else self.config.model_dir / "cell.yaml"
                raise CellModelError(
                    f"{where}: joint {self.joint_names[j]} has {name} limit {float(lim[j])}; "
                    f"every joint needs a positive, finite {name} limit."
                )
        try:
            self.check_configuration(self.config.home, name="home_deg")
        except ConfigurationError as exc:
            raise CellModelError(f"{self.config.model_dir / 'cell.yaml'}: the home pose is unusable: {exc}") from None
        for name, q in self.config.configurations.items():
            if name != "home":
                try:
                    self.check_configuration(q, name=f"configurations_deg.{name}")
                except ConfigurationError as exc:
                    raise CellModelError(f"{self.config.model_dir / 'cell.yaml'}: the configuration '{name}' is unusable: {exc}") from None
        if self.in_collision(self.config.home, EMPTY_QUERY):
            raise CellModelError(
                f"{self.config.model_dir / 'cell.yaml'}: the home pose home_deg "
                f"{np.degrees(self.config.home).round(2).tolist()} deg is in collision; choose a free one."
            )

    def _weld_root(self, plant, arm, base):
        """The frame to weld to the world so that the base frame is W: the base's own; when the
        model already welds the base to links above it, the body frame of the top of that chain
        of welds; None when the chain reaches the world (a URDF's own ``world`` link is Drake's).

        Raises:
            CellModelError: a joint that is not a weld joins the base to a link above it.
        """
        frame = base
        while True:
            above = [
                plant.get_joint(j) for j in plant.GetJointIndices(arm) if plant.get_joint(j).child_body().index() == frame.body().index()
            ]
            if not above:
                return frame
            joint = above[0]
            if joint.type_name() == "weld" and joint.parent_body().index() == plant.world_body().index():
                return None
                raise CellModelError(
                    f"{self.config.arm_model}: the base frame '{self.config.base_frame}' named in cell.yaml hangs from "
                    f"'{joint.parent_body().name()}' by the model's joint '{joint.name()}' ({joint.type_name()}); the toolkit welds the "
                    f"base to the world itself: name the model's root link as base_frame, or make that joint fixed."
                )
            frame = joint.parent_body().body_frame()
        return frame

    def _parse(self, parser, path: Path, fixed_joints: dict[str, float]) -> list:
        """Load ``path`` as Drake's parser takes it (:func:`planning.cell.model_files.prepared_model`:
        package URIs resolved, STL meshes as OBJ, ``fixed_joints`` fixed)."""
        from planning.cell.model_files import prepared_model

        _check_joint_limits_xml(path)
        loaded = prepared_model(path, self.config.package_map, fixed_joints, self.config.model_dir / ".cache" / "models")
        try:
            return parser.AddModels(str(loaded))
        except (RuntimeError, SystemExit) as exc:  # Drake's failed assertions raise SystemExit
            raise CellModelError(f"{path}: Drake could not load this model file: {exc}") from exc

    # ------------------------------------------------------------------ properties

    @property
    def num_joints(self) -> int:
        """Number of arm joints (from the model; 6 for this cell)."""
        return int(self.plant.num_positions())

    @property
    def home(self) -> np.ndarray:
        """Home configuration A (rad)."""
        return self.config.home.copy()

    @property
    def fingerprint(self) -> str:
        """The cell's fingerprint (:func:`planning.cell.fingerprint.cell_fingerprint`): what its test
        sets, regions, policies and records are bound to."""
        if self._fingerprint is None:
            self._fingerprint = cell_fingerprint(self.config)
        return self._fingerprint

    @property
    def edge_step(self) -> float:
        """Joint-space step (rad) between checks along edges."""
        return float(self._checker.edge_step_size())

    @property
    def inspector(self):
        """SceneGraph's inspector of the cell's geometry (shapes, frames, roles)."""
        return self._context.GetQueryObject().inspector()

    @property
    def meshcat(self) -> Meshcat | None:
        """The Meshcat instance this cell publishes to, if any."""
        return self._meshcat

    # ------------------------------------------------------------------ validation

    def check_configuration(self, q: ArrayLike, *, name: str = "q") -> np.ndarray:
        """Return ``q`` as a float array after checking it is a usable joint configuration.

        Raises:
            ConfigurationError: wrong length, a NaN or infinite entry, or a joint outside its
                position limits (rad).
        """
        arr = np.asarray(q, dtype=float)
        if arr.shape != self._lower_tol.shape:
            raise ConfigurationError(f"{name} must hold {len(self._lower_tol)} joint angles (rad), got shape {arr.shape}.")
        # One comparison pass on the hot path (NaN fails it too); diagnose only on failure.
        if (arr >= self._lower_tol).all() and (arr <= self._upper_tol).all():
            return arr
        if not np.all(np.isfinite(arr)):
            raise ConfigurationError(f"{name} must be finite, got {arr.tolist()}.")
        j = int(np.flatnonzero((arr < self._lower_tol) | (arr > self._upper_tol))[0])
        raise ConfigurationError(
            f"{name}[{j}] ({self.joint_names[j]}) = {arr[j]:.4f} rad is outside its limits "
            f"[{self.lower_limits[j]:.4f}, {self.upper_limits[j]:.4f}] rad."
        )

    def check_configurations(self, qs: Iterable[ArrayLike] | np.ndarray, *, name: str = "qs") -> np.ndarray:
        """Return ``qs`` as an ``(n, joints)`` float array after checking every row as
        :meth:`check_configuration` does (in one pass; the message names the first bad row).

        Raises:
            ConfigurationError: a row of the wrong length, with a NaN or infinite entry, or with a
                joint outside its position limits (rad).
        """
        rows = qs if isinstance(qs, np.ndarray) else list(qs)
        try:
            arr = np.asarray(rows, dtype=float)
        except ValueError:  # ragged rows
            arr = np.empty((0,))
        if arr.ndim == 2 and arr.shape[1] == len(self._lower_tol):
            if (arr >= self._lower_tol).all() and (arr <= self._upper_tol).all():
                return arr
        elif arr.size == 0 and len(rows) == 0:
            return np.empty((0, len(self._lower_tol)))
        for i, q in enumerate(rows):
            self.check_configuration(q, name=f"{name}[{i}]")
        raise AssertionError("a row failed the batch check but none alone")  # pragma: no cover

    def within_limits(self, q: np.ndarray) -> bool:
        """True if every joint of ``q`` (rad) lies within its position limits."""
        q = np.asarray(q, dtype=float)
        return bool((q >= self._lower_tol).all() and (q <= self._upper_tol).all())

    # ------------------------------------------------------------------ kinematics

    def tcp_pose(self, q: ArrayLike) -> RigidTransform:
        """Pose X_WT of the TCP frame in the world frame for configuration ``q`` (rad)."""
        q = self.check_configuration(q)
        with self._lock:
            self.plant.SetPositions(self._plant_context, q)
            return self.plant.CalcRelativeTransform(self._plant_context, self._world, self._tcp)

    def tcp_position(self, q: ArrayLike) -> np.ndarray:
        """Position of the TCP in W (m)."""
        return self.tcp_pose(q).translation()

    def tcp_jacobian(self, q: ArrayLike) -> np.ndarray:
        """The TCP position's Jacobian (3, n) at ``q``: d p_WT / d q (m/rad), in W."""
        q = self.check_configuration(q)
        with self._lock:
            self.plant.SetPositions(self._plant_context, q)
            return np.asarray(
                self.plant.CalcJacobianTranslationalVelocity(
                    self._plant_context, JacobianWrtVariable.kQDot, self._tcp, np.zeros(3), self._world, self._world
                )
            )

    def frame_pose(self, q: ArrayLike, frame_name: str) -> RigidTransform:
        """Pose X_WF of any named frame of the model (W, m)."""
        q = self.check_configuration(q)
        frame = self.plant.GetFrameByName(frame_name)
        with self._lock:
            self.plant.SetPositions(self._plant_context, q)
            return self.plant.CalcRelativeTransform(self._plant_context, self._world, frame)

    # ------------------------------------------------------------------ query state

    def move_query(self, move: Move, spots: Mapping[str, np.ndarray] | np.ndarray, *, margin: float = 0.0) -> CellQuery:
        """The :class:`CellQuery` of ``move`` with its spots drawn (by name, W, m; or an array in
        the order of ``move.spot_names``, as a task stores them): the object it carries attached
        to the tool by its grasp (named ``<object>(held)``), the objects standing on their
        spots, clearance ``margin`` (m)."""
        if not isinstance(spots, Mapping):
            spots = dict(zip(move.spot_names, np.asarray(spots, dtype=float).reshape(-1, 3)))
        objects = self.config.objects
        attached = objects[move.carried].held() if move.carried is not None else None
        fixed = tuple(objects[name].standing_at(spots[spot]) for name, spot in move.standing)
        return CellQuery(attached=attached, fixed=fixed, margin=margin)

    def _apply(self, query: CellQuery) -> None:
        """Make the checker's collision model hold ``query``'s objects and margin (the caller
        holds the lock). The geometry changes only when the objects differ from the ones it
        holds; this cache is not state a caller can see: every answer depends on ``query``."""
        if query is self._applied:
            return
        if not isinstance(query, CellQuery):
            raise TypeError(
                f"a collision query takes a CellQuery (e.g. task.query(cell) or planning.EMPTY_QUERY), got {type(query).__name__}."
            )
        if self._pinned is not None and query != self._pinned:
            raise RuntimeError(
                "a query with another state inside checker_for(...): the checker it handed out must keep "
                "its state; make the query outside the block."
            )
        have = self._applied
        if query.attached != have.attached or query.fixed != have.fixed:
            self._checker.RemoveAllAddedCollisionShapes(_OBJECT_GROUP)
            for fixed in query.fixed:
                self._checker.AddCollisionShapeToBody(_OBJECT_GROUP, self.plant.world_body(), fixed.shape.drake(), fixed.X_WO.transform())
            if query.attached is not None:
                held = query.attached
                self._checker.AddCollisionShapeToFrame(_OBJECT_GROUP, self._tcp, held.shape.drake(), held.X_TO.transform())
        if query.margin != have.margin:
            self._checker.SetPaddingAllRobotEnvironmentPairs(query.margin)
        if query.self_margin != have.self_margin:
            self._checker.SetPaddingAllRobotRobotPairs(query.self_margin)
        self._applied = query

    @contextmanager
    def checker_for(self, query: CellQuery) -> Iterator[SceneGraphCollisionChecker]:
        """The Drake collision checker holding ``query``'s objects and margin, for code that
        hands it to Drake (IRIS, a distance constraint). Use it only inside the block: the
        block holds the cell's lock (other threads wait), and a query of this cell with another
        state inside it is refused::

            with cell.checker_for(task.query(cell)) as checker:
                region = IrisZo(checker, ...)
        """
        with self._lock:
            self._apply(query)
            outer, self._pinned = self._pinned, query
            try:
                yield self._checker
            finally:
                self._pinned = outer

    # ------------------------------------------------------------------ collision
    #
    # Thread safety: every query below (and the kinematics above) holds the cell's lock while it
    # sets the shared plant context and the checker's objects and margin, so one cell may be
    # shared between threads (OMPL's PRM queries it from two): their queries run one at a time,
    # each with its own CellQuery. For parallel speed, use one cell per process.

    def in_collision(self, q: ArrayLike, query: CellQuery) -> bool:
        """True if configuration ``q`` (rad) touches or penetrates anything (self, environment,
        ``query``'s objects), or comes closer to the environment than ``query.margin`` or to
        its own links than ``query.self_margin``.

        Without a margin it uses SceneGraph's ``HasCollisions`` on this cell's own context, which
        carries the same geometry (query objects included) and filters as the collision
        checker; it is ~1.7x faster than the checker's distance-based test for one
        configuration. Batches, edges and queries with a margin go through the checker.
        """
        q = self.check_configuration(q)
        with self._lock:
            self._apply(query)
            if query.margin > 0.0 or query.self_margin > 0.0:
                return not self._checker.CheckConfigCollisionFree(q)
            self.plant.SetPositions(self._plant_context, q)
            return bool(self._context.GetQueryObject().HasCollisions())

    def in_collision_batch(self, qs: Iterable[ArrayLike], query: CellQuery, *, parallelize: bool = True) -> np.ndarray:
        """Collision flags (bool array) for many configurations; uses both cores when allowed."""
        configs = list(self.check_configurations(qs))
        with self._lock:
            self._apply(query)
            free = self._checker.CheckConfigsCollisionFree(configs, parallelize=parallelize)
        return ~np.asarray(free, dtype=bool)

    @contextmanager
    def _edge_step(self, resolution: float | None) -> Iterator[None]:
        """The checker's edge step is ``resolution`` (rad) within the block (unchanged for None),
        restored on exit: the one place that changes it (the caller holds the lock)."""
        if resolution is None:
            yield
            return
        if not (np.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be a positive joint-space step in rad, got {resolution!r}.")
        old = self._checker.edge_step_size()
        self._checker.set_edge_step_size(float(resolution))
        try:
            yield
        finally:
            self._checker.set_edge_step_size(old)

    def edge_collision_free(self, q1: ArrayLike, q2: ArrayLike, query: CellQuery, *, resolution: float | None = None) -> bool:
        """True if the straight joint-space edge q1 -> q2 is collision-free in ``query``.

        Checked at configurations at most ``resolution`` rad apart (L2 over the joints; default
        :attr:`edge_step`), both ends included.
        """
        a = self.check_configuration(q1, name="q1")
        b = self.check_configuration(q2, name="q2")
        with self._lock:
            self._apply(query)
            with self._edge_step(resolution):
                return bool(self._checker.CheckEdgeCollisionFree(a, b))

    def edges_collision_free(
        self,
        edges: Iterable[tuple[ArrayLike, ArrayLike]],
        query: CellQuery,
        *,
        resolution: float | None = None,
        parallelize: bool = True,
    ) -> np.ndarray:
        """Batch of :meth:`edge_collision_free` (bool array), parallel over edges when allowed
        (one edge: over its configurations)."""
        pairs = [
            (self.check_configuration(a, name=f"edges[{i}][0]"), self.check_configuration(b, name=f"edges[{i}][1]"))
            for i, (a, b) in enumerate(edges)
        ]
        with self._lock:
            self._apply(query)
            with self._edge_step(resolution):
                if len(pairs) == 1 and parallelize:
                    free = [self._checker.CheckEdgeCollisionFreeParallel(*pairs[0])]
                else:
                    free = self._checker.CheckEdgesCollisionFree(pairs, parallelize=parallelize)
        return np.asarray(free, dtype=bool)

    def path_collision_free(self, path: Sequence[ArrayLike] | np.ndarray, query: CellQuery, *, resolution: float | None = None) -> bool:
        """True if every edge of a piecewise-linear joint path is collision-free in ``query``."""
        pts = list(path)
        if len(pts) == 1:
            return not self.in_collision(pts[0], query)
        return bool(np.all(self.edges_collision_free(list(zip(pts[:-1], pts[1:])), query, resolution=resolution)))

    # ------------------------------------------------------------------ distances

    def robot_distances(self, q: ArrayLike, query: CellQuery, influence_distance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signed distances (m) of the body pairs (robot body, other body) within
        ``influence_distance`` (m) at ``q`` (rad), in ``query`` (its margin subtracted as padding:
        pass ``query.with_margin(0.0)`` for geometric distances): three arrays of the same
        length, the robot bodies' and the other bodies' Drake ``BodyIndex`` values (ints; the
        other is a robot body for a self pair, the world body for the scene and fixed objects)
        and the distances. A body pair may be listed once per pair of its geometries. ``q`` may
        lie outside the position limits (the geometry is defined there; a timed trajectory's fit
        can overshoot a limit, which its own check reports)."""
        q = np.asarray(q, dtype=float)
        if q.shape != self._lower_tol.shape or not np.all(np.isfinite(q)):
            raise ConfigurationError(f"q must hold {len(self._lower_tol)} finite joint angles (rad), got {q.tolist()}.")
        with self._lock:
            self._apply(query)
            c = self._checker.CalcRobotClearance(q, float(influence_distance))
        return np.array(list(map(int, c.robot_indices())), dtype=int), np.array(list(map(int, c.other_indices())), dtype=int), c.distances()

    def body_pair_names(self, robot_body: int, other_body: int, query: CellQuery, q: ArrayLike | None = None) -> tuple[str, str]:
        """The names of a pair of :meth:`robot_distances` (an attached object by its name; the
        world body, which holds ``query``'s fixed objects, by the name of the one nearest the
        robot body at ``q`` (rad), or by all their names joined with ``+`` when ``q`` is not
        given; ``"world"`` when it holds none)."""
        other = self._body_name(other_body, query, robot_side=False)
        if q is not None and int(other_body) == int(self._world_body_index) and len(query.fixed) > 1:
            other = self._nearest_fixed(np.asarray(q, dtype=float), int(robot_body), query) or other
        return (self._body_name(robot_body, query, robot_side=True), other)

    def _body_name(self, index, query: CellQuery, *, robot_side: bool) -> str:
        if robot_side and int(index) == int(self._tcp_body_index) and query.attached is not None:
            return query.attached.name
        if int(index) == int(self._world_body_index):
            return "+".join(obj.name for obj in query.fixed) or self.plant.world_body().name()
        return self.plant.get_body(type(self._world_body_index)(int(index))).name()

    def _nearest_fixed(self, q: np.ndarray, robot_body: int, query: CellQuery) -> str | None:
        """The name of ``query``'s fixed object nearest to the robot body at ``q`` (the checker
        reports them all as the world body); None when no distance between them is defined."""
        from pydrake.multibody.tree import BodyIndex

        with self._lock:
            self._apply(query)
            self.plant.SetPositions(self._plant_context, q)
            qo = self._context.GetQueryObject()
            inspector = qo.inspector()
            body = self.plant.get_body(BodyIndex(robot_body))
            mine = inspector.GetGeometries(self.plant.GetBodyFrameIdOrThrow(body.index()), Role.kProximity)
            best, name = np.inf, None
            for g in inspector.GetGeometries(inspector.world_frame_id(), Role.kProximity):
                at = inspector.GetPoseInFrame(g).translation()
                match = [o.name for o in query.fixed if np.allclose(o.X_WO.xyz, at, atol=1e-9)]
                for mg in mine if match else ():
                    try:
                        d = qo.ComputeSignedDistancePairClosestPoints(mg, g).distance
                    except RuntimeError:  # a shape pair Drake has no signed distance for
                        continue
                    if d < best:
                        best, name = d, match[0]
        return name

    def _pairs(self, q: np.ndarray, query: CellQuery, influence_distance: float) -> list[tuple[float, int, int]]:
        robot, other, dist = self.robot_distances(q, query, influence_distance)
        return [(float(d), int(r), int(o)) for r, o, d in zip(robot, other, dist)]

    def clearance(self, q: ArrayLike, query: CellQuery, *, influence_distance: float = 0.25) -> Clearance:
        """Minimum signed distance (m) between the arm (and an attached object) and everything
        else, in ``query`` (its margin is not subtracted: the distance is geometric).

        Only pairs closer than ``influence_distance`` (m) are examined; if none is, the result's
        distance is ``inf``. Collision-filtered pairs (adjacent links) are not counted.
        """
        d = float(influence_distance)
        if not (np.isfinite(d) and d > 0):
            raise ValueError(f"influence_distance must be a positive distance in m, got {influence_distance!r}.")
        q = self.check_configuration(q)
        pairs = self._pairs(q, query.with_margin(0.0), d)
        if not pairs:
            return Clearance(float("inf"), None, None)
        d, r, o = min(pairs)
        return Clearance(d, *self.body_pair_names(r, o, query, q))

    def clearance_batch(self, qs: Iterable[ArrayLike], query: CellQuery, *, influence_distance: float = 0.25) -> np.ndarray:
        """Minimum signed distance (m) for each configuration (``inf`` where nothing is near)."""
        d, geometric = float(influence_distance), query.with_margin(0.0)
        if not (np.isfinite(d) and d > 0):
            raise ValueError(f"influence_distance must be a positive distance in m, got {influence_distance!r}.")
        # Distances only: the pairs are not named (naming a task's obstacles costs a query each).
        return np.array([min((p[0] for p in self._pairs(self.check_configuration(q), geometric, d)), default=np.inf) for q in qs])

    def colliding_pairs(self, q: ArrayLike, query: CellQuery) -> list[tuple[str, str]]:
        """Body pairs (robot body, other body) in contact or penetration at ``q``, deepest first.

        Query objects are named by their ``name`` (the bobbin ``"bobbin"`` when resting and
        ``"bobbin(held)"`` when in the claw).
        """
        q = self.check_configuration(q)
        pairs = sorted(p for p in self._pairs(q, query.with_margin(0.0), 1e-9) if p[0] <= 0.0)
        seen: list[tuple[str, str]] = []
        for _, r, o in pairs:
            named = self.body_pair_names(r, o, query, q)
            if named not in seen:
                seen.append(named)
        return seen

    # ------------------------------------------------------------------ viewer

    def publish(self, q: ArrayLike, time: float = 0.0) -> None:
        """Draw the arm at ``q`` in Meshcat (requires ``meshcat=`` at construction).

        ``time`` (s) is the context time; while Meshcat is recording it is the frame's time.
        """
        if self._meshcat is None:
            raise RuntimeError("this Cell was built without meshcat=; pass a pydrake.geometry.Meshcat to draw.")
        q = self.check_configuration(q)
        with self._lock:
            self.plant.SetPositions(self._plant_context, q)
            root = self._context.model_context()
            root.SetTime(float(time))
            self._checker.model().ForcedPublish(root)
