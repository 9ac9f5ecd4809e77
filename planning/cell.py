"""The textile cell as one Drake model: forward kinematics, collision and clearance queries.

Every part of the toolkit (tasks, IK, planners, the RL environment, metrics, the viewer) asks
the same :class:`TextileCell`; there is no second kinematic or collision model anywhere.

Frames: W is the world frame, which is the arm's DH base frame (z up). The TCP frame T sits at
the claw tip with z pointing out of the tool. Units: metres, radians, seconds.
"""

from __future__ import annotations

import enum
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator, Sequence

import numpy as np
from pydrake.geometry import Cylinder, Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker

from planning.cell_config import CellConfig, load_cell_config
from planning.errors import CellModelError, ConfigurationError

#: Default joint-space step (rad, L2 norm over the six joints) between collision checks along
#: an edge. At the arm's full reach (~1 m lever) that is at most ~2 cm of TCP travel.
DEFAULT_EDGE_STEP = 0.02

#: Name of the collision group that holds the bobbin's shape.
_BOBBIN_GROUP = "bobbin"

#: Body names under which the bobbin's shape is reported in body pairs.
BOBBIN_RESTING = "bobbin"
BOBBIN_HELD = "bobbin(held)"


class BobbinMode(enum.Enum):
    """Where the bobbin is, for collision checking."""

    ABSENT = "absent"
    RESTING = "resting"  # standing on a surface at a given base centre (an obstacle)
    HELD = "held"  # in the claw: it moves with the TCP and is collision-checked with the arm


@dataclass(frozen=True)
class BobbinState:
    """The bobbin's placement. ``base_center`` (W, m) is set only when RESTING."""

    mode: BobbinMode
    base_center: np.ndarray | None = None


def _same_bobbin(a: BobbinState, b: BobbinState) -> bool:
    if a.mode is not b.mode:
        return False
    if a.mode is not BobbinMode.RESTING:
        return True
    return bool(np.array_equal(np.asarray(a.base_center, dtype=float), np.asarray(b.base_center, dtype=float)))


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
                raise CellModelError(f"{path}: joint {joint.get('name')!r} has velocity limit {v}; "
                                     f"every joint needs a positive, finite velocity limit (rad/s).")
        for lo, hi in pairs:
            if lo is None or hi is None:
                continue
            try:
                lo_f, hi_f = float(lo), float(hi)
            except ValueError:
                raise CellModelError(f"{path}: joint {joint.get('name')!r} has non-numeric limits lower={lo!r} upper={hi!r}.") from None
            if not lo_f <= hi_f:
                raise CellModelError(f"{path}: joint {joint.get('name')!r} has lower limit {lo_f} > upper limit {hi_f}; "
                                     f"swap them (rad).")


