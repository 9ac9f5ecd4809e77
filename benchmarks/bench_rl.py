"""RL throughput: env steps per second (one env, a vector of two), replay sampling us per batch,
and training env-steps per second of hm-ddpg and ddpg in the same run.

Targets (issue 3): env step <= 60 us median without the policy; HM-DDPG's training speed within
10% of plain DDPG's. One run on a shared machine: compare the two learners' ratio, not absolutes.

    python benchmarks/bench_rl.py [--steps 3000] [--train-steps 3000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from planning.cell import TextileCell
from rl.env import TextileCellEnv


def env_step_us(env: TextileCellEnv, steps: int) -> float:
    env.reset(seed=0)
    a = np.zeros(6)
    times = []
    for _ in range(steps):
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(a)
        times.append(time.perf_counter() - t0)
        if term or trunc:
            env.reset()
    return float(np.median(times) * 1e6)


def vector_steps_per_s(cell_factory, steps: int) -> float:
    from gymnasium.vector import SyncVectorEnv

    venv = SyncVectorEnv([cell_factory, cell_factory])
    venv.reset(seed=0)
    actions = np.zeros((2, 6), np.float32)
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.step(actions)
    return 2 * steps / (time.perf_counter() - t0)


def sampling_us(batches: int) -> float:
    from gymnasium import spaces

    from rl.memory import HierarchicalReplayBuffer

    buf = HierarchicalReplayBuffer(10, spaces.Box(-5, 5, (16,), np.float32), spaces.Box(-1, 1, (6,), np.float32), device="cpu", seed=0)
    rng = np.random.default_rng(0)
    for i in range(100_000):
        buf.add(rng.random((1, 16)), rng.random((1, 16)), rng.random((1, 6)), np.array([rng.normal()]), np.array([i % 200 == 199]), [{}])
    t0 = time.perf_counter()
    for _ in range(batches):
        buf.sample(64)
    return (time.perf_counter() - t0) / batches * 1e6


def training_steps_per_s(algo: str, steps: int, cell: TextileCell) -> float:
    from rl.algorithms import Hyperparameters, make_model

    env = TextileCellEnv(2, cell=cell, max_steps=200)
    model = make_model(algo, env, seed=0, hp=Hyperparameters(learning_starts=200))
    model.learn(total_timesteps=300)  # warm-up: learning has started
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--train-steps", type=int, default=3000)
    args = parser.parse_args()
    cell = TextileCell()
    us = env_step_us(TextileCellEnv(2, cell=cell, max_steps=1000), args.steps)
    print(f"env step (segment 2, no policy), median: {us:.1f} us  ({1e6 / us:.0f} steps/s)")
    print(f"vector of two envs (SyncVectorEnv): {vector_steps_per_s(lambda: TextileCellEnv(2, max_steps=1000), args.steps // 2):.0f} env steps/s")
    print(f"hierarchical replay sampling, batch 64 from 100k transitions: {sampling_us(2000):.1f} us per batch")
    rates = {}
    for algo in ("ddpg", "hm-ddpg", "ddpg", "hm-ddpg"):  # interleaved, twice, to even out machine noise
        rates.setdefault(algo, []).append(training_steps_per_s(algo, args.train_steps, cell))
    for algo, r in rates.items():
        print(f"training {algo:8s}: {np.median(r):.0f} env steps/s (runs: {', '.join(f'{x:.0f}' for x in r)})")
    print(f"hm-ddpg / ddpg training speed: {np.median(rates['hm-ddpg']) / np.median(rates['ddpg']):.3f}")


if __name__ == "__main__":
    main()
