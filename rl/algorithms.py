"""The learners by name: HM-DDPG, its fixed-share variants, plain DDPG, PPO and SAC.

All are stable-baselines3 algorithms; HM-DDPG is SB3's DDPG with the
:class:`~rl.memory.HierarchicalReplayBuffer` as its replay buffer class, not a second DDPG
(the DDPG family runs as :class:`~rl.fast_ddpg.FastDDPG`: SB3's DDPG update with less
overhead per gradient step).
Hyperparameters default to the paper's Table 3: learning rate 0.001, discount 0.99, soft
update 0.005, batch 64, OU exploration (mu 0, theta 0.2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import cast

import gymnasium as gym
import numpy as np

from rl.memory import BiasFreeSchedule, FixedShareSchedule, HierarchicalReplayBuffer, make_routing
from rl.noise import make_noise

#: Share of each batch drawn from B_Pri for the fixed-share variants (paper Sec. VI-C).
FIXED_SHARES = {"hm1": 0.94, "hm2": 0.80, "hm3": 0.60, "hm4": 0.50, "hm5": 0.20}


@dataclass(frozen=True)
class AlgorithmSpec:
    """One learner by name: everything the toolkit needs to train and report it.

    Attributes:
        name: the name on the command line and in run folders (``hm-ddpg``, ``ddpg``, ...).
        paper_name: the paper's name of the method in reports (``HM``, ``ORI``, ``HM1``, ...).
        learner: the stable-baselines3 learner: ``ddpg`` (:class:`rl.fast_ddpg.FastDDPG`),
            ``sac`` or ``ppo``.
        memory_share: for the HM family, how a batch is composed from the hierarchical memory:
            ``"bias-free"`` (Algorithm 2's schedule) or a fixed share drawn from B_Pri; None: the
            learner's own replay (or none).
        description: one line for ``--help`` and the docs.
    """

    name: str
    paper_name: str
    learner: str
    memory_share: str | float | None = None
    description: str = ""

    @property
    def uses_replay_memory(self) -> bool:
        """Whether it trains with the hierarchical memory (and so has a routing rule)."""
        return self.memory_share is not None


#: Every learner, in the paper's row order (the order of reports). Adding one here is all it
#: takes for rl-train, rl-sweep and rl-report to know it.
ALGORITHM_SPECS: dict[str, AlgorithmSpec] = {
    spec.name: spec
    for spec in [
        AlgorithmSpec("ddpg", "ORI", "ddpg", None, "plain DDPG, uniform replay (the paper's ORI)"),
        AlgorithmSpec("ppo", "PPO", "ppo", None, "PPO (baseline)"),
        AlgorithmSpec("sac", "SAC", "sac", None, "SAC (baseline)"),
        *[
            AlgorithmSpec(name, name.upper(), "ddpg", share, f"DDPG, hierarchical memory, {share:.0%} of each batch from B_Pri")
            for name, share in FIXED_SHARES.items()
        ],
        AlgorithmSpec("hm-ddpg", "HM", "ddpg", "bias-free", "HM-DDPG: hierarchical memory with the Bias-Free schedule"),
    ]
}
#: The names, for messages and argument checks.
ALGORITHMS = tuple(ALGORITHM_SPECS)


def algorithm_spec(algo: str) -> AlgorithmSpec:
    """The :class:`AlgorithmSpec` named ``algo``. Raises ValueError listing the valid names."""
    try:
        return ALGORITHM_SPECS[algo]
    except KeyError:
        raise ValueError(f"unknown algorithm {algo!r}; valid algorithms: {', '.join(ALGORITHMS)}.") from None


@dataclass
class Hyperparameters:
    """Table 3 of the paper (those that apply to the SB3 learners)."""

    learning_rate: float = 1e-3
    gamma: float = 0.99
    tau: float = 0.005
    batch_size: int = 64
    exploration: float = 0.9
    learning_starts: int = 1000
    net_arch: list[int] = field(default_factory=lambda: [256, 256])
    routing: str = "episode-success"  # rl.memory.ROUTINGS; see EpisodeSuccessRouting for why
    routing_threshold: float = 0.0  # the "reward" rule's threshold
    routing_quantile: float = 0.2  # the "return-quantile" rule's top share
    saturation_episode: int = 750


#: The Bias-Free schedule saturates (N1 reaches N1max) at this share of the episode budget by default.
SATURATION_SHARE = 0.75


def default_saturation_episode(episodes: int) -> int:
    """The Bias-Free saturation episode of a run of ``episodes`` episodes: :data:`SATURATION_SHARE`
    of them (at least 1)."""
    return max(1, int(SATURATION_SHARE * episodes))


def uses_replay_memory(algo: str) -> bool:
    """True for the HM family, which the hierarchical memory (and a routing rule) applies to."""
    return algorithm_spec(algo).uses_replay_memory


def make_model(algo: str, env: gym.Env, *, seed: int, noise: str = "ou", hp: Hyperparameters | None = None, device: str = "cpu"):
    """A fresh SB3 model for ``algo``. Raises ValueError listing the valid names."""
    from stable_baselines3 import PPO, SAC

    from rl.fast_ddpg import FastDDPG

    hp = hp or Hyperparameters()
    spec = algorithm_spec(algo)
    policy_kwargs = {"net_arch": list(hp.net_arch)}
    if spec.learner == "ppo":
        return PPO(
            "MlpPolicy",
            env,
            learning_rate=hp.learning_rate / 3,
            gamma=hp.gamma,
            batch_size=hp.batch_size,
            policy_kwargs=policy_kwargs,
            seed=seed,
            device=device,
            verbose=0,
        )
    if spec.learner == "sac":
        return SAC(
            "MlpPolicy",
            env,
            learning_rate=hp.learning_rate,
            gamma=hp.gamma,
            tau=hp.tau,
            batch_size=hp.batch_size,
            learning_starts=hp.learning_starts,
            buffer_size=1_000_000,
            policy_kwargs=policy_kwargs,
            seed=seed,
            device=device,
            verbose=0,
        )
    if spec.learner != "ddpg":
        raise ValueError(f"algorithm {algo!r} names an unknown learner {spec.learner!r}; known: ddpg, sac, ppo.")
    kwargs = {}
    if spec.uses_replay_memory:
        schedule = (
            BiasFreeSchedule(hp.saturation_episode)
            if spec.memory_share == "bias-free"
            else FixedShareSchedule(float(cast(float, spec.memory_share)))
        )
        kwargs = {
            "replay_buffer_class": HierarchicalReplayBuffer,
            "replay_buffer_kwargs": {
                "routing": make_routing(hp.routing, threshold=hp.routing_threshold, quantile=hp.routing_quantile),
                "schedule": schedule,
                "seed": seed,
            },
        }
    return FastDDPG(
        "MlpPolicy",
        env,
        learning_rate=hp.learning_rate,
        gamma=hp.gamma,
        tau=hp.tau,
        batch_size=hp.batch_size,
        learning_starts=hp.learning_starts,
        buffer_size=1_000_000,
        train_freq=1,
        gradient_steps=1,
        action_noise=make_noise(noise, int(np.prod(env.action_space.shape or (1,))), exploration=hp.exploration, seed=seed),
        policy_kwargs=policy_kwargs,
        seed=seed,
        device=device,
        verbose=0,
        **kwargs,
    )
