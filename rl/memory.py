"""Hierarchical, full-retention replay memory with the Bias-Free schedule (paper Sec. V).

Two pools keep every transition ever added (nothing is overwritten; storage grows by
doubling): B_Pri for high-reward transitions and B_Inf for the rest. A :class:`RoutingRule`
decides which pool a transition goes to: per step (:class:`RewardRouting`) or per episode
(:class:`EpisodeSuccessRouting`, the default, and :class:`ReturnQuantileRouting`), whose
transitions wait in a staging area until the episode ends. Each training batch of N transitions draws N1 from
B_Inf and N - N1 from B_Pri, with N1 set once per episode by a schedule:

- :class:`BiasFreeSchedule` (HM-DDPG, Algorithm 2): N1 grows logarithmically with the episode
  count up to N1max = N * N_Inf / N_total, so sampling starts biased towards B_Pri and ends
  unbiased (each stored transition equally likely).
- :class:`FixedShareSchedule` (HM1..HM5): a fixed fraction of every batch from B_Pri.

Draws within a pool are uniform with replacement, as stable-baselines3's own buffer draws. If
one pool is still empty the whole batch comes from the other (documented fallback); sampling
from an empty memory is an error.

The buffer is a drop-in ``replay_buffer_class`` for stable-baselines3's DDPG (one env).
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples

PRI, INF = 0, 1


class RoutingRule:
    """Decides which pool, B_Pri or B_Inf, a transition goes to (a base class: the rules below
    override the route method of their level).

    A step-level rule routes each transition when it is added (:meth:`route_step`); an
    episode-level rule (``episode_level = True``) routes all of an episode's transitions
    together when the episode ends (:meth:`route_episode`), until then they wait in the
    buffer's staging area.
    """

    #: Name on the command line (``--routing``).
    name: str = ""
    episode_level: bool = False

    def route_step(self, reward: float) -> int:
        """PRI or INF for one transition (step-level rules)."""
        raise TypeError(f"{type(self).__name__} routes whole episodes, not steps.")

    def route_episode(self, episode_return: float, success: bool) -> int:
        """PRI or INF for all transitions of an episode that just ended (episode-level rules)."""
        raise TypeError(f"{type(self).__name__} routes single steps, not episodes.")

    def state(self) -> np.ndarray:
        """What the rule has learnt from past episodes, as an array (checkpoints)."""
        return np.zeros(0)

    def load_state(self, arr: np.ndarray) -> None:  # noqa: B027 (a rule without state keeps none)
        """Inverse of :meth:`state`."""


@dataclass
class RewardRouting(RoutingRule):
    """``reward``: a transition goes to B_Pri when its reward is at least ``threshold``.

    With the environment's dense shaped reward and threshold 0 this is "a step that made
    progress", about half of all transitions (35-54 % over the first 100 episodes on segment 2,
    65 % by episode 1000): not the paper's rare high-reward experience, and every collision
    lands in B_Inf. Kept for the ablation and for the runs made with it.
    """

    threshold: float = 0.0
    name: str = "reward"

    def route_step(self, reward: float) -> int:
        return PRI if reward >= self.threshold else INF


@dataclass
class EpisodeSuccessRouting(RoutingRule):
    """``episode-success`` (the default): an episode's transitions go to B_Pri if it reached
    the goal, to B_Inf otherwise, written when the episode ends.

    Why the default: the paper motivates B_Pri as the memory of "previous successes", from
    which "a well-trained model is always updated", and the Bias-Free schedule as the way to
    "increase the experience of success" early without overfitting to it (Sec. V-B, V-C).
    With a dense shaped reward, whole successful episodes are the experience whose return is
    high; a per-step reward threshold cannot tell a step of a successful approach from a step
    of an episode that later collides. Until the first success B_Pri is empty and every batch
    comes from B_Inf (plain uniform replay), which is what a memory of successes implies.
    """

    name: str = "episode-success"
    episode_level: bool = True

    def route_episode(self, episode_return: float, success: bool) -> int:
        return PRI if success else INF


@dataclass
class ReturnQuantileRouting(RoutingRule):
    """``return-quantile``: an episode's transitions go to B_Pri when its return is in the top
    ``quantile`` of the returns of all episodes that ended so far (this one included).

    Relative to the run's own history, so it needs no reward scale: early, when nothing
    succeeds, the episodes that made the most progress are the high-reward experience.
    """

    quantile: float = 0.2
    name: str = "return-quantile"
    episode_level: bool = True
    returns: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not 0.0 < self.quantile <= 1.0:
            raise ValueError(f"quantile must be in (0, 1], got {self.quantile}.")

    def route_episode(self, episode_return: float, success: bool) -> int:
        self.returns.append(float(episode_return))
        cut = float(np.quantile(self.returns, 1.0 - self.quantile))
        return PRI if episode_return >= cut else INF

    def state(self) -> np.ndarray:
        return np.asarray(self.returns, dtype=np.float64)

    def load_state(self, arr: np.ndarray) -> None:
        self.returns = [float(x) for x in np.asarray(arr).reshape(-1)]


#: The routing rules by name (``rl-train --routing``), each built from the routing options
#: (``threshold`` of the reward rule, ``quantile`` of the return-quantile rule). A rule added
#: here is a valid ``--routing`` everywhere (training, sweeps, the config check).
ROUTING_RULES: dict[str, Callable[[float, float], RoutingRule]] = {
    "episode-success": lambda threshold, quantile: EpisodeSuccessRouting(),
    "return-quantile": lambda threshold, quantile: ReturnQuantileRouting(quantile),
    "reward": lambda threshold, quantile: RewardRouting(threshold),
}
#: Their names, the default first.
ROUTINGS = tuple(ROUTING_RULES)


def make_routing(name: str, *, threshold: float = 0.0, quantile: float = 0.2) -> RoutingRule:
    """The routing rule called ``name`` (:data:`ROUTING_RULES`). Raises ValueError listing the
    valid names."""
    try:
        build = ROUTING_RULES[name]
    except KeyError:
        raise ValueError(f"unknown routing rule {name!r}; valid rules: {', '.join(ROUTINGS)}.") from None
    return build(threshold, quantile)


class SamplingSchedule(abc.ABC):
    """Decides N1, the number of draws from B_Inf in a batch of N, once per episode."""

    @abc.abstractmethod
    def draws_from_inf(self, batch_size: int, episode: int, pri_size: int, inf_size: int) -> int:
        """N1, the draws from B_Inf in a batch of ``batch_size`` at ``episode``, with pools
        holding ``pri_size`` and ``inf_size`` transitions."""


@dataclass
class BiasFreeSchedule(SamplingSchedule):
    """Algorithm 2 with line 6 made computable.

    As printed, line 6 (N1 <- min(N1max, N1max * log_beta(N1))) never leaves N1 = 0: log of 0
    is undefined and log of 1 is 0. We read "N1 grows logarithmically with the episode count
    up to N1max" and implement, at episode e (0-based):

        N1(e) = round(N1max(e) * min(1, log(1 + e) / log(1 + saturation_episode)))

    i.e. log base beta = 1 + saturation_episode. N1 is 0 at the first episode (all draws from
    B_Pri), reaches N1max at ``saturation_episode`` and tracks N1max = N * N_Inf / N_total
    after it, which makes every stored transition equally likely (unbiased).
    """

    saturation_episode: int = 750

    def fraction(self, episode: int) -> float:
        """How far N1 has grown towards N1max at ``episode`` (0 to 1)."""
        if self.saturation_episode <= 0:
            return 1.0
        return min(1.0, math.log1p(max(episode, 0)) / math.log1p(self.saturation_episode))

    def draws_from_inf(self, batch_size: int, episode: int, pri_size: int, inf_size: int) -> int:
        total = pri_size + inf_size
        if total == 0:
            return 0
        n1_max = batch_size * inf_size / total
        return int(round(n1_max * self.fraction(episode)))


@dataclass
class FixedShareSchedule(SamplingSchedule):
    """A fixed share ``priority_share`` of every batch from B_Pri (HM1..HM5)."""

    priority_share: float = 0.94

    def __post_init__(self) -> None:
        if not 0.0 <= self.priority_share <= 1.0:
            raise ValueError(f"priority_share must be in [0, 1], got {self.priority_share}.")

    def draws_from_inf(self, batch_size: int, episode: int, pri_size: int, inf_size: int) -> int:
        return batch_size - int(round(self.priority_share * batch_size))


class _Pool:
    """Growable storage of transitions (full retention)."""

    def __init__(self, obs_dim: int, act_dim: int, capacity: int = 1024) -> None:
        self.n = 0
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.actions = np.zeros((capacity, act_dim), np.float32)
        self.rewards = np.zeros(capacity, np.float32)
        self.dones = np.zeros(capacity, np.float32)
        self.timeouts = np.zeros(capacity, np.float32)

    FIELDS = ("obs", "next_obs", "actions", "rewards", "dones", "timeouts")

    def _grow(self) -> None:
        for f in self.FIELDS:
            a = getattr(self, f)
            b = np.zeros((2 * len(a), *a.shape[1:]), a.dtype)
            b[: self.n] = a[: self.n]
            setattr(self, f, b)

    def add(self, obs, next_obs, action, reward, done, timeout) -> None:
        if self.n == len(self.rewards):
            self._grow()
        i = self.n
        self.obs[i], self.next_obs[i], self.actions[i] = obs, next_obs, action
        self.rewards[i], self.dones[i], self.timeouts[i] = reward, done, timeout
        self.n += 1

    def extend(self, other: _Pool) -> None:
        """Append all of ``other``'s transitions."""
        while self.n + other.n > len(self.rewards):
            self._grow()
        for f in self.FIELDS:
            getattr(self, f)[self.n : self.n + other.n] = getattr(other, f)[: other.n]
        self.n += other.n

    def state(self, prefix: str) -> dict[str, np.ndarray]:
        return {f"{prefix}_{f}": getattr(self, f)[: self.n] for f in self.FIELDS}

    def load(self, prefix: str, arrays: dict[str, np.ndarray]) -> None:
        n = len(arrays[f"{prefix}_rewards"])
        cap = max(1024, 1 << max(n - 1, 1).bit_length())
        for f in self.FIELDS:
            src = arrays[f"{prefix}_{f}"]
            want = getattr(self, f).shape[1:]
            if src.shape[1:] != want or len(src) != n:
                raise ValueError(f"{prefix}_{f} has shape {src.shape}, this memory holds ({n}, {', '.join(map(str, want))})")
            dst = np.zeros((cap, *src.shape[1:]), getattr(self, f).dtype)
            dst[:n] = src
            setattr(self, f, dst)
        self.n = n