class TextileCell:
    """The cell: a UR5-kinematics arm with a claw, the table, obstacles, platform, beam and person.

    Loads ``models/`` once. Collision queries use Drake's ``SceneGraphCollisionChecker`` over the
    whole plant. Its two pieces of query state are explicit and scoped: the bobbin
    (:meth:`holding`, absent outside it) and the environment margin (:meth:`margin`, 0 outside
    it); both restore the previous value on exit.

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
        builder = RobotDiagramBuilder(time_step=0.0)
        parser = builder.parser()
        arm = self._parse(parser, self.config.arm_model)[0]
        self._parse(parser, self.config.environment_model)
        plant = builder.plant()
        try:
            base = plant.GetFrameByName(self.config.base_frame, arm)
            plant.GetFrameByName(self.config.tcp_frame, arm)
        except RuntimeError as exc:
            raise CellModelError(
                f"{self.config.arm_model}: frames '{self.config.base_frame}' and '{self.config.tcp_frame}' "
                f"named in cell.yaml must exist in the arm model ({exc})."
            ) from exc
        plant.WeldFrames(plant.world_frame(), base)
        plant.Finalize()
        n = plant.num_positions()
        for key, values in (("home_deg", self.config.home), ("acceleration_limits", self.config.acceleration_limits),
                            ("jerk_limits", self.config.jerk_limits)):
            if len(values) != n:
                raise CellModelError(f"{self.config.model_dir / 'cell.yaml'}: '{key}' must be a list of {n} numbers, one per "
                                     f"joint of {self.config.arm_model.name} ({n} joints), got {len(values)}.")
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
        self._margin = 0.0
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
        self._bobbin = self._bobbin_applied = BobbinState(BobbinMode.ABSENT)
        self._validate_model()

    def _validate_model(self) -> None:
        """Limits and home pose that Drake would accept but the toolkit cannot work with."""
        path = self.config.arm_model
        for name, lim in (("velocity", self.velocity_limits), ("acceleration", self.acceleration_limits), ("jerk", self.jerk_limits)):
            bad = np.flatnonzero(~(np.isfinite(lim) & (lim > 0)))
            if bad.size:
                j = int(bad[0])
                where = path if name == "velocity" else self.config.model_dir / "cell.yaml"
                raise CellModelError(f"{where}: joint {self.joint_names[j]} has {name} limit {float(lim[j])}; "
                                     f"every joint needs a positive, finite {name} limit.")
        try:
            self.check_configuration(self.config.home, name="home_deg")
        except ConfigurationError as exc:
            raise CellModelError(f"{self.config.model_dir / 'cell.yaml'}: the home pose is unusable: {exc}") from None
        self.plant.SetPositions(self._plant_context, self.config.home)
        if self._context.GetQueryObject().HasCollisions():
            raise CellModelError(f"{self.config.model_dir / 'cell.yaml'}: the home pose home_deg "
                                 f"{np.degrees(self.config.home).round(2).tolist()} deg is in collision; choose a free one.")

    @staticmethod
    def _parse(parser, path: Path) -> list:
        _check_joint_limits_xml(path)
        try:
            return parser.AddModels(str(path))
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
    def checker(self) -> SceneGraphCollisionChecker:
        """The Drake collision checker (for planners that talk to it directly), its collision
        model carrying the bobbin of :attr:`bobbin` and the padding of :meth:`margin`: use it
        inside the :meth:`holding` block of the task it plans."""
        self._sync_bobbin()
        return self._checker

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

    def check_configuration(self, q: Sequence[float], *, name: str = "q") -> np.ndarray:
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

    def within_limits(self, q: np.ndarray) -> bool:
        """True if every joint of ``q`` (rad) lies within its position limits."""
        q = np.asarray(q, dtype=float)
        return bool((q >= self._lower_tol).all() and (q <= self._upper_tol).all())

    # ------------------------------------------------------------------ kinematics

    def tcp_pose(self, q: Sequence[float]) -> RigidTransform:
        """Pose X_WT of the TCP frame in the world frame for configuration ``q`` (rad)."""
        q = self.check_configuration(q)
        self.plant.SetPositions(self._plant_context, q)
        return self.plant.CalcRelativeTransform(self._plant_context, self._world, self._tcp)

    def tcp_position(self, q: Sequence[float]) -> np.ndarray:
        """Position of the TCP in W (m)."""
        return self.tcp_pose(q).translation()

    def frame_pose(self, q: Sequence[float], frame_name: str) -> RigidTransform:
        """Pose X_WF of any named frame of the model (W, m)."""
        q = self.check_configuration(q)
        self.plant.SetPositions(self._plant_context, q)
        return self.plant.CalcRelativeTransform(self._plant_context, self._world, self.plant.GetFrameByName(frame_name))

    # ------------------------------------------------------------------ bobbin

    @property
    def bobbin(self) -> BobbinState:
        """The bobbin placement the collision queries use now: ABSENT outside :meth:`holding`."""
        return self._bobbin

    @contextmanager
    def holding(self, state: BobbinState) -> Iterator[None]:
        """Within the block, every collision and clearance query of this cell (and the checker
        :attr:`checker` returns) sees the bobbin as ``state`` says (a task's ``task.bobbin``):
        absent, resting at its base centre (an obstacle), or held in the claw. The previous
        state is restored on exit, also on an exception; blocks nest. This is the only way to
        change the bobbin, so no query depends on a state another caller left behind::

            with cell.holding(task.bobbin):
                free = cell.edge_collision_free(task.start_q, task.goal_q)

        Raises:
            ValueError: a RESTING state without 3 finite base-centre coordinates (W, m).
        """
        if not isinstance(state, BobbinState):
            raise TypeError(f"holding() takes a BobbinState (e.g. task.bobbin), got {type(state).__name__}.")
        if state.mode is BobbinMode.RESTING:
            c = np.asarray(state.base_center, dtype=float) if state.base_center is not None else None
            if c is None or c.shape != (3,) or not np.all(np.isfinite(c)):
                raise ValueError(f"a resting bobbin needs base_center = 3 finite coordinates in W (m), got {state.base_center!r}.")
        old = self._bobbin
        self._bobbin = state
        try:
            yield
        finally:
            self._bobbin = old

    def _sync_bobbin(self) -> None:
        """Make the checker's collision model carry the bobbin of :attr:`bobbin` (lazily: its
        geometry changes only when a query needs another state than the one it holds)."""
        want, have = self._bobbin, self._bobbin_applied
        if want is have or _same_bobbin(want, have):
            self._bobbin_applied = want
            return
        self._checker.RemoveAllAddedCollisionShapes(_BOBBIN_GROUP)
        spec = self.config.bobbin
        if want.mode is BobbinMode.RESTING:
            c = np.asarray(want.base_center, dtype=float)
            self._checker.AddCollisionShapeToBody(_BOBBIN_GROUP, self.plant.world_body(), Cylinder(spec.radius, spec.height),
                                                  RigidTransform(c + [0.0, 0.0, spec.height / 2]))
        elif want.mode is BobbinMode.HELD:
            # In the claw: T's z points out of the tool, the bobbin's top is grip_depth behind
            # the tip; it moves with the TCP and is checked against the environment and the
            # arm, only the claw (whose fingers grip the bore) exempt.
            X_TG = RigidTransform([0.0, 0.0, spec.height / 2 - spec.grip_depth])
            self._checker.AddCollisionShapeToFrame(_BOBBIN_GROUP, self._tcp, Cylinder(spec.radius, spec.height), X_TG)
        self._bobbin_applied = want

    def held_bobbin_pose(self, q: Sequence[float]) -> RigidTransform:
        """Pose of the held bobbin's centre (W) for configuration ``q``."""
        spec = self.config.bobbin
        return self.tcp_pose(q) @ RigidTransform([0.0, 0.0, spec.height / 2 - spec.grip_depth])

    # ------------------------------------------------------------------ collision

    def in_collision(self, q: Sequence[float]) -> bool:
        """True if configuration ``q`` (rad) touches or penetrates anything (self or environment),
        or, inside :meth:`margin`, comes closer to the environment than the margin.

        Without a margin it uses SceneGraph's ``HasCollisions`` on this cell's own context, which
        carries the same geometry (bobbin included) and filters as the collision checker; it is
        ~1.7x faster than the checker's distance-based test for one configuration. Batches,
        edges and queries with a margin go through the checker.
        """
        q = self.check_configuration(q)
        self._sync_bobbin()
        if self._margin > 0.0:
            return not self._checker.CheckConfigCollisionFree(q)
        self.plant.SetPositions(self._plant_context, q)
        return bool(self._context.GetQueryObject().HasCollisions())

    @property
    def current_margin(self) -> float:
        """The clearance (m) the collision queries demand from the environment now (0 outside
        :meth:`margin`)."""
        return self._margin

    @contextmanager
    def margin(self, distance: float) -> Iterator[None]:
        """Within the block, the arm (and a held bobbin) collides with the environment (table,
        obstacles, platform, beam, person, a resting bobbin) when closer than ``distance`` (m);
        self-collision is unchanged. Every query of this cell uses it (:meth:`in_collision`,
        batches, edges, paths); the previous margin is restored on exit, also on an exception.

        Raises:
            ValueError: ``distance`` is negative or not finite.
        """
        d = float(distance)
        if not (np.isfinite(d) and d >= 0.0):
            raise ValueError(f"margin must be a non-negative distance in m, got {distance!r}.")
        old = self._margin
        self._checker.SetPaddingAllRobotEnvironmentPairs(d)
        self._margin = d
        try:
            yield
        finally:
            self._checker.SetPaddingAllRobotEnvironmentPairs(old)
            self._margin = old

    def in_collision_batch(self, qs: Iterable[Sequence[float]], *, parallelize: bool = True) -> np.ndarray:
        """Collision flags (bool array) for many configurations; uses both cores when allowed."""
        configs = [self.check_configuration(q, name=f"qs[{i}]") for i, q in enumerate(qs)]
        self._sync_bobbin()
        free = self._checker.CheckConfigsCollisionFree(configs, parallelize=parallelize)
        return ~np.asarray(free, dtype=bool)

    @contextmanager
    def _edge_step(self, resolution: float | None) -> Iterator[None]:
        """The checker's edge step is ``resolution`` (rad) within the block (unchanged for None),
        restored on exit: the one place that changes it."""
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

    def edge_collision_free(self, q1: Sequence[float], q2: Sequence[float], *, resolution: float | None = None) -> bool:
        """True if the straight joint-space edge q1 -> q2 is collision-free.

        Checked at configurations at most ``resolution`` rad apart (L2 over the joints; default
        :attr:`edge_step`), both ends included.
        """
        a = self.check_configuration(q1, name="q1")
        b = self.check_configuration(q2, name="q2")
        self._sync_bobbin()
        with self._edge_step(resolution):
            return bool(self._checker.CheckEdgeCollisionFree(a, b))

    def edges_collision_free(
        self, edges: Iterable[tuple[Sequence[float], Sequence[float]]], *, resolution: float | None = None, parallelize: bool = True
    ) -> np.ndarray:
        """Batch of :meth:`edge_collision_free` (bool array), parallel over edges when allowed."""
        pairs = [(self.check_configuration(a, name=f"edges[{i}][0]"), self.check_configuration(b, name=f"edges[{i}][1]")) for i, (a, b) in enumerate(edges)]
        self._sync_bobbin()
        with self._edge_step(resolution):
            free = self._checker.CheckEdgesCollisionFree(pairs, parallelize=parallelize)
        return np.asarray(free, dtype=bool)

    def path_collision_free(self, path: Sequence[Sequence[float]], *, resolution: float | None = None) -> bool:
        """True if every edge of a piecewise-linear joint path is collision-free."""
        pts = list(path)
        if len(pts) == 1:
            return not self.in_collision(pts[0])
        return bool(np.all(self.edges_collision_free(list(zip(pts[:-1], pts[1:])), resolution=resolution)))

    # ------------------------------------------------------------------ distances

    def _body_name(self, index, *, robot_side: bool) -> str:
        if robot_side and index == self._tcp_body_index and self._bobbin_applied.mode is BobbinMode.HELD:
            return BOBBIN_HELD
        if index == self._world_body_index:
            return BOBBIN_RESTING
        return self.plant.get_body(index).name()

    def _pairs(self, q: np.ndarray, influence_distance: float) -> list[tuple[float, str, str]]:
        self._sync_bobbin()
        clearance = self._checker.CalcRobotClearance(q, influence_distance)
        return [
            (float(d), self._body_name(r, robot_side=True), self._body_name(o, robot_side=False))
            for r, o, d in zip(clearance.robot_indices(), clearance.other_indices(), clearance.distances())
        ]

    def clearance(self, q: Sequence[float], *, influence_distance: float = 0.25) -> Clearance:
        """Minimum signed distance (m) between the arm (and a held bobbin) and everything else.

        Only pairs closer than ``influence_distance`` (m) are examined; if none is, the result's
        distance is ``inf``. Collision-filtered pairs (adjacent links) are not counted.
        """
        d = float(influence_distance)
        if not (np.isfinite(d) and d > 0):
            raise ValueError(f"influence_distance must be a positive distance in m, got {influence_distance!r}.")
        pairs = self._pairs(self.check_configuration(q), d)
        if not pairs:
            return Clearance(float("inf"), None, None)
        d, a, b = min(pairs)
        return Clearance(d, a, b)

    def clearance_batch(self, qs: Iterable[Sequence[float]], *, influence_distance: float = 0.25) -> np.ndarray:
        """Minimum signed distance (m) for each configuration (``inf`` where nothing is near)."""
        return np.array([self.clearance(q, influence_distance=influence_distance).distance for q in qs])

    def colliding_pairs(self, q: Sequence[float]) -> list[tuple[str, str]]:
        """Body pairs (robot body, other body) in contact or penetration at ``q``, deepest first.

        The bobbin is named ``"bobbin"`` when resting and ``"bobbin(held)"`` when in the claw.
        """
        pairs = sorted(p for p in self._pairs(self.check_configuration(q), 1e-9) if p[0] <= 0.0)
        seen: list[tuple[str, str]] = []
        for _, a, b in pairs:
            if (a, b) not in seen:
                seen.append((a, b))
        return seen

    # ------------------------------------------------------------------ viewer

    def publish(self, q: Sequence[float], time: float = 0.0) -> None:
        """Draw the arm at ``q`` in Meshcat (requires ``meshcat=`` at construction).

        ``time`` (s) is the context time; while Meshcat is recording it is the frame's time.
        """
        if self._meshcat is None:
            raise RuntimeError("this TextileCell was built without meshcat=; pass a pydrake.geometry.Meshcat to draw.")
        self.plant.SetPositions(self._plant_context, self.check_configuration(q))
        root = self._context.model_context()
        root.SetTime(float(time))
        self._checker.model().ForcedPublish(root)
