"""The learned planners in the comparison: deterministic rollouts of shipped policies.

``hm-ddpg`` and ``ddpg`` read ``models/policies/<policy>-segment<N>.pt`` (+ ``.json``). When the
file for the segment is absent the planner says so (the harness lists it as not run) rather
than producing a row.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from planning.cell.fingerprint import StaleArtifactError
from planning.cell.model import Cell
from planning.planners.base import Planner, PlannerOptions, PlannerUnavailable, PlanResult, count
from planning.tasks import Task
from rl.policy_files import POLICY_FOLDER, check_policy_cell, policy_path

if TYPE_CHECKING:  # loaded when a rollout needs them (torch)
    from rl.env import CellEnv
    from rl.policy import PolicyNet

#: The ``rl-train`` settings every shipped policy was trained with (docs/decisions/gamma.md):
#: the paper's defaults (gamma 0.99, 1000 steps) did not learn these moves.
SHIPPED_TRAINING_SETTINGS = "--gamma 0.9 --max-steps 400"
#: A rollout's step limit when neither the options nor the policy's provenance give one (the paper's).
DEFAULT_ROLLOUT_STEPS = 1000


@dataclass(frozen=True)
class PolicyOptions(PlannerOptions):
    """Options of a policy rollout.

    Attributes:
        policy: the policy file's prefix (``<policy>-segment<N>.pt``), e.g. "hm-ddpg".
        directory: the folder of the policy files; the cell's own (``<its model folder>/policies``) when None.
        max_steps: the rollout's step limit; None: the limit the policy was trained with (its
            provenance's ``max_steps``; :data:`DEFAULT_ROLLOUT_STEPS` when it records none).
    """

    policy: str = "hm-ddpg"
    directory: str | None = None
    max_steps: int | None = count(None, least=1, optional=True)

    def __post_init__(self) -> None:
        if not isinstance(self.policy, str) or not self.policy:
            raise ValueError(f"policy must be a policy file prefix such as 'hm-ddpg', got {self.policy!r}.")
        super().__post_init__()


class PolicyPlanner(Planner):
    """Plans by rolling out a trained policy from the task's start (no search, no IK; options
    :class:`PolicyOptions`)."""

    uses_task_goal = False  # the rollout steers to the goal pose; it needs no IK
    options_class = PolicyOptions
    options: PolicyOptions

    def __init__(self, cell: Cell, **options) -> None:
        super().__init__(cell, **options)
        self._nets: dict[int, PolicyNet] = {}
        self._envs: dict[int, CellEnv] = {}

    def prepare(self, segment: int) -> None:
        from rl.env import CellEnv
        from rl.policy import PolicyFileError, load_policy

        seg = self.cell.config.move(int(segment)).number
        o = self.options
        models = self.cell.config.model_dir
        path = policy_path(o.policy, seg, Path(o.directory) if o.directory else models / POLICY_FOLDER)
        if not path.is_file():
            raise PlannerUnavailable(
                f"no trained policy at {path}; train one with `rl-train --models {models} --segment {seg} --algo {o.policy} "
                f"{SHIPPED_TRAINING_SETTINGS} --export {path.with_suffix('')}` (the settings the shipped policies were trained with)"
            )
        try:
            net = load_policy(path)
            check_policy_cell(net, path, self.cell, seg, o.policy)
        except (PolicyFileError, StaleArtifactError) as exc:
            raise PlannerUnavailable(f"policy made for another cell: {exc}" if isinstance(exc, StaleArtifactError) else str(exc)) from exc
        # The straight route: the rollout needs no reward, and a taught route's IK would count
        # as planning time of a planner that uses no IK.
        trained = net.meta.get("provenance", {}).get("max_steps")
        steps = o.max_steps if o.max_steps is not None else int(trained) if trained else DEFAULT_ROLLOUT_STEPS
        env = CellEnv(seg, cell=self.cell, max_steps=steps, route="straight")
        obs, act = int(np.prod(env.observation_space.shape or (0,))), int(np.prod(env.action_space.shape or (0,)))
        if (net.obs_dim, net.action_dim) != (obs, act):
            raise PlannerUnavailable(
                f"{path}: the policy takes {net.obs_dim} observations and gives {net.action_dim} actions; this cell's "
                f"environment has {obs} and {act} ({self.cell.num_joints} joints): train one for it with "
                f"`rl-train --models {self.cell.config.model_dir} --segment {seg} --algo {o.policy} {SHIPPED_TRAINING_SETTINGS}`"
            )
        self._nets[seg], self._envs[seg] = net, env

    def rollout(self, task: Task):
        """The policy's deterministic rollout from ``task``'s start: an
        :class:`rl.evaluation.EpisodeResult` with its configurations (rad) in ``path`` (the
        last one is where it collided or stopped), and the seconds it took."""
        from rl.evaluation import run_episode

        seg = int(task.segment)
        if seg not in self._nets:
            self.prepare(seg)
        t0 = time.perf_counter()
        ep = run_episode(self._envs[seg], self._nets[seg], task, keep_path=True)
        return ep, time.perf_counter() - t0

    def plan(self, task: Task, *, seed: int, time_limit: float, simplify: bool) -> PlanResult:
        ep, elapsed = self.rollout(task)
        result = PlanResult(path=None, planning_time=elapsed, ik_calls=0, collision_checks=ep.steps)
        if not ep.success:
            what = "collided" if ep.collision else "did not reach the goal"
            result.message = f"policy rollout {what} after {ep.steps} steps"
            result.failure_kind = "rollout_collision" if ep.collision else "rollout_stalled"
            return result
        result.path = np.array(ep.path)
        return result
