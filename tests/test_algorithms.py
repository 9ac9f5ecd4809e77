"""The learner registry: every name builds its own learner and memory, and reports by its
paper name, from one table (rl.algorithms.ALGORITHM_SPECS)."""

import pytest

from rl.algorithms import ALGORITHM_SPECS, ALGORITHMS, FIXED_SHARES, algorithm_spec, make_model
from rl.memory import BiasFreeSchedule, FixedShareSchedule, HierarchicalReplayBuffer
from rl.report import RunData, method_label


@pytest.fixture(scope="module")
def env(cell):
    from rl.env import CellEnv

    return CellEnv(2, cell=cell, max_steps=10)


@pytest.mark.parametrize("algo", ALGORITHMS)
def test_every_registered_algorithm_builds_its_own_learner_and_memory(env, algo):
    from stable_baselines3 import PPO, SAC

    from rl.fast_ddpg import FastDDPG

    spec = ALGORITHM_SPECS[algo]
    model = make_model(algo, env, seed=0)
    assert isinstance(model, {"ddpg": FastDDPG, "sac": SAC, "ppo": PPO}[spec.learner])
    buf = getattr(model, "replay_buffer", None)
    assert isinstance(buf, HierarchicalReplayBuffer) == spec.uses_replay_memory
    if algo == "hm-ddpg":
        assert isinstance(buf.schedule, BiasFreeSchedule)
    elif algo in FIXED_SHARES:
        assert isinstance(buf.schedule, FixedShareSchedule) and buf.schedule.priority_share == FIXED_SHARES[algo]
    run = RunData(algo, 2, 0, "ou", [], None, "episode-success" if spec.uses_replay_memory else "")
    assert method_label(run.method, [run]) == spec.paper_name


def test_an_unknown_algorithm_is_refused_with_the_valid_names():
    with pytest.raises(ValueError, match="unknown algorithm 'dqn'; valid algorithms: ddpg, ppo, sac"):
        algorithm_spec("dqn")
