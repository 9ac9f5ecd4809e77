"""Rolling out a policy on the cell: test-set success, episode statistics, noise robustness.

The paper's Table 5 robustness test plays episodes with exploration noise added to the
policy's actions; here every noise of :mod:`rl.noise` is applied at every step (exploration
probability 1) to the deterministic action.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from planning.cell.model import Cell
from planning.tasks import ORIENTATION_TOLERANCE, POSITION_TOLERANCE, Task, load_test_set, move_number
from rl.defaults import EVAL_EPISODES
from rl.env import MAX_STEPS, CellEnv
from rl.noise import NOISES, make_noise
from rl.policy import PolicyNet


@dataclass
class EpisodeResult:
    """One rollout. ``path`` holds the visited configurations (rad), start first.

    ``closest_position_error`` (m) is the smallest TCP position error to the goal at a pose
    that met the orientation tolerance, before any collision (``inf`` if none did): the
    tightest position tolerance this episode would have succeeded under (see
    :func:`success_rate_within`).
    """

    task_id: str
    success: bool
    collision: bool
    steps: int
    episode_return: float
    path: list = field(default_factory=list, repr=False)
    closest_position_error: float = float("inf")


class Actor(Protocol):
    """What plays an episode: a deterministic action (joint increments in [-1, 1]) for an
    observation; :class:`rl.policy.PolicyNet` and :class:`rl.validation.ModelActor` are ones."""

    def act(self, obs: np.ndarray) -> np.ndarray: ...


def run_episode(env: CellEnv, policy: Actor, task: Task, *, noise=None, keep_path: bool = False) -> EpisodeResult:
    """Play ``task`` with the policy's deterministic actions (plus ``noise()`` if given)."""
    obs, info = env.reset(options={"task": task})
    if noise is not None:
        noise.reset()
    path = [env.q.copy()] if keep_path else []
    total, terminated, truncated = 0.0, info["success"], False
    closest = _position_error_if_oriented(info)
    while not (terminated or truncated):
        action = policy.act(obs)
        if noise is not None:
            action = np.clip(action + noise(), -1.0, 1.0)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        if not info["collision"]:
            closest = min(closest, _position_error_if_oriented(info))
        if keep_path:
            path.append(env.q.copy())
    return EpisodeResult(
        task.task_id,
        bool(info["success"]),
        bool(info["collision"]),
        int(info["steps"]),
        float(total),
        path,
        closest_position_error=float(closest),
    )


def _position_error_if_oriented(info: dict) -> float:
    return float(info["position_error"]) if info["orientation_error"] <= ORIENTATION_TOLERANCE else float("inf")


def success_rate_within(results: list[EpisodeResult], position_tolerance: float) -> float:
    """The share of ``results`` that would have succeeded with a looser position tolerance (m).

    Exact for ``position_tolerance`` >= :data:`POSITION_TOLERANCE` with the same orientation
    tolerance: an episode that succeeds under the looser tolerance ends at its first pose
    within it, and every step before that is the same as in the episode played, so it succeeds
    iff some pose of the played episode, before any collision, was within it. A tighter
    tolerance would need episodes that go on past the toolkit's goal, so it is refused.

    Raises:
        ValueError: ``position_tolerance`` below :data:`POSITION_TOLERANCE` or ``results`` empty.
    """
    if not position_tolerance >= POSITION_TOLERANCE:
        raise ValueError(
            f"position tolerance must be at least the toolkit's {POSITION_TOLERANCE * 1000:g} mm "
            f"(episodes end there), got {position_tolerance * 1000:g} mm."
        )
    if not results:
        raise ValueError("no episodes to count.")
    return float(np.mean([r.closest_position_error <= position_tolerance for r in results]))


@dataclass
class EvalSummary:
    """Success rate and episode statistics (steps and return: mean and standard deviation)."""

    segment: int
    noise: str
    episodes: int
    success_rate: float
    collision_rate: float
    steps_mean: float
    steps_sd: float
    return_mean: float
    return_sd: float

    def as_dict(self) -> dict:
        return asdict(self)


