"""Exploration noise of the paper's experiments, in normalised action units (1 = 1.5 degrees).

- ``ou``: Ornstein-Uhlenbeck (mu 0, theta 0.2, sigma 0.18) clipped to +-0.5
- ``ou-large``: the same process with sigma 0.36, clipped to +-1
- ``gaussian``: zero-mean Gaussian with variance 0.5 (sigma = sqrt(0.5)), independent per step

The OU process is Eq. (10) discretised with one environment step as its time unit (dt = 1):
``x[k+1] = x[k] + theta (mu - x[k]) dt + sigma sqrt(dt) eps[k]``, ``eps ~ N(0, I)``. Its
stationary standard deviation is ``sigma / sqrt(theta (2 - theta))`` = sigma / 0.6, i.e. 0.30
for ``ou`` and 0.60 for ``ou-large``, so the paper's clip ranges (+-0.5, +-1) bind on about one
step in ten (|x| > 1.67 SD), and the correlation time is 1 / theta = 5 steps. The paper gives
mu, theta and the clip ranges; sigma and dt are our choice, made so that the clip means
something. (stable-baselines3's OU noise uses dt = 0.01: with sigma 0.15 its SD is 0.024, far
inside a +-0.5 clip, so the clip never binds and the "ou" noise was ~30 times weaker than the
Gaussian one.)

``exploration`` (the paper's exploring factor epsilon = 0.9, Table 3) is read as the
probability that a step's action is perturbed at all; with probability 1 - epsilon the
deterministic action is taken.

Pairing: every draw (the process's normals, then the epsilon draw, in that order, once per
environment step) comes from one ``numpy.random.Generator`` of the run, and at the start of
episode k (each :meth:`ClippedEpsilonNoise.reset`) that generator is re-seeded from
``(run seed, k)``. Nothing else draws from it (the replay memories and SB3 have generators of
their own), so HM-DDPG, its variants and plain DDPG see exactly the same noise at step j of
episode k for the same seed, however long their earlier episodes were.
"""

from __future__ import annotations

import enum

import numpy as np
from stable_baselines3.common.noise import ActionNoise


class NoiseKind(str, enum.Enum):
    """The named exploration noises (a ``str``: ``NoiseKind.OU == "ou"``)."""

    OU = "ou"  # the paper's OU, clipped to +-0.5
    OU_LARGE = "ou-large"  # twice its sigma, clipped to +-1
    GAUSSIAN = "gaussian"  # variance 0.5, unclipped


#: The noise names, in :class:`NoiseKind`'s order (for CLI choices and messages).
NOISES = tuple(k.value for k in NoiseKind)
#: Mean-reversion rate of the OU process (per environment step), paper Table 3.
OU_THETA = 0.2
#: Time step of the OU process, in environment steps.
OU_DT = 1.0
#: (process, sigma, clip) of each named noise; see the module docstring.
NOISE_SPECS: dict[NoiseKind, tuple[str, float, float]] = {
    NoiseKind.OU: ("ou", 0.18, 0.5),
    NoiseKind.OU_LARGE: ("ou", 0.36, 1.0),
    NoiseKind.GAUSSIAN: ("gaussian", float(np.sqrt(0.5)), float("inf")),
}
#: Added to the run's seed for the noise generator, so it is not the stream of another
#: generator seeded with the same number.
NOISE_SEED_OFFSET = 3_000_017


class OrnsteinUhlenbeckNoise:
    """The discretised OU process of the module docstring, drawing from ``rng``."""

    def __init__(
        self, dim: int, sigma: float, rng: np.random.Generator, *, theta: float = OU_THETA, dt: float = OU_DT, mu: float = 0.0
    ) -> None:
        self.dim, self.sigma, self.theta, self.dt, self.mu = int(dim), float(sigma), float(theta), float(dt), float(mu)
        self.rng = rng
        self.x = np.full(self.dim, self.mu)

    @property
    def stationary_sd(self) -> float:
        """Standard deviation of the process once it has forgotten its start."""
        a = self.theta * self.dt
        return self.sigma * float(np.sqrt(self.dt / (a * (2.0 - a))))

    def __call__(self) -> np.ndarray:
        eps = self.rng.standard_normal(self.dim)
        self.x = self.x + self.theta * (self.mu - self.x) * self.dt + self.sigma * np.sqrt(self.dt) * eps
        return self.x.copy()

    def reset(self) -> None:
        self.x = np.full(self.dim, self.mu)


