"""Exploration noise of the paper's experiments, in normalised action units (1 = 1.5 degrees).

- ``ou``: Ornstein-Uhlenbeck (mu 0, theta 0.2, sigma 0.15) clipped to +-0.5
- ``ou-large``: the same process with sigma 0.3, clipped to +-1
- ``gaussian``: zero-mean Gaussian with variance 0.5 (sigma = sqrt(0.5))

The paper gives OU's mu and theta and the clip ranges; sigma is our choice (documented here).
``exploration`` (the paper's exploring factor epsilon = 0.9, Table 3) is read as the
probability that a step's action is perturbed at all; with probability 1 - epsilon the
deterministic action is taken.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, OrnsteinUhlenbeckActionNoise

NOISES = ("ou", "ou-large", "gaussian")


class ClippedEpsilonNoise(ActionNoise):
    """Wraps a noise process: clips each sample to +-``clip`` and applies it with probability
    ``exploration`` (the process advances every step either way). Seeded by ``seed``."""

    def __init__(self, base: ActionNoise, clip: float, exploration: float, seed: int | None = None) -> None:
        super().__init__()
        if not 0.0 <= exploration <= 1.0:
            raise ValueError(f"exploration must be a probability in [0, 1], got {exploration}.")
        self.base, self.clip, self.exploration = base, float(clip), float(exploration)
        self.rng = np.random.default_rng(seed)

    def __call__(self) -> np.ndarray:
        n = np.clip(self.base(), -self.clip, self.clip)
        return n if self.rng.random() < self.exploration else np.zeros_like(n)

    def reset(self) -> None:
        self.base.reset()


def make_noise(name: str, action_dim: int = 6, *, exploration: float = 0.9, seed: int | None = None) -> ClippedEpsilonNoise:
    """The named exploration noise. Raises ValueError listing the valid names."""
    zeros = np.zeros(action_dim)
    if name == "ou":
        base, clip = OrnsteinUhlenbeckActionNoise(zeros, 0.15 * np.ones(action_dim), theta=0.2), 0.5
    elif name == "ou-large":
        base, clip = OrnsteinUhlenbeckActionNoise(zeros, 0.3 * np.ones(action_dim), theta=0.2), 1.0
    elif name == "gaussian":
        base, clip = NormalActionNoise(zeros, np.sqrt(0.5) * np.ones(action_dim)), np.inf
    else:
        raise ValueError(f"unknown noise {name!r}; valid noises: {', '.join(NOISES)}.")
    if seed is not None:
        # SB3's noises draw from numpy's global generator: seed it for this process's run.
        np.random.seed(seed % 2**32)
    return ClippedEpsilonNoise(base, clip, exploration, seed)
