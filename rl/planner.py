"""The learned planners in the comparison: deterministic rollouts of shipped policies.

``hm-ddpg`` and ``ddpg`` read ``models/policies/<policy>-segment<N>.pt`` (+ ``.json``). When the
file for the segment is absent the planner says so (the harness lists it as not run) rather
than producing a row.
"""

from __future__ import annotations

import time
from pathlib import Path

from planning.cell import TextileCell
from planning.cell_config import DEFAULT_MODEL_DIR
from planning.planners.base import Planner, PlannerUnavailable, PlanResult
from planning.tasks import Segment, Task

POLICY_DIR = DEFAULT_MODEL_DIR / "policies"


def policy_path(policy: str, segment: int | Segment, directory: Path | None = None) -> Path:
    """Where the shipped policy ``policy`` for ``segment`` lives (the ``.pt`` file)."""
    return (directory or POLICY_DIR) / f"{policy}-segment{int(Segment.parse(segment))}.pt"


class PolicyPlanner(Planner):
    """Plans by rolling out a trained policy from the task's start (no search, no IK).

    Options: ``policy`` (file prefix, e.g. "hm-ddpg"), ``directory`` (default
    ``models/policies``), ``max_steps`` (rollout limit, default 1000).
    """

    uses_task_goal = False  # the rollout steers to the goal pose; it needs no IK

    def __init__(self, cell: TextileCell, policy: str = "hm-ddpg", directory: str | None = None, max_steps: int = 1000) -> None:
        super().__init__(cell, policy=policy, max_steps=max_steps)
        self.policy_name = policy
        self.directory = Path(directory) if directory else None
        self.max_steps = max_steps
        self._nets: dict[int, object] = {}
        self._envs: dict[int, object] = {}

    def prepare(self, segment: int | Segment) -> None:
        from rl.env import TextileCellEnv
        from rl.policy import PolicyFileError, load_policy

        seg = int(Segment.parse(segment))
        path = policy_path(self.policy_name, seg, self.directory)
        if not path.is_file():
            raise PlannerUnavailable(
                f"no trained policy at {path}; train one with `rl-train --segment {seg} --algo {self.policy_name}` "
                f"and export it there"
            )
        try:
            self._nets[seg] = load_policy(path)
        except PolicyFileError as exc:
            raise PlannerUnavailable(str(exc)) from exc
        # The straight route: the rollout needs no reward, and a taught route's IK would count
        # as planning time of a planner that uses no IK.
        self._envs[seg] = TextileCellEnv(seg, cell=self.cell, max_steps=self.max_steps, route="straight")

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
        import numpy as np

        result.path = np.array(ep.path)
        return result
