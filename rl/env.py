"""Gymnasium environment of the textile cell for learning a joint-space planner (paper Sec. IV).

Observation (Eq. 11), 10 + n floats for an arm of n joints (16 for the 6-joint arm): TCP position
in W (3, m), joint angles (n, rad), pose offset to the goal S = [dx, dy, dz, d_alpha, d_beta,
d_gamma] (6; m, then rad: see :func:`planning.cell.poses.pose_offset`), done flag (1: 1.0 once the
TCP is within the success tolerances).

A move whose tasks carry their own objects (an imported problem set's scenario) appends the
scene's encoding, constant within an episode (:mod:`rl.scene`: each object's centre, rotation
and half extents); a move whose tasks carry none (the shipped cells') observes Eq. 11 alone.

Action (Eq. 13): joint increments, normalised to [-1, 1]^n and scaled by ``max_step``
(1.5 degrees a step by default); the result is clipped to the joint limits. Each step checks
the configuration it arrives at (at most 1.5 degrees per joint from the last one, a few cm of
TCP travel); a rolled-out path is re-checked densely, like every planner's, by
``plan-compare``.

Episode: starts at a task's start configuration (tasks from a seeded sampler, or a frozen test
set in order). It terminates on success (TCP within ``POSITION_TOLERANCE`` and
``ORIENTATION_TOLERANCE`` of the goal pose) or on collision, and is truncated after
``max_steps``. Only the shared :class:`~planning.cell.model.Cell` answers FK and collision.

Reward (dense; each term is a field of :class:`RewardWeights`):
    r = progress_route * (g_prev - g)           g: joint-space distance still to go along the
                                                   task's route (rad, :class:`JointRoute`)
      + progress_position * (d_prev - d)        d: TCP distance to the goal position (m)
      + progress_orientation * (a_prev - a)     a: rotation angle to the goal orientation (rad)
      - step_cost
      + success_bonus   on success
      - collision_penalty  on collision (the arm does not move into the colliding pose)
The progress terms are differences of a potential Phi = -(w_route g + w_pos d + w_rot a). With
discount gamma, shaping that provably keeps the optimal policies (Ng et al., 1999) is
gamma Phi(s') - Phi(s); ours, Phi(s') - Phi(s), adds (1 - gamma) Phi(s') a step, a small pull
towards states nearer the goal. The step cost rewards short paths.

Why a route term: in this cell the greedy Cartesian way is deceptive. From B to C it runs the
held bobbin into the tall obstacle, and from A to B the straight joint move hits the overhead
beam, so with the Cartesian terms alone DDPG learnt to back away from obstacles and never
reached a goal (1000-step episodes, ~290k steps, 0 successes). The route is the polyline
through the task's start, the IK of the segment's teach points (the spline baseline's knots,
:func:`planning.route.taught_route`) and the goal configuration; ``route="straight"`` uses the
straight joint move instead, which is the default for segment 3, whose straight move C -> A is
collision-free (60 of 60 test tasks checked). The route only shapes the reward: the observation
is Eq. 11's, and the shaping telescopes over an episode (its undiscounted sum is Phi(end) -
Phi(start)), so a policy that finds a shorter free way than the route collects as much of it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from planning.cell.model import Cell
from planning.cell.poses import pose_error, pose_offset
from planning.route import JointRoute, taught_route
from planning.tasks import ORIENTATION_TOLERANCE, POSITION_TOLERANCE, Task, TaskSampler, load_test_set, move_number
from rl.scene import SceneLayout

#: Largest joint increment per step (rad): 1.5 degrees, as in the paper.
MAX_JOINT_STEP = float(np.radians(1.5))
#: Default step limit (paper, Table 3).
MAX_STEPS = 1000


#: Route the reward's progress term follows, per segment (see the module docstring).
class TaskSource(str, enum.Enum):
    """Where an env's episodes take their tasks from (a ``str``: ``TaskSource.TEST == "test"``)."""

    SAMPLER = "sampler"  # the seeded training sampler, which never draws test-set tasks
    TEST = "test"  # the segment's frozen test set, in order, wrapping around


class RouteKind(str, enum.Enum):
    """The joint route of the reward's route term."""

    TAUGHT = "taught"  # start, IK of the segment's teach points, goal
    STRAIGHT = "straight"  # start, goal


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward's terms (see the module docstring)."""

    progress_route: float = 20.0  # per radian of joint-space progress along the route
    progress_position: float = 10.0  # per metre of progress
    progress_orientation: float = 2.0  # per radian of progress
    step_cost: float = 0.005  # small: a timed-out episode must cost less than a collision
    success_bonus: float = 10.0
    collision_penalty: float = 10.0


