"""The hierarchical replay memory and its sampling schedules."""

import math

import numpy as np
import pytest
from gymnasium import spaces

from rl.memory import (
    INF,
    PRI,
    BiasFreeSchedule,
    EpisodeSuccessRouting,
    FixedShareSchedule,
    HierarchicalReplayBuffer,
    ReturnQuantileRouting,
    RewardRouting,
    make_routing,
)

OBS = spaces.Box(-10, 10, (16,), np.float32)
ACT = spaces.Box(-1, 1, (6,), np.float32)


def make(schedule=None, threshold=0.0, seed=0, routing=None):
    return HierarchicalReplayBuffer(10, OBS, ACT, device="cpu", routing=routing or RewardRouting(threshold), schedule=schedule, seed=seed)


def add(buf, reward, done=False, tag=0.0, success=False):
    obs = np.full((1, 16), tag, np.float32)
    buf.add(obs, obs + 1, np.zeros((1, 6)), np.array([reward]), np.array([done]), [{"success": success} if done else {}])


def play(buf, rewards, success, tag):
    """A hand-made episode: these rewards, ending (done) on the last, with this outcome."""
    for i, r in enumerate(rewards):
        add(buf, r, done=i == len(rewards) - 1, tag=tag, success=success)


def tags(buf, pool):
    return sorted(set(buf.pools[pool].obs[: buf.pools[pool].n, 0].tolist()))


def test_episode_success_routes_whole_episodes_when_they_end():
    buf = make(routing=EpisodeSuccessRouting())
    add(buf, 5.0, tag=1.0)
    add(buf, 5.0, tag=1.0)
    assert (buf.n_pri, buf.n_inf, buf.staging.n) == (0, 0, 2)  # nothing routed before the episode ends
    sample = buf.sample(4)  # before any episode ended: drawn from the running one
    assert sample.observations.shape == (4, 16) and float(sample.observations[:, 0].min()) == 1.0
    add(buf, -50.0, done=True, tag=1.0, success=False)  # high rewards, then a collision: a failure
    play(buf, [-0.1, -0.2, 10.0], success=True, tag=2.0)  # low rewards, but it reached the goal
    play(buf, [1.0] * 4, success=False, tag=3.0)  # truncated at the step limit
    assert tags(buf, PRI) == [2.0] and tags(buf, INF) == [1.0, 3.0]
    assert (buf.n_pri, buf.n_inf, buf.staging.n, buf.episode) == (3, 7, 0, 3)


def test_return_quantile_routes_the_top_share_of_returns_seen_so_far():
    buf = make(routing=ReturnQuantileRouting(quantile=0.5))
    play(buf, [1.0, 1.0], success=False, tag=1.0)  # return 2, the only one: in its own top half
    play(buf, [0.5], success=False, tag=2.0)  # 0.5 < median(2, 0.5) = 1.25
    play(buf, [3.0, 3.0, 3.0], success=False, tag=3.0)  # 9 >= median(2, 0.5, 9) = 2
    play(buf, [1.0, 0.5], success=True, tag=4.0)  # 1.5 < median(2, 0.5, 9, 1.5) = 1.75, success or not
    assert tags(buf, PRI) == [1.0, 3.0] and tags(buf, INF) == [2.0, 4.0]
    arrays = buf.state_arrays()
    again = make(routing=ReturnQuantileRouting(quantile=0.5))
    again.load_state_arrays(arrays)
    assert again.routing.returns == [2.0, 0.5, 9.0, 1.5]


def test_an_interrupted_episode_is_kept_in_b_inf_on_resume():
    buf = make(routing=EpisodeSuccessRouting())
    play(buf, [1.0], success=True, tag=1.0)
    add(buf, 2.0, tag=2.0)  # the run is interrupted here, mid-episode
    again = make(routing=EpisodeSuccessRouting())
    again.load_state_arrays(buf.state_arrays())
    assert tags(again, PRI) == [1.0] and tags(again, INF) == [2.0] and again.staging.n == 0


def test_routing_rules_by_name():
    assert isinstance(make_routing("episode-success"), EpisodeSuccessRouting)
    assert make_routing("reward", threshold=0.3).threshold == 0.3
    assert make_routing("return-quantile", quantile=0.1).quantile == 0.1
    with pytest.raises(ValueError, match="valid rules: episode-success, return-quantile, reward"):
        make_routing("best-guess")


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
    assert s.draws_from_inf(64, 0, 100, 300) == 0  # first episode: everything from B_Pri
    mid = s.draws_from_inf(64, 100, 100, 300)
    assert mid == round(48 * math.log(101) / math.log(751))
    assert 0 < mid < 48
    assert s.draws_from_inf(64, 750, 100, 300) == 48  # saturated: unbiased
    assert s.draws_from_inf(64, 999, 100, 300) == 48
    assert [s.draws_from_inf(64, e, 100, 300) for e in (1, 10, 100, 500)] == sorted(
        s.draws_from_inf(64, e, 100, 300) for e in (1, 10, 100, 500)
    )


def test_fixed_shares():
    for share, n_inf in ((0.94, 4), (0.8, 13), (0.6, 26), (0.5, 32), (0.2, 51)):
        assert FixedShareSchedule(share).draws_from_inf(64, 0, 10, 10) == n_inf
    with pytest.raises(ValueError):
        FixedShareSchedule(1.5)


def test_batch_composition_is_exact_and_schedule_follows_episodes():
    buf = make(BiasFreeSchedule(saturation_episode=10))
    for _ in range(10):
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


def test_noise_is_as_documented_and_seeded_alone():
    from rl.noise import NOISE_SPECS, make_noise

    a, b = make_noise("ou", seed=7), make_noise("ou", seed=7)
    xs = np.array([a() for _ in range(20000)])
    np.testing.assert_array_equal(xs[:50], np.array([b() for _ in range(50)]))
    raw = np.array([a.base() for _ in range(20000)])  # the process itself, before the clip
    assert abs(raw.std() / a.base.stationary_sd - 1) < 0.05 and abs(a.base.stationary_sd - 0.30) < 0.01
    assert 0.05 < np.mean(np.abs(raw) > 0.5) < 0.15  # the +-0.5 clip binds on about one step in ten
    assert np.abs(xs).max() <= NOISE_SPECS["ou"][2]
    assert abs(np.mean(np.all(xs == 0, axis=1)) - 0.1) < 0.02  # epsilon 0.9: one step in ten unperturbed
    state = np.random.get_state()
    make_noise("gaussian", seed=1)()
    assert np.array_equal(np.random.get_state()[1], state[1])  # numpy's global generator is not touched
