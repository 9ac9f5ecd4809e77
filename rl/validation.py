"""Choosing which iterate of a training run to export: deterministic rollouts on validation tasks.

DDPG's last iterate is not its best: on segment 1 the policy after 1000 episodes succeeded on
12.8 % of the test set while its noisy training episodes succeeded 95 % of the time, and the
iterate 50 episodes earlier got within 2 cm of most goals. A run with validation plays the
deterministic policy on ``n`` validation tasks at every periodic checkpoint and keeps the best
parameters (as stable-baselines3's ``EvalCallback`` keeps a best model). The validation tasks
come from the training sampler with their own seed, so they are never test-set tasks (the
sampler excludes those) and the frozen test set stays untouched until the final evaluation.
"""

from __future__ import annotations

import numpy as np

from planning.cell.model import Cell
from planning.tasks import Task, TaskSampler, move_number
from rl.env import CellEnv
from rl.evaluation import EvalSummary, run_episode, summarize_episodes

#: Added to the run's seed for the validation sampler (training draws from the env's own sampler).
VALIDATION_SEED_OFFSET = 7_000_000


class ModelActor:
    """An SB3 model's deterministic action, with the ``act(obs)`` of :class:`rl.policy.PolicyNet`."""

    def __init__(self, model) -> None:
        self.model = model

    def act(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self.model.predict(obs, deterministic=True)
        return np.asarray(action, dtype=float)


def validation_tasks(cell: Cell, segment: int, n: int, seed: int) -> list[Task]:
    """``n`` tasks of ``segment`` from the training distribution, never test-set tasks."""
    return TaskSampler(cell, VALIDATION_SEED_OFFSET + int(seed), id_prefix="val").sample_many(segment, n)


class Validator:
    """Plays a model deterministically on fixed validation tasks, with an environment of its
    own over ``cell`` (the training env's cell can serve: every query states its bobbin)."""

    def __init__(self, segment: int, n_tasks: int, seed: int, max_steps: int, *, cell: Cell | None = None) -> None:
        if n_tasks < 1:
            raise ValueError(f"validation needs at least one task, got {n_tasks}.")
        self.segment = move_number(segment)
        self.cell = cell if cell is not None else Cell()
        self.env = CellEnv(self.segment, cell=self.cell, max_steps=max_steps)
        self.tasks = validation_tasks(self.cell, self.segment, n_tasks, seed)

    def __call__(self, model) -> EvalSummary:
        actor = ModelActor(model)
        return summarize_episodes(self.segment, "none", [run_episode(self.env, actor, t) for t in self.tasks])


def _rank(r: dict) -> tuple[float, float, float]:
    success = float(r["success_rate"])
    # With successes, fewer steps is a shorter motion. Without any, fewer steps only means
    # the episodes ended sooner, by collision: the return (progress made) decides instead.
    third = -float(r["steps_mean"]) if success > 0 else float(r.get("return_mean", float("-inf")))
    return success, -float(r.get("collision_rate", 0.0)), third


def better(a: dict, b: dict | None) -> bool:
    """Whether validation result ``a`` beats ``b``: higher success rate, then fewer
    collisions, then fewer mean steps (if any episode succeeded) or a higher mean return (if
    none did: the iterate that collides soonest must not win for its short episodes).

    Results on a different number of validation tasks are not comparable: a run resumed with
    another ``validation_tasks`` starts its choice afresh (``a`` wins).
    """
    if b is None or b.get("episodes") != a.get("episodes"):
        return True
    return _rank(a) > _rank(b)