def summarize_episodes(segment: int, noise: str, results: list[EpisodeResult]) -> EvalSummary:
    steps = np.array([r.steps for r in results], dtype=float)
    rets = np.array([r.episode_return for r in results], dtype=float)
    return EvalSummary(
        segment=int(segment),
        noise=noise,
        episodes=len(results),
        success_rate=float(np.mean([r.success for r in results])),
        collision_rate=float(np.mean([r.collision for r in results])),
        steps_mean=float(steps.mean()),
        steps_sd=float(steps.std(ddof=1)) if len(steps) > 1 else 0.0,
        return_mean=float(rets.mean()),
        return_sd=float(rets.std(ddof=1)) if len(rets) > 1 else 0.0,
    )


def play_test_set(
    policy: PolicyNet,
    segment: int,
    *,
    episodes: int = EVAL_EPISODES,
    noise: str = "none",
    seed: int = 0,
    max_steps: int = MAX_STEPS,
    cell: Cell | None = None,
    progress: bool = False,
) -> list[EpisodeResult]:
    """Play the first ``episodes`` tasks of the segment's frozen test set, one result each.

    ``noise`` (a name of :mod:`rl.noise`, or "none") is added to every action, seeded by ``seed``.
    The cell is ``cell``, else the one whose folder the policy file sits in
    (:func:`rl.policy_files.policy_cell_folder`), else the one its provenance names; the policy must
    have been trained in it.

    Raises:
        planning.cell.fingerprint.StaleArtifactError: the policy was made for another cell.
    """
    from rl.policy_files import check_policy_cell, policy_cell_folder

    if cell is None:
        cell = Cell(policy_cell_folder(policy.source) or policy.meta.get("provenance", {}).get("models"))
    seg = cell.config.move(int(segment)).number
    check_policy_cell(
        policy, policy.source or Path("<policy made in memory>"), cell, seg, str(policy.meta.get("provenance", {}).get("algo", "hm-ddpg"))
    )
    tasks = load_test_set(seg, cell=cell)
    if not 1 <= episodes <= len(tasks):
        raise ValueError(f"episodes must be from 1 to {len(tasks)} (the tasks of segment {int(seg)}'s frozen test set), got {episodes}.")
    env = CellEnv(seg, cell=cell, max_steps=max_steps, task_source="test")
    env.reset(seed=seed)
    act_noise = None if noise == "none" else make_noise(noise, env.cell.num_joints, exploration=1.0, seed=seed)
    it = tasks[:episodes]
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"eval segment {int(seg)} noise {noise}", unit="ep", leave=False)
    return [run_episode(env, policy, t, noise=act_noise) for t in it]


def evaluate(
    policy: PolicyNet,
    segment: int,
    *,
    episodes: int = EVAL_EPISODES,
    noise: str = "none",
    seed: int = 0,
    max_steps: int = MAX_STEPS,
    cell: Cell | None = None,
    progress: bool = False,
) -> EvalSummary:
    """Play the first ``episodes`` tasks of the segment's frozen test set and summarise them."""
    results = play_test_set(policy, segment, episodes=episodes, noise=noise, seed=seed, max_steps=max_steps, cell=cell, progress=progress)
    return summarize_episodes(move_number(segment), noise, results)


def noise_robustness(
    policy: PolicyNet,
    segment: int,
    *,
    episodes: int = 100,
    seed: int = 0,
    max_steps: int = MAX_STEPS,
    cell: Cell | None = None,
    progress: bool = False,
) -> list[EvalSummary]:
    """The paper's Table 5 test: ``episodes`` test tasks under each noise (and none)."""
    return [
        evaluate(policy, segment, episodes=episodes, noise=n, seed=seed, max_steps=max_steps, cell=cell, progress=progress)
        for n in ("none", *NOISES)
    ]
