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

import gymnasium as gym

from rl.memory import BiasFreeSchedule, FixedShareSchedule, HierarchicalReplayBuffer, make_routing
from rl.noise import make_noise

#: Share of each batch drawn from B_Pri for the fixed-share variants (paper Sec. VI-C).
FIXED_SHARES = {"hm1": 0.94, "hm2": 0.80, "hm3": 0.60, "hm4": 0.50, "hm5": 0.20}
ALGORITHMS = ("hm-ddpg", *FIXED_SHARES, "ddpg", "ppo", "sac")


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


def uses_replay_memory(algo: str) -> bool:
    """True for the DDPG family that the hierarchical memory applies to."""
    return algo == "hm-ddpg" or algo in FIXED_SHARES


def make_model(algo: str, env: gym.Env, *, seed: int, noise: str = "ou", hp: Hyperparameters | None = None, device: str = "cpu"):
    """A fresh SB3 model for ``algo``. Raises ValueError listing the valid names."""
    from stable_baselines3 import PPO, SAC

    from rl.fast_ddpg import FastDDPG

    hp = hp or Hyperparameters()
    if algo not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algo!r}; valid algorithms: {', '.join(ALGORITHMS)}.")
    policy_kwargs = {"net_arch": list(hp.net_arch)}
    if algo == "ppo":
        return PPO("MlpPolicy", env, learning_rate=hp.learning_rate / 3, gamma=hp.gamma, batch_size=hp.batch_size,
                   policy_kwargs=policy_kwargs, seed=seed, device=device, verbose=0)
    if algo == "sac":
        return SAC("MlpPolicy", env, learning_rate=hp.learning_rate, gamma=hp.gamma, tau=hp.tau, batch_size=hp.batch_size,
                   learning_starts=hp.learning_starts, buffer_size=1_000_000, policy_kwargs=policy_kwargs, seed=seed,
                   device=device, verbose=0)
    kwargs = {}
    if uses_replay_memory(algo):
        schedule = BiasFreeSchedule(hp.saturation_episode) if algo == "hm-ddpg" else FixedShareSchedule(FIXED_SHARES[algo])
        kwargs = {
            "replay_buffer_class": HierarchicalReplayBuffer,
            "replay_buffer_kwargs": {"routing": make_routing(hp.routing, threshold=hp.routing_threshold, quantile=hp.routing_quantile),
                                     "schedule": schedule, "seed": seed},
        }
    return FastDDPG(
        "MlpPolicy", env, learning_rate=hp.learning_rate, gamma=hp.gamma, tau=hp.tau, batch_size=hp.batch_size,
        learning_starts=hp.learning_starts, buffer_size=1_000_000, train_freq=1, gradient_steps=1,
        action_noise=make_noise(noise, env.action_space.shape[0], exploration=hp.exploration, seed=seed),
        policy_kwargs=policy_kwargs, seed=seed, device=device, verbose=0, **kwargs,
    )
