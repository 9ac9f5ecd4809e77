"""RL throughput: env steps per second (one env, a vector of two), replay sampling us per batch,
and training env-steps per second of unmodified stable-baselines3 DDPG against the project's
ddpg and hm-ddpg (rl.fast_ddpg), each alone and two side by side, in the same run.

Targets (issue 11): ddpg at least 2x the env steps/s of unmodified SB3 DDPG per run as sweeps
run them (two side by side on two cores); hm-ddpg within 5 % of ddpg. One run on a shared
machine: compare ratios inside it, not absolutes across machines.

    python benchmarks/bench_rl.py [--steps 3000] [--train-steps 600]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from planning.cell.model import Cell
from rl.env import CellEnv


def env_step_us(env: CellEnv, steps: int) -> float:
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


LEARNERS = ("sb3-ddpg", "sb3-ddpg-1t", "ddpg", "hm-ddpg")


def make_learner(name: str, env: CellEnv):
    """``sb3-ddpg``: stable-baselines3's DDPG exactly as it ships (its replay buffer, torch's
    default thread count), with the project's hyperparameters and noise; ``sb3-ddpg-1t``: the
    same on one torch thread (the code's share of the speed-up); ``ddpg`` and ``hm-ddpg``: the
    project's learners (rl.fast_ddpg, one torch thread)."""
    from rl.algorithms import Hyperparameters, make_model

    hp = Hyperparameters(learning_starts=200, gamma=0.9)
    if not name.startswith("sb3-ddpg"):
        return make_model(name, env, seed=0, hp=hp)
    from stable_baselines3 import DDPG

    from rl.noise import make_noise

    return DDPG(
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
        action_noise=make_noise("ou", 6, exploration=hp.exploration, seed=0),
        policy_kwargs={"net_arch": list(hp.net_arch)},
        seed=0,
        verbose=0,
    )


def training_steps_per_s(name: str, steps: int) -> float:
    """Env steps per second of one learner training on segment 2 (after a warm-up)."""
    import torch

    if name != "sb3-ddpg":
        torch.set_num_threads(1)
    env = CellEnv(2, max_steps=200)
    model = make_learner(name, env)
    model.learn(total_timesteps=300)  # warm-up: learning has started
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def side_by_side(name: str, steps: int, processes: int = 2) -> list[float]:
    """``processes`` fresh processes training ``name`` at once (as a sweep runs them); each one's
    env steps/s."""
    import subprocess
    import sys

    cmd = [sys.executable, __file__, "--worker", name, "--train-steps", str(steps)]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True) for _ in range(processes)]
    return [float(p.communicate()[0].strip().splitlines()[-1]) for p in procs]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--train-steps", type=int, default=600)
    parser.add_argument("--worker", choices=LEARNERS, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker is not None:
        print(training_steps_per_s(args.worker, args.train_steps))
        return
    cell = Cell()
    us = env_step_us(CellEnv(2, cell=cell, max_steps=1000), args.steps)
    print(f"env step (segment 2, no policy), median: {us:.1f} us  ({1e6 / us:.0f} steps/s)")
    print(f"vector of two envs (SyncVectorEnv): {vector_steps_per_s(lambda: CellEnv(2, max_steps=1000), args.steps // 2):.0f} env steps/s")
    print(f"hierarchical replay sampling, batch 64 from 100k transitions: {sampling_us(2000):.1f} us per batch")
    alone: dict[str, list[float]] = {}
    pairs: dict[str, list[float]] = {}
    print("training on segment 2, env steps/s per run (each run a fresh process):", flush=True)
    for _ in range(2):  # interleaved, twice, to even out machine noise
        for name in LEARNERS:
            alone.setdefault(name, []).extend(side_by_side(name, args.train_steps, processes=1))
            pairs.setdefault(name, []).extend(side_by_side(name, args.train_steps, processes=2))
            print(f"  ... {name}: alone {alone[name][-1]:.0f}, side by side {', '.join(f'{x:.0f}' for x in pairs[name][-2:])}", flush=True)
    for name in LEARNERS:
        print(
            f"  {name:9s} alone: {np.median(alone[name]):6.0f}   two side by side: {np.median(pairs[name]):6.0f} each "
            f"(runs: {', '.join(f'{x:.0f}' for x in pairs[name])})"
        )
    base_alone, base_pair = np.median(alone["sb3-ddpg"]), np.median(pairs["sb3-ddpg"])
    print(
        f"speed-up of ddpg over unmodified SB3 DDPG: {np.median(alone['ddpg']) / base_alone:.2f}x alone, "
        f"{np.median(pairs['ddpg']) / base_pair:.2f}x per run with two side by side (how sweeps run)"
    )
    print(
        f"  of which the code (both on one torch thread): {np.median(alone['ddpg']) / np.median(alone['sb3-ddpg-1t']):.2f}x alone, "
        f"{np.median(pairs['ddpg']) / np.median(pairs['sb3-ddpg-1t']):.2f}x side by side"
    )
    print(
        f"hm-ddpg / ddpg training speed: {np.median(pairs['hm-ddpg']) / np.median(pairs['ddpg']):.3f} (side by side), "
        f"{np.median(alone['hm-ddpg']) / np.median(alone['ddpg']):.3f} (alone)"
    )


if __name__ == "__main__":
    main()
