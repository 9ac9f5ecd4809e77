"""The hierarchical replay memory and its sampling schedules."""

import math

import numpy as np
import pytest
from gymnasium import spaces

from rl.memory import BiasFreeSchedule, FixedShareSchedule, HierarchicalReplayBuffer, RoutingRule

OBS = spaces.Box(-10, 10, (16,), np.float32)
ACT = spaces.Box(-1, 1, (6,), np.float32)


def make(schedule=None, threshold=0.0, seed=0):
    return HierarchicalReplayBuffer(10, OBS, ACT, device="cpu", routing=RoutingRule(threshold), schedule=schedule, seed=seed)


def add(buf, reward, done=False, tag=0.0):
    obs = np.full((1, 16), tag, np.float32)
    buf.add(obs, obs + 1, np.zeros((1, 6)), np.array([reward]), np.array([done]), [{}])


def test_routing_by_reward_threshold():
    buf = make(threshold=0.5)
    for r in (1.0, 0.5, 0.49, -3.0, 2.0):
        add(buf, r)
    assert (buf.n_pri, buf.n_inf) == (3, 2)
    np.testing.assert_allclose(buf.pools[0].rewards[:3], [1.0, 0.5, 2.0], rtol=1e-6)
    np.testing.assert_allclose(buf.pools[1].rewards[:2], [0.49, -3.0], rtol=1e-6)


def test_full_retention_nothing_is_overwritten():
    buf = make()
    n = 5000  # far beyond the nominal buffer_size of 10 and the initial pool capacity
    for i in range(n):
        add(buf, 1.0 if i % 3 else -1.0, tag=float(i))
    assert buf.size() == n
    tags = np.concatenate([buf.pools[0].obs[: buf.n_pri, 0], buf.pools[1].obs[: buf.n_inf, 0]])
    np.testing.assert_array_equal(np.sort(tags), np.arange(n, dtype=np.float32))


def test_bias_free_n1_first_middle_last_episode():
    s = BiasFreeSchedule(saturation_episode=750)
    # N_Inf / N_total = 3/4 -> N1max = 48 of 64.
    assert s.n_inf(64, 0, 100, 300) == 0  # first episode: everything from B_Pri
    mid = s.n_inf(64, 100, 100, 300)
    assert mid == round(48 * math.log(101) / math.log(751))
    assert 0 < mid < 48
    assert s.n_inf(64, 750, 100, 300) == 48  # saturated: unbiased
    assert s.n_inf(64, 999, 100, 300) == 48
    assert [s.n_inf(64, e, 100, 300) for e in (1, 10, 100, 500)] == sorted(s.n_inf(64, e, 100, 300) for e in (1, 10, 100, 500))


def test_fixed_shares():
    for share, n_inf in ((0.94, 4), (0.8, 13), (0.6, 26), (0.5, 32), (0.2, 51)):
        assert FixedShareSchedule(share).n_inf(64, 0, 10, 10) == n_inf
    with pytest.raises(ValueError):
        FixedShareSchedule(1.5)


def test_batch_composition_is_exact_and_schedule_follows_episodes():
    buf = make(BiasFreeSchedule(saturation_episode=10))
    for ep in range(10):
        for k in range(30):
            add(buf, 1.0 if k < 10 else -1.0, done=(k == 29), tag=1.0 if k < 10 else -1.0)
    assert buf.episode == 10
    assert buf.n1 == round(64 * buf.n_inf / buf.size())  # saturated: N1max
    batch = buf.sample(64)
    tags = batch.observations[:, 0].numpy()
    assert (tags == -1.0).sum() == buf.n1 and (tags == 1.0).sum() == 64 - buf.n1
    k_pri, k_inf = buf.batch_composition(64)
    assert (k_pri, k_inf) == (64 - buf.n1, buf.n1)


def test_fallback_when_a_pool_is_empty():
    buf = make(FixedShareSchedule(0.5))
    for _ in range(5):
        add(buf, -1.0, tag=-1.0)  # B_Pri stays empty
    assert buf.batch_composition(64) == (0, 64)
    assert np.all(buf.sample(64).observations[:, 0].numpy() == -1.0)
    buf2 = make(FixedShareSchedule(0.5))
    add(buf2, 1.0, tag=1.0)  # B_Inf empty
    assert buf2.batch_composition(64) == (64, 0)
    with pytest.raises(RuntimeError, match="empty replay memory"):
        make().sample(8)


def test_late_training_draws_are_proportional_to_pool_sizes():
    """Unbiased sampling: each stored transition equally likely (chi-square on the pool split)."""
    buf = make(BiasFreeSchedule(saturation_episode=5), seed=1)
    n_pri, n_inf = 300, 700
    for i in range(n_pri + n_inf):
        pri = i < n_pri
        add(buf, 1.0 if pri else -1.0, done=(i % 100 == 99), tag=1.0 if pri else -1.0)
    assert buf.episode >= 5
    draws = np.concatenate([buf.sample(64).observations[:, 0].numpy() for _ in range(500)])
    frac_pri = np.mean(draws == 1.0)
    expected = n_pri / (n_pri + n_inf)
    # Exact composition per batch makes the share deterministic up to rounding of N1.
    assert abs(frac_pri - expected) < 0.01
    # Within B_Inf, every transition is drawn about equally often.
    idx = np.concatenate([buf.sample_indices(64)[1] for _ in range(2000)])
    counts = np.bincount(idx, minlength=n_inf)
    chi2 = ((counts - counts.mean()) ** 2 / counts.mean()).sum()
    assert chi2 < n_inf + 5 * np.sqrt(2 * n_inf)  # well inside the chi-square(699) bulk


def test_state_round_trip():
    buf = make(seed=3)
    for i in range(50):
        add(buf, (-1) ** i, done=(i % 10 == 9), tag=float(i))
    arrays = buf.state_arrays()
    other = make(seed=3)
    other.load_state_arrays(arrays)
    assert (other.n_pri, other.n_inf, other.episode, other.n1) == (buf.n_pri, buf.n_inf, buf.episode, buf.n1)
    np.testing.assert_array_equal(other.pools[1].obs[: other.n_inf], buf.pools[1].obs[: buf.n_inf])
