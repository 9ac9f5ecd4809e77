"""Learned planners combined with classical ones: ``hm-ddpg+rrtconnect`` and ``kto@hm-ddpg``.

``hm-ddpg+rrtconnect`` (:class:`PolicyThenPlanner`):
The policy's rollout is tried first. Where it collides or stalls, the last configuration of
the rollout that keeps the fallback planner's margin from the environment becomes the start of
a classical plan (RRT-Connect by default) to the task's goal configuration, and the two are
joined: the rollout up to there, then the classical path. The result says whether the
fallback ran (``PlanResult.fallback``; the comparison table counts it). The joined path goes
through the same pipeline as every other planner's (raw check, shortcut, timing).

``kto@hm-ddpg`` (:class:`KtoFromPolicy`): the rollout's path as the initial guess of Drake's
kinematic trajectory optimisation.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from planning.cell.model import Cell
from planning.planners.base import Planner, PlanResult, count
from planning.planners.kto import KtoOptions, KtoPlanner
from planning.planners.ompl import OmplOptions, OmplPlanner
from planning.planners.registry import SEARCH_BUDGET
from planning.tasks import Task
from rl.planner import PolicyOptions, PolicyPlanner


def free_prefix(cell: Cell, task: Task, path: np.ndarray) -> int:
    """How many configurations of ``path`` (rad), from its start, the rollout reaches along
    collision-free edges (cell's edge step, the task's query): ``len(path)`` if all."""
    free = np.concatenate([[True], cell.edges_collision_free(list(zip(path[:-1], path[1:])), task.query(cell))])
    return len(path) if free.all() else int(np.argmin(free))


@dataclass(frozen=True)
class PolicyThenPlannerOptions(PolicyOptions):
    """Options of :class:`PolicyThenPlanner`: the rollout's (:class:`rl.planner.PolicyOptions`),
    and the fallback's: ``fallback``, an OMPL algorithm; ``max_checks``, its collision-check
    budget (the ``rrtconnect`` row's, so the fallback is as strong as the classical planner). The
    fallback keeps the cell's planning margin."""

    fallback: str = "rrtconnect"
    max_checks: int = count(SEARCH_BUDGET, least=1)

    def __post_init__(self) -> None:
        super().__post_init__()
        OmplOptions(algorithm=self.fallback, max_checks=self.max_checks)  # the fallback's checks


class PolicyThenPlanner(Planner):
    """Rollout of ``policy``; on failure, OMPL's ``fallback`` from the rollout's last safe
    configuration (options :class:`PolicyThenPlannerOptions`)."""

    options_class = PolicyThenPlannerOptions
    options: PolicyThenPlannerOptions

    def __init__(self, cell: Cell, **options) -> None:
        super().__init__(cell, **options)
        o = self.options
        self.policy = PolicyPlanner(cell, policy=o.policy, directory=o.directory, max_steps=o.max_steps)
        self.fallback = OmplPlanner(cell, algorithm=o.fallback, max_checks=o.max_checks)
        self.fallback.name = o.fallback

    def prepare(self, segment: int) -> None:
        self.policy.prepare(segment)

    def _last_safe(self, task: Task, path: np.ndarray) -> int:
        """Index of the last configuration of the rollout from which the rollout so far is
        collision-free and that keeps the fallback's margin (the start is always usable)."""
        cell = self.cell
        first_bad = free_prefix(cell, task, path)
        query = self.fallback.planning_query(task, self.fallback.margin)
        for k in range(first_bad - 1, 0, -1):
            if not cell.in_collision(path[k], query):
                return k
        return 0

    def plan(self, task: Task, *, seed: int, time_limit: float, simplify: bool) -> PlanResult:
        ep, rollout_time = self.policy.rollout(task)
        path = np.array(ep.path)
        if ep.success:
            return PlanResult(path=path, planning_time=rollout_time, collision_checks=ep.steps, fallback=False)
        t0 = time.perf_counter()
        k = self._last_safe(task, path)
        rest = self.fallback.plan(
            dataclasses.replace(task, start_q=path[k].copy()), seed=seed, time_limit=max(time_limit - rollout_time, 1e-3), simplify=simplify
        )
        planning_time = rollout_time + (time.perf_counter() - t0)
        what = "collided" if ep.collision else "stalled"
        result = PlanResult(
            path=None,
            planning_time=planning_time,
            ik_calls=rest.ik_calls,
            collision_checks=ep.steps + rest.collision_checks,
            stopped_by=rest.stopped_by,
            fallback=True,
            extra={"rollout_steps_kept": k},
        )
        if not rest.found:
            result.message = f"policy rollout {what} after {ep.steps} steps; {self.fallback.name} from step {k}: {rest.message}"
            result.failure_kind = rest.failure_kind or "no_path"
            return result
        assert rest.path is not None  # found
        result.path = np.vstack([path[: k + 1], rest.path[1:]])
        result.message = f"policy rollout {what} after {ep.steps} steps; {self.fallback.name} from step {k}"
        return result


@dataclass(frozen=True)
class KtoFromPolicyOptions(KtoOptions):
    """Options of :class:`KtoFromPolicy`: :class:`planning.planners.kto.KtoOptions` and the
    rollout's ``policy``, ``directory`` and ``max_steps`` (:class:`rl.planner.PolicyOptions`)."""

    policy: str = "hm-ddpg"
    directory: str | None = None
    max_steps: int | None = count(None, least=1, optional=True)

    def __post_init__(self) -> None:
        super().__post_init__()
        PolicyOptions(policy=self.policy, directory=self.directory, max_steps=self.max_steps)  # its policy check


class KtoFromPolicy(KtoPlanner):
    """``kto@hm-ddpg``: Drake's kinematic trajectory optimisation (:mod:`planning.planners.kto`)
    started from the policy's rollout instead of the taught route: the whole rollout when it
    reached the goal, else its collision-free part followed by the straight joint path to the
    goal. The rollout's time is part of the planning time.

    Options (:class:`KtoFromPolicyOptions`): the optimisation's, and the rollout's.
    """

    options_class = KtoFromPolicyOptions
    options: KtoFromPolicyOptions

    def __init__(self, cell: Cell, **options) -> None:
        super().__init__(cell, **options)
        o = self.options
        self.policy = PolicyPlanner(cell, policy=o.policy, directory=o.directory, max_steps=o.max_steps)

    def prepare(self, segment: int) -> None:
        self.policy.prepare(segment)

    def initial_path(self, task: Task, seed: int) -> tuple[np.ndarray, dict]:
        ep, _ = self.policy.rollout(task)
        path = np.array(ep.path)
        if ep.success:
            return path, {"initial_guess": "rollout"}
        kept = path[: free_prefix(self.cell, task, path)]
        return np.vstack([kept, task.goal_q]), {"initial_guess": "rollout (collided) + straight"}