class HierarchicalReplayBuffer(ReplayBuffer):
    """B_Pri + B_Inf, full retention, batches composed by a :class:`SamplingSchedule`.

    Args (beyond stable-baselines3's): ``routing`` (a :class:`RoutingRule`), ``schedule`` (a
    :class:`SamplingSchedule`; default :class:`BiasFreeSchedule`), ``seed`` (the generator of
    the draws). ``buffer_size`` is ignored: the memory keeps everything.

    The episode count, which drives the schedule, advances whenever an added transition ends
    an episode (terminated or truncated). ``n1`` is the current N1.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        routing: RoutingRule | None = None,
        schedule: SamplingSchedule | None = None,
        seed: int | None = None,
    ) -> None:
        if n_envs != 1:
            raise ValueError("HierarchicalReplayBuffer supports one environment (n_envs=1).")
        # The parent's own arrays are not used: keep them minimal.
        super().__init__(
            1,
            observation_space,
            action_space,
            device,
            n_envs=1,
            optimize_memory_usage=False,
            handle_timeout_termination=handle_timeout_termination,
        )
        self.routing = routing or EpisodeSuccessRouting()
        self.schedule = schedule or BiasFreeSchedule()
        self.rng = np.random.default_rng(seed)
        obs_dim = int(np.prod(self.obs_shape))
        self.pools = (_Pool(obs_dim, self.action_dim), _Pool(obs_dim, self.action_dim))
        self.staging = _Pool(obs_dim, self.action_dim)  # the running episode's transitions (episode-level rules)
        self._episode_return = 0.0
        self.episode = 0
        self.batch_size_hint = 64
        self.n1 = 0

    # ------------------------------------------------------------------ sizes

    @property
    def n_pri(self) -> int:
        return self.pools[PRI].n

    @property
    def n_inf(self) -> int:
        return self.pools[INF].n

    def size(self) -> int:
        return self.n_pri + self.n_inf

    def reset(self) -> None:
        super().reset()
        if hasattr(self, "pools"):
            obs_dim, act_dim = self.pools[0].obs.shape[1], self.pools[0].actions.shape[1]
            self.pools = (_Pool(obs_dim, act_dim), _Pool(obs_dim, act_dim))
            self.staging = _Pool(obs_dim, act_dim)
            self.episode, self.n1, self._episode_return = 0, 0, 0.0

    # ------------------------------------------------------------------ add / sample

    def add(self, obs, next_obs, action, reward, done, infos: list[dict[str, Any]]) -> None:
        r = float(np.asarray(reward).reshape(-1)[0])
        d = bool(np.asarray(done).reshape(-1)[0])
        timeout = bool(infos[0].get("TimeLimit.truncated", False)) if self.handle_timeout_termination else False
        row = (np.asarray(obs).reshape(-1), np.asarray(next_obs).reshape(-1), np.asarray(action).reshape(-1), r, d, timeout)
        if self.routing.episode_level:
            self.staging.add(*row)
            self._episode_return += r
        else:
            self.pools[self.routing.route_step(r)].add(*row)
        if d:
            if self.routing.episode_level:
                self._flush_staging(self.routing.route_episode(self._episode_return, bool(infos[0].get("success", False))))
            self.episode += 1
            self.update_schedule()

    def _flush_staging(self, pool: int) -> None:
        """Move the staged episode into ``pool`` and start a new one."""
        self.pools[pool].extend(self.staging)
        self.staging.n = 0
        self._episode_return = 0.0

    def update_schedule(self, batch_size: int | None = None) -> int:
        """Recompute N1 for the current episode (Algorithm 2, lines 3-7)."""
        n = batch_size or self.batch_size_hint
        self.n1 = int(np.clip(self.schedule.draws_from_inf(n, self.episode, self.n_pri, self.n_inf), 0, n))
        return self.n1

    def batch_composition(self, batch_size: int) -> tuple[int, int]:
        """(draws from B_Pri, draws from B_Inf) for a batch, after the empty-pool fallback."""
        if batch_size != self.batch_size_hint:
            self.batch_size_hint = batch_size
            self.update_schedule(batch_size)
        k_inf = self.n1
        if self.n_inf == 0:
            k_inf = 0
        elif self.n_pri == 0:
            k_inf = batch_size
        return batch_size - k_inf, k_inf

    def sample_indices(self, batch_size: int) -> tuple[np.ndarray, np.ndarray]:
        """Indices into B_Pri and into B_Inf for one batch."""
        if self.size() == 0:
            raise RuntimeError("cannot sample from an empty replay memory: add transitions first.")
        k_pri, k_inf = self.batch_composition(batch_size)
        return (
            self.rng.integers(0, self.n_pri, size=k_pri) if k_pri else np.zeros(0, int),
            self.rng.integers(0, self.n_inf, size=k_inf) if k_inf else np.zeros(0, int),
        )

    def sample(self, batch_size: int, env=None) -> ReplayBufferSamples:
        p, f = self.pools
        if self.size() == 0 and self.staging.n > 0:
            # No episode has ended yet under an episode-level rule: draw from the running one.
            p, f = self.staging, self.staging
            i_pri, i_inf = self.rng.integers(0, self.staging.n, size=batch_size), np.zeros(0, int)
        else:
            i_pri, i_inf = self.sample_indices(batch_size)

        def take(field: str) -> np.ndarray:
            return np.concatenate([getattr(p, field)[i_pri], getattr(f, field)[i_inf]])

        dones = take("dones") * (1.0 - take("timeouts"))
        data = (
            self._normalize_obs(take("obs"), env),
            take("actions"),
            self._normalize_obs(take("next_obs"), env),
            dones.reshape(-1, 1),
            self._normalize_reward(take("rewards").reshape(-1, 1), env),
        )
        return ReplayBufferSamples(*(self.to_torch(np.asarray(x)) for x in data))

    # ------------------------------------------------------------------ persistence

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Everything needed to restore the memory, as plain arrays (for ``np.savez``)."""
        arrays = {**self.pools[PRI].state("pri"), **self.pools[INF].state("inf"), **self.staging.state("stage")}
        arrays["counters"] = np.array([self.episode, self.n1, self.batch_size_hint], dtype=np.int64)
        arrays["routing_state"] = self.routing.state()
        return arrays

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Inverse of :meth:`state_arrays`."""
        self.pools[PRI].load("pri", arrays)
        self.pools[INF].load("inf", arrays)
        self.episode, self.n1, self.batch_size_hint = (int(x) for x in arrays["counters"])
        self.routing.load_state(arrays.get("routing_state", np.zeros(0)))
        if "stage_rewards" in arrays and len(arrays["stage_rewards"]):
            # An episode cut by an interruption never ended, so it did not succeed: B_Inf.
            self.staging.load("stage", arrays)
            self._flush_staging(INF)