class GaussianNoise:
    """Independent zero-mean normal draws of standard deviation ``sigma``, from ``rng``."""

    def __init__(self, dim: int, sigma: float, rng: np.random.Generator) -> None:
        self.dim, self.sigma, self.rng = int(dim), float(sigma), rng

    def __call__(self) -> np.ndarray:
        return self.sigma * self.rng.standard_normal(self.dim)

    def reset(self) -> None:
        """Nothing to reset: draws are independent."""


def _episode_rng(seed: int | None, episode: int) -> np.random.Generator:
    if seed is None:
        return np.random.default_rng()
    return np.random.default_rng([NOISE_SEED_OFFSET, int(seed), int(episode)])


class ClippedEpsilonNoise(ActionNoise):
    """A noise process clipped to +-``clip``, applied with probability ``exploration`` (the
    process advances every step either way). One generator feeds both; :meth:`reset` (an
    episode's start) re-seeds it from ``(seed, episode)`` (see the module docstring)."""

    def __init__(
        self, base: OrnsteinUhlenbeckNoise | GaussianNoise, clip: float, exploration: float, seed: int | None = None, name: str = ""
    ) -> None:
        super().__init__()
        if not 0.0 <= exploration <= 1.0:
            raise ValueError(f"exploration must be a probability in [0, 1], got {exploration}.")
        self.base, self.clip, self.exploration, self.seed, self.name = base, float(clip), float(exploration), seed, name
        self.episode = 0
        self.rng = base.rng = _episode_rng(seed, 0)
        self._resume_state: dict | None = None

    def __call__(self) -> np.ndarray:
        n = np.clip(self.base(), -self.clip, self.clip)
        return n if self.rng.random() < self.exploration else np.zeros_like(n)

    def reset(self) -> None:
        """Start the next episode's noise: the process back at mu, the generator at (seed, episode).
        After :meth:`resume_at_next_reset`, this reset restores that state instead."""
        if self._resume_state is not None:
            state, self._resume_state = self._resume_state, None
            self.set_state(state)
            return
        self.episode += 1
        self.rng = self.base.rng = _episode_rng(self.seed, self.episode)
        self.base.reset()

    def get_state(self) -> dict:
        """Episode count, generator state and the OU value, as JSON-able data (checkpoints)."""
        x = getattr(self.base, "x", None)
        return {"episode": self.episode, "rng": self.rng.bit_generator.state, "x": None if x is None else np.asarray(x).tolist()}

    def resume_at_next_reset(self, state: dict) -> None:
        """Restore ``state`` (:meth:`get_state`) at the next :meth:`reset`: stable-baselines3's
        ``learn()`` resets the action noise when it starts, which on a resumed run must put
        the noise back where the checkpoint left it, not start another episode's noise."""
        self.set_state(state)  # a malformed state fails here, at once
        self._resume_state = state

    def set_state(self, state: dict) -> None:
        """Inverse of :meth:`get_state`."""
        self.episode = int(state["episode"])
        self.rng = self.base.rng = _episode_rng(self.seed, self.episode)
        self.rng.bit_generator.state = state["rng"]
        if state.get("x") is not None and hasattr(self.base, "x"):
            self.base.x = np.asarray(state["x"], dtype=float)


def make_noise(name: str, action_dim: int = 6, *, exploration: float = 0.9, seed: int | None = None) -> ClippedEpsilonNoise:
    """The named exploration noise with its own generator, seeded from ``seed`` (and
    :data:`NOISE_SEED_OFFSET`) per episode. Raises ValueError listing the valid names."""
    try:
        noise = NoiseKind(name)
    except ValueError:
        raise ValueError(f"unknown noise {name!r}; valid noises: {', '.join(NOISES)}.") from None
    kind, sigma, clip = NOISE_SPECS[noise]
    rng = _episode_rng(seed, 0)
    base = OrnsteinUhlenbeckNoise(action_dim, sigma, rng) if kind == "ou" else GaussianNoise(action_dim, sigma, rng)
    return ClippedEpsilonNoise(base, clip, exploration, seed, noise.value)