def compute_reward(
    w: RewardWeights,
    d_prev: float,
    d: float,
    a_prev: float,
    a: float,
    *,
    success: bool,
    collision: bool,
    g_prev: float = 0.0,
    g: float = 0.0,
) -> float:
    """The reward of one step from the distances before and after it.

    ``d``: TCP position error (m), ``a``: orientation error (rad), ``g``: distance to go along
    the route (rad); ``*_prev`` before the step.
    """
    r = w.progress_route * (g_prev - g) + w.progress_position * (d_prev - d) + w.progress_orientation * (a_prev - a) - w.step_cost
    if success:
        r += w.success_bonus
    if collision:
        r -= w.collision_penalty
    return float(r)


class CellEnv(gym.Env):
    """One segment of the pick-and-place cycle as a Gymnasium environment.

    Args:
        segment: 1, 2 or 3.
        cell: the shared cell (one is made if omitted).
        max_steps: truncation limit.
        max_step: largest joint increment per step (rad).
        task_source: a :class:`TaskSource` (or its value): "sampler" or "test".
        reward: reward weights.
        route: a :class:`RouteKind` (or its value), "taught" or "straight", for the reward's
            route term; default the move's ``reward_route`` (the textile cell: taught for
            segments 1 and 2, straight for 3). A taught route whose teach
            point has no IK solution in a task falls back to the straight one.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        segment: int = 2,
        *,
        cell: Cell | None = None,
        max_steps: int = MAX_STEPS,
        max_step: float = MAX_JOINT_STEP,
        task_source: TaskSource | str = TaskSource.SAMPLER,
        reward: RewardWeights | None = None,
        route: RouteKind | str | None = None,
    ) -> None:
        super().__init__()
        self.cell = cell if cell is not None else Cell()
        self.segment = self.cell.config.move(move_number(segment)).number  # UnknownMoveError lists the cell's moves
        try:
            source = TaskSource(task_source)
            route_kind = RouteKind(self.cell.config.move(self.segment).reward_route if route is None else route)
        except ValueError as exc:
            raise ValueError(
                f"{exc}: task_source must be one of {', '.join(k.value for k in TaskSource)}, "
                f"route one of {', '.join(k.value for k in RouteKind)}."
            ) from None
        if max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {max_steps}.")
        self.max_steps = int(max_steps)
        self.max_step = float(max_step)
        self.task_source = source
        self.weights = reward or RewardWeights()
        self.route_kind = route_kind
        self.route: JointRoute | None = None
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.cell.num_joints,), dtype=np.float32)
        #: The objects the observation encodes: those every task of a published move carries
        #: (its problems, the test set); none for a move whose tasks are drawn (the shipped cells').
        published_tasks = load_test_set(self.segment, cell=self.cell) if self.cell.config.move(self.segment).published else None
        self.scene = SceneLayout.of_tasks(published_tasks) if published_tasks else SceneLayout()
        scene_low, scene_high = self.scene.bounds()
        # TCP within 2 m of the base, joints within their limits, offsets within 4 m and pi rad.
        low = np.concatenate([[-2.0] * 3, self.cell.lower_limits, [-4.0] * 3, [-np.pi] * 3, [0.0], scene_low])
        high = np.concatenate([[2.0] * 3, self.cell.upper_limits, [4.0] * 3, [np.pi] * 3, [1.0], scene_high])
        self.observation_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self._sampler: TaskSampler | None = None
        self._test_tasks: list[Task] | None = published_tasks  # read once: the layout's tasks are the test set
        self._test_index = 0
        self._episode_draw_state: dict | None = None
        self._pending_draw_state: dict | None = None
        self.task: Task | None = None
        self.q = np.zeros(self.cell.num_joints)
        self._steps = 0

    # ------------------------------------------------------------------ helpers

    def _update_pose(self) -> None:
        """FK once per step: the TCP pose and its distances to the goal."""
        assert self.task is not None and self.route is not None, "reset() first"
        self._X = self.cell.tcp_pose(self.q)
        self._d, self._a = pose_error(self._X, self.task.goal_pose)
        self._g = self.route.distance_to_go(self.q)

    def _route_of(self, task: Task) -> JointRoute:
        if self.route_kind is RouteKind.TAUGHT:
            knots = taught_route(self.cell, task).knots
            if knots is not None:
                return JointRoute(knots)
        return JointRoute(np.array([task.start_q, task.goal_q]))

    def _observation(self, done: bool) -> np.ndarray:
        X = self._X
        assert self.task is not None, "reset() first"
        return np.concatenate(
            [X.translation(), self.q, pose_offset(X, self.task.goal_pose), [1.0 if done else 0.0], self._scene_features]
        ).astype(np.float32)

    def _next_task(self) -> Task:
        if self.task_source is TaskSource.TEST:
            if self._test_tasks is None:
                self._test_tasks = load_test_set(self.segment, cell=self.cell)
            task = self._test_tasks[self._test_index % len(self._test_tasks)]
            self._test_index += 1
            return task
        assert self._sampler is not None, "reset() makes the sampler"
        return self._sampler.sample(self.segment)

    def _draw_state(self) -> dict | None:
        if self._sampler is None:
            return None
        return {
            "rng": self._sampler.rng.bit_generator.state,
            "count": self._sampler.drawn,
            "test_index": self._test_index,
            "id_prefix": self._sampler.id_prefix,
        }

    def sampler_state(self) -> dict | None:
        """Where the task source stood when the current episode's task was drawn (the sampler's
        generator state, JSON-friendly, and the test-set position), for checkpoints: restored
        with :meth:`set_sampler_state`, the next :meth:`reset` draws that same task again."""
        return self._episode_draw_state

    def set_sampler_state(self, state: dict | None) -> None:
        """Restore :meth:`sampler_state`: the next :meth:`reset` (which may reseed) draws the
        task that was current when it was saved."""
        self._pending_draw_state = state

    def _restore_draw_state(self) -> None:
        state, self._pending_draw_state = self._pending_draw_state, None
        if state is None:
            return
        assert self._sampler is not None, "reset() makes the sampler"
        self._sampler.rng.bit_generator.state = state["rng"]
        self._sampler.drawn = int(state["count"])
        self._sampler.id_prefix = str(state.get("id_prefix", self._sampler.id_prefix))
        self._test_index = int(state.get("test_index", self._test_index))

    # ------------------------------------------------------------------ gymnasium API

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode. ``options={"task": Task}`` plays a given task."""
        super().reset(seed=seed)
        if self._sampler is None or seed is not None:
            self._sampler = TaskSampler(self.cell, int(self.np_random.integers(2**31)))
            if seed is not None:
                self._test_index = 0
        self._restore_draw_state()
        self._episode_draw_state = self._draw_state()
        self.task = options["task"] if options and "task" in options else self._next_task()
        self._query = self.task.query(self.cell)
        if self.task.segment != self.segment:
            raise ValueError(
                f"task {self.task.task_id} is of segment {int(self.task.segment)}, this env plays segment {int(self.segment)}."
            )
        self._scene_features = self.scene.encode(self.task)
        self.route = self._route_of(self.task)
        self.q = self.task.start_q.copy()
        self._steps = 0
        self._update_pose()
        success = self._d <= POSITION_TOLERANCE and self._a <= ORIENTATION_TOLERANCE
        return self._observation(success), self._info(success, False)

    def _info(self, success: bool, collision: bool) -> dict:
        return {
            "success": success,
            "collision": collision,
            "position_error": self._d,
            "orientation_error": self._a,
            "task_id": self.task.task_id if self.task is not None else "",
            "steps": self._steps,
        }

    def step(self, action):
        a = np.asarray(action, dtype=float)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must hold {self.cell.num_joints} joint increments in [-1, 1], got shape {a.shape}.")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a.tolist()}.")
        q_next = np.clip(self.q + np.clip(a, -1.0, 1.0) * self.max_step, self.cell.lower_limits, self.cell.upper_limits)
        self._steps += 1
        collision = self.cell.in_collision(q_next, self._query)
        d_prev, a_prev, g_prev = self._d, self._a, self._g
        if not collision:
            self.q = q_next
            self._update_pose()
        success = (not collision) and self._d <= POSITION_TOLERANCE and self._a <= ORIENTATION_TOLERANCE
        reward = compute_reward(
            self.weights, d_prev, self._d, a_prev, self._a, success=success, collision=collision, g_prev=g_prev, g=self._g
        )
        terminated = success or collision
        truncated = (not terminated) and self._steps >= self.max_steps
        return self._observation(success), reward, terminated, truncated, self._info(success, collision)


def register_envs() -> None:
    """Register ``Cell-Move{1,2,3}-v0``, the shipped default cell's three moves, with Gymnasium
    (idempotent); another cell's environment is ``CellEnv(segment=N, cell=Cell(folder))``."""
    for seg in (1, 2, 3):
        env_id = f"Cell-Move{seg}-v0"
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="rl.env:CellEnv", kwargs={"segment": seg}, max_episode_steps=None)


register_envs()
