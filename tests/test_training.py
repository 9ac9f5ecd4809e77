"""A short real training run: CSV, checkpoints, resume, Ctrl-C, export and reload."""

import csv
import errno
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
from helpers_cli import csv_rows, fill_disk, small_disk, tiny_config

from planning.files import OutputError, RunFolder
from rl.algorithms import Hyperparameters
from rl.policy import PolicyFileError, export_policy, load_policy
from rl.training import TrainConfig, TrainingRun, train


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def _config(algo="hm-ddpg", episodes=4, **kw):
    return TrainConfig(
        segment=2,
        algo=algo,
        episodes=episodes,
        max_steps=40,
        seed=5,
        checkpoint_every=2,
        hp=Hyperparameters(learning_starts=50, net_arch=[32, 32], saturation_episode=3),
        **kw,
    )


@pytest.mark.training  # trains
def test_train_checkpoint_resume_export(tmp_path):
    out = tmp_path / "run"
    train(_config(episodes=4, command="rl-train --episodes 4"), out, progress=False)
    rows = _rows(out / "episodes.csv")
    assert [int(r["episode"]) for r in rows] == [1, 2, 3, 4]
    assert set(rows[0]) == {
        "episode",
        "steps",
        "return",
        "success",
        "collision",
        "n1",
        "n_pri",
        "n_inf",
        "timesteps",
        "final_position_error",
        "final_orientation_error",
    }
    assert int(rows[0]["n1"]) == 0  # Bias-Free: the first episode draws only from B_Pri
    assert int(rows[-1]["n_pri"]) + int(rows[-1]["n_inf"]) > 0
    latest = json.loads((out / "checkpoints" / "latest.json").read_text())
    assert latest["episodes_done"] == 4
    ckpt = out / "checkpoints" / latest["checkpoint"]
    assert {p.name for p in ckpt.iterdir()} >= {"params.pt", "rng.pt", "state.json", "memory.npz"}
    n_memory = int(rows[-1]["n_pri"]) + int(rows[-1]["n_inf"])
    with np.load(ckpt / "memory.npz", allow_pickle=False) as m:
        assert len(m["pri_rewards"]) + len(m["inf_rewards"]) >= n_memory

    resumed = train(_config(episodes=7, command="rl-train --episodes 7 --resume"), out, resume=True, progress=False)
    assert json.loads((out / "config.json").read_text())["command"] == "rl-train --episodes 4 && rl-train --episodes 7 --resume"
    rows = _rows(out / "episodes.csv")
    assert [int(r["episode"]) for r in rows] == list(range(1, 8))
    assert int(rows[4]["timesteps"]) > int(rows[3]["timesteps"])  # continues the step count
    assert resumed.episodes == 7

    stem = tmp_path / "policy"
    export_policy(resumed.model, stem, {"command": "test", "seed": 5})
    net = load_policy(stem)
    rng = np.random.default_rng(0)
    for _ in range(20):
        obs = rng.uniform(-1, 1, 16).astype(np.float32)
        expected, _ = resumed.model.predict(obs, deterministic=True)
        np.testing.assert_allclose(net.act(obs), expected, atol=1e-5)
    meta = json.loads(stem.with_suffix(".json").read_text())
    assert meta["provenance"]["seed"] == 5 and "torch" in meta["provenance"]["libraries"]
    assert meta["provenance"]["commit"]


@pytest.mark.training  # trains
@pytest.mark.parametrize("algo", ["ddpg", "sac", "ppo"])
def test_baselines_train_and_export_identical_actions(tmp_path, algo):
    result = train(_config(algo=algo, episodes=2), tmp_path / algo, progress=False)
    stem = tmp_path / f"{algo}-policy"
    export_policy(result.model, stem, {"seed": 5})
    net = load_policy(stem)
    obs = np.linspace(-1, 1, 16).astype(np.float32)
    expected, _ = result.model.predict(obs, deterministic=True)
    np.testing.assert_allclose(net.act(obs), expected, atol=1e-5)


@pytest.mark.training  # trains
def test_resume_refuses_a_different_run(tmp_path):
    out = tmp_path / "run"
    train(_config(episodes=2), out, progress=False)
    with pytest.raises(ValueError, match="seed"):
        cfg = _config(episodes=3)
        cfg.seed = 6
        train(cfg, out, resume=True, progress=False)
    with pytest.raises(FileNotFoundError, match="nothing to resume"):
        train(_config(), tmp_path / "empty", resume=True, progress=False)


@pytest.mark.training  # trains
def test_ctrl_c_writes_a_checkpoint_and_the_run_resumes(tmp_path):
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "rl.cli.train",
        "--segment",
        "1",
        "--algo",
        "hm-ddpg",
        "--episodes",
        "40",
        "--max-steps",
        "30",
        "--seed",
        "2",
        "--out",
        str(out),
        "--checkpoint-every",
        "1000",
        "--eval-episodes",
        "0",
        "--no-progress",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline:
        if (out / "episodes.csv").is_file() and len(_rows(out / "episodes.csv")) >= 3:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    assert "--resume" in err
    latest = json.loads((out / "checkpoints" / "latest.json").read_text())
    done = latest["episodes_done"]
    assert 3 <= done < 40 and len(_rows(out / "episodes.csv")) == done
    res = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert [int(r["episode"]) for r in _rows(out / "episodes.csv")] == list(range(1, 41))
    assert (out / "policy.pt").is_file() and (out / "policy.json").is_file()


@pytest.mark.training  # trains
def test_damaged_or_mismatched_policy_files(tmp_path):
    result = train(_config(algo="ddpg", episodes=1), tmp_path / "r", progress=False)
    stem = tmp_path / "p"
    export_policy(result.model, stem, {})
    # Truncated tensor file.
    data = stem.with_suffix(".pt").read_bytes()
    stem.with_suffix(".pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(PolicyFileError, match="cannot be read as plain tensors"):
        load_policy(stem)
    # Shapes that do not match the JSON.
    export_policy(result.model, stem, {})
    meta = json.loads(stem.with_suffix(".json").read_text())
    meta["shapes"][0][1] = 99
    stem.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(PolicyFileError, match="does not match"):
        load_policy(stem)
    # A pickle that would run code is refused, never executed.
    export_policy(result.model, stem, {})
    marker = tmp_path / "executed"

    class Evil:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    torch.save({"layer0.weight": Evil()}, stem.with_suffix(".pt"))
    with pytest.raises(PolicyFileError):
        load_policy(stem)
    assert not marker.exists()
    with pytest.raises(PolicyFileError, match="not found"):
        load_policy(tmp_path / "missing")


@pytest.mark.training  # trains
def test_train_cli_gamma(tmp_path, capsys):
    from rl.cli.train import main

    assert main(["--gamma", "1.5", "--out", str(tmp_path / "bad")]) == 2
    assert "gamma must be in (0, 1]" in capsys.readouterr().err
    out = tmp_path / "run"
    assert (
        main(
            [
                "--segment",
                "3",
                "--episodes",
                "1",
                "--max-steps",
                "5",
                "--gamma",
                "0.9",
                "--eval-episodes",
                "0",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    assert json.loads((out / "config.json").read_text())["hp"]["gamma"] == 0.9
    assert json.loads((out / "policy.json").read_text())["provenance"]["hyperparameters"]["gamma"] == 0.9


@pytest.mark.training  # trains
def test_validation_keeps_the_best_iterate_and_leaves_training_alone(tmp_path):
    plain = train(_config(episodes=4), tmp_path / "plain", progress=False)
    cfg = _config(episodes=4)
    cfg.validation_tasks = 2
    train(cfg, tmp_path / "val", progress=False)
    # Validation rollouts use their own cell, env and tasks: the training stream is unchanged.
    assert _rows(tmp_path / "plain" / "episodes.csv") == _rows(tmp_path / "val" / "episodes.csv")
    val = _rows(tmp_path / "val" / "validation.csv")
    assert [int(r["episode"]) for r in val] == [2, 4] and all(int(r["episodes"]) == 2 for r in val)
    run = TrainingRun(tmp_path / "val", cfg)
    best = run.best()
    assert best["episode"] in (2, 4)
    from rl.validation import better

    numeric = ("episodes", "success_rate", "collision_rate", "steps_mean", "return_mean")
    rows = [{k: float(r[k]) for k in numeric} for r in val]
    assert not any(better(r, {k: float(best[k]) for k in numeric}) for r in rows)  # no validated iterate beats it
    # load_best restores exactly the saved parameters.
    saved = torch.load(tmp_path / "val" / "best" / "params.pt", weights_only=True)
    assert run.load_best(plain.model)["episode"] == best["episode"]
    for name, tensor in saved["policy"].items():
        torch.testing.assert_close(plain.model.get_parameters()["policy"][name], tensor)
    assert not (tmp_path / "plain" / "best").exists() and TrainingRun(tmp_path / "plain", _config()).best() is None


@pytest.mark.training  # trains
def test_validation_tasks_are_not_test_tasks(cell):
    from planning.tasks import TEST_SET_EXCLUSION_RADIUS, load_test_set
    from rl.validation import validation_tasks

    tasks = validation_tasks(cell, 2, 20, seed=0)
    test = np.array([t.spots.reshape(-1) for t in load_test_set(2)])
    for t in tasks:
        assert np.min(np.linalg.norm(test - t.spots.reshape(-1), axis=1)) >= TEST_SET_EXCLUSION_RADIUS
    assert [t.task_id for t in validation_tasks(cell, 2, 3, seed=0)] == [t.task_id for t in tasks[:3]]
    np.testing.assert_array_equal(validation_tasks(cell, 2, 3, seed=0)[2].goal_q, tasks[2].goal_q)


@pytest.mark.training  # trains
def test_validation_results_compare_on_the_same_task_count():
    from rl.validation import better

    a = {"episodes": 50, "success_rate": 0.9, "steps_mean": 80.0}
    assert better(a, None)
    assert not better(a, {"episodes": 50, "success_rate": 0.96, "steps_mean": 90.0})
    assert better(a, {"episodes": 50, "success_rate": 0.9, "steps_mean": 81.0})
    assert not better(a, {"episodes": 50, "success_rate": 0.9, "steps_mean": 80.0})
    assert better(a, {"episodes": 200, "success_rate": 0.96, "steps_mean": 90.0})


@pytest.mark.training  # trains
def test_hm_and_ori_see_the_same_noise_for_a_seed(tmp_path):
    """Step j of episode k gets the same exploration noise under every method of the DDPG
    family for one seed, whatever their replay memories draw and however long their earlier
    episodes were."""
    from rl.algorithms import make_model
    from rl.env import CellEnv

    episodes = {}
    for algo in ("hm-ddpg", "ddpg", "hm1"):
        env = CellEnv(2, max_steps=30)
        model = make_model(algo, env, seed=11, hp=Hyperparameters(learning_starts=40, net_arch=[16, 16]))
        noise, seen = model.action_noise, [[]]

        class Recorded:
            def __init__(self, noise, seen):
                self.noise, self.seen = noise, seen

            def __call__(self):
                self.seen[-1].append(self.noise())
                return self.seen[-1][-1]

            def reset(self):
                self.noise.reset()
                self.seen.append([])

        model.action_noise = Recorded(noise, seen)
        model.learn(total_timesteps=200)  # past learning_starts: the memories sample batches meanwhile
        episodes[algo] = [np.array(e) for e in seen if e]
    n_episodes = min(len(e) for e in episodes.values())
    assert n_episodes >= 3
    for k in range(n_episodes):
        n = min(len(e[k]) for e in episodes.values())
        for algo in ("hm-ddpg", "hm1"):
            np.testing.assert_array_equal(episodes[algo][k][:n], episodes["ddpg"][k][:n])
    assert not np.array_equal(episodes["ddpg"][0][:5], episodes["ddpg"][1][:5])  # episodes differ from each other


@pytest.mark.training  # trains
def test_fast_ddpg_makes_the_same_update_as_sb3_ddpg():
    """rl.fast_ddpg removes overhead, not maths: from the same parameters and the same batches,
    three gradient steps give the same actor, critic and targets as stable-baselines3's DDPG."""
    from stable_baselines3 import DDPG
    from stable_baselines3.common.logger import configure

    from rl.env import CellEnv
    from rl.fast_ddpg import FastDDPG

    env = CellEnv(2, max_steps=30)
    kw = dict(
        learning_rate=1e-3,
        gamma=0.9,
        tau=0.05,
        batch_size=16,
        learning_starts=0,
        buffer_size=1000,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        verbose=0,
    )
    ref, fast = DDPG("MlpPolicy", env, **kw), FastDDPG("MlpPolicy", env, **kw)
    fast.set_parameters(ref.get_parameters(), exact_match=False)
    rng = np.random.default_rng(0)
    for _ in range(64):
        obs, nxt = rng.uniform(-1, 1, (2, 1, 16)).astype(np.float32)
        act, rew = rng.uniform(-1, 1, (1, 6)).astype(np.float32), rng.normal(size=1)
        for m in (ref, fast):
            m.replay_buffer.add(obs, nxt, act, rew, np.array([False]), [{}])
    for m in (ref, fast):
        m.set_logger(configure(None, [""]))
        np.random.seed(5)  # SB3's ReplayBuffer draws its batches from numpy's global generator
        m.train(gradient_steps=3, batch_size=16)
    for name in ("actor", "critic", "actor_target", "critic_target"):
        for a, b in zip(getattr(ref, name).parameters(), getattr(fast, name).parameters()):
            np.testing.assert_allclose(a.detach().numpy(), b.detach().numpy(), rtol=1e-5, atol=1e-6, err_msg=name)
    assert any(
        not np.allclose(a.detach().numpy(), b.detach().numpy())
        for a, b in zip(ref.actor.parameters(), DDPG("MlpPolicy", env, **kw).actor.parameters())
    )  # it did learn


def _same(a, b, where="") -> None:
    """Nested dicts/lists of tensors and numbers are equal, tensor by tensor."""
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    else:
        assert a == b, where


@pytest.mark.training  # trains
@pytest.mark.parametrize("algo", ["hm-ddpg", "sac"])
def test_checkpoint_adapter_round_trip(tmp_path, algo):
    """Every piece of SB3 state the adapter keeps comes back exactly into a freshly built model:
    tensors (policy and optimisers), counters, the replay memory, the noise, the generators."""
    from rl import checkpoint
    from rl.algorithms import make_model
    from rl.env import CellEnv

    config = _config(algo=algo, episodes=3)
    trained = train(config, tmp_path / "run", progress=False).model
    env = CellEnv(2, max_steps=40)
    env.reset(seed=3)
    folder = tmp_path / "ckpt"
    folder.mkdir()
    counters = checkpoint.Counters(3, trained.num_timesteps)
    checkpoint.write(folder, trained, env, counters)
    np_state, torch_state = np.random.get_state(), torch.get_rng_state()

    fresh_env = CellEnv(2, max_steps=40)
    fresh = make_model(algo, fresh_env, seed=99, noise=config.noise, hp=config.hp)
    np.random.seed(1)
    torch.manual_seed(1)
    assert checkpoint.read(folder, fresh, fresh_env) == counters
    _same(trained.get_parameters(), fresh.get_parameters(), "parameters")
    assert fresh.num_timesteps == trained.num_timesteps and fresh._n_updates == trained._n_updates > 0
    assert np.array_equal(np.random.get_state()[1], np_state[1]) and torch.equal(torch.get_rng_state(), torch_state)
    assert fresh.action_space.np_random.bit_generator.state == trained.action_space.np_random.bit_generator.state
    fresh_env.reset(seed=99)  # as SB3's learn() does when it starts: the saved episode's task again
    assert fresh_env.sampler_state() == env.sampler_state() and fresh_env.task.task_id == env.task.task_id
    if algo == "hm-ddpg":
        a, b = trained.replay_buffer.state_arrays(), fresh.replay_buffer.state_arrays()
        assert set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)
        assert fresh.replay_buffer.rng.bit_generator.state == trained.replay_buffer.rng.bit_generator.state
        assert fresh.action_noise.get_state() == trained.action_noise.get_state()
        fresh.action_noise.reset()  # learn() resets the noise as it starts: that reset restores the state
        assert fresh.action_noise.get_state() == trained.action_noise.get_state()
    else:
        n = trained.replay_buffer.pos
        assert fresh.replay_buffer.pos == n > 0
        assert np.array_equal(fresh.replay_buffer.observations[:n], trained.replay_buffer.observations[:n])
        assert torch.equal(fresh.log_ent_coef, trained.log_ent_coef)

    state = json.loads((folder / "state.json").read_text())
    assert state["format"] == checkpoint.FORMAT
    (folder / "state.json").write_text(json.dumps({**state, "format": checkpoint.FORMAT + 1}))
    with pytest.raises(checkpoint.CheckpointError, match=f"format {checkpoint.FORMAT + 1}"):
        checkpoint.read(folder, fresh, fresh_env)


# --------------------------------------------------------------------------- bad input and faults


@pytest.mark.training  # trains
def test_training_into_a_folder_with_a_run_is_refused_and_keeps_it(tmp_path):
    out = tmp_path / "run"
    train(tiny_config(episodes=2, validation_tasks=1, checkpoint_every=2, command="first"), out, progress=False)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with pytest.raises(OutputError, match="already holds a run.*--resume.*--overwrite"):
        train(tiny_config(episodes=2, command="second"), out, progress=False)
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before  # episodes.csv, checkpoints, best/, validation.csv untouched


@pytest.mark.training  # trains
def test_overwrite_replaces_the_whole_previous_run(tmp_path):
    out = tmp_path / "run"
    train(tiny_config(episodes=2, validation_tasks=1, checkpoint_every=2, command="first"), out, progress=False)
    assert (out / "best" / "params.pt").is_file()
    train(tiny_config(episodes=2, command="second"), out, overwrite=True, progress=False)
    assert json.loads((out / "config.json").read_text())["command"] == "second"
    assert not (out / "best").exists() and not (out / "validation.csv").exists()  # nothing of the old run exported
    assert [int(r["episode"]) for r in csv_rows(out / "episodes.csv")] == [1, 2]
    run = TrainingRun(out, tiny_config())
    assert run.latest_checkpoint().name == "ep000002"


@pytest.mark.training  # trains
def test_checkpoints_keep_the_newest_two(tmp_path):
    out = tmp_path / "run"
    train(tiny_config(episodes=4), out, progress=False)
    ckpts = sorted(p.name for p in (out / "checkpoints").glob("ep*"))
    assert ckpts == ["ep000003", "ep000004"]
    assert json.loads((out / "checkpoints" / "latest.json").read_text())["checkpoint"] == "ep000004"


@pytest.mark.training  # trains
def test_a_folder_in_use_is_refused_and_a_stale_lock_is_taken_over(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".lock").write_text(str(sleeper.pid))
        with pytest.raises(OutputError, match=f"in use by another process \\(pid {sleeper.pid}"):
            train(tiny_config(episodes=1), out, progress=False)
        assert not (out / "episodes.csv").exists()
    finally:
        sleeper.kill()
        sleeper.wait()
    # The owner is gone: its lock is stale and the next run takes it over, then removes it.
    train(tiny_config(episodes=1), out, progress=False)
    assert not (out / ".lock").exists()
    with RunFolder(out):  # held here: another process is refused
        code = f"from planning.files import RunFolder; RunFolder({str(out)!r}).acquire()"
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
        assert res.returncode != 0 and f"in use by another process (pid {os.getpid()}" in res.stderr


@pytest.mark.training  # trains
def test_rl_train_cli_refuses_an_existing_run(tmp_path, capsys):
    from rl.cli.train import main

    out = tmp_path / "run"
    argv = [
        "--segment",
        "2",
        "--episodes",
        "1",
        "--max-steps",
        "10",
        "--validation-tasks",
        "0",
        "--eval-episodes",
        "0",
        "--out",
        str(out),
        "--no-progress",
    ]
    assert main(argv) == 0
    csv_before = (out / "episodes.csv").read_text()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "already holds a run" in err and "Traceback" not in err
    assert (out / "episodes.csv").read_text() == csv_before


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--eval-episodes", "501"], "eval_episodes must be from 0 to 500"),
        (["--validation-tasks", "100000"], "validation_tasks must be a whole number from 0 to 1000"),
        (["--seed", str(2**32)], "seed must be a whole number from 0 to 4294967295"),
    ],
)
def test_rl_train_checks_its_options_before_training(tmp_path, capsys, argv, words):
    from rl.cli.train import main

    out = tmp_path / "run"
    assert main(["--episodes", "1", "--out", str(out), "--no-progress", *argv]) == 2
    assert words in capsys.readouterr().err
    assert not out.exists()


def test_best_iterate_without_successes_is_not_the_one_that_collides_soonest():
    from rl.validation import better

    crashes_early = {"episodes": 50, "success_rate": 0.0, "collision_rate": 1.0, "steps_mean": 12.0, "return_mean": -9.0}
    gets_close = {"episodes": 50, "success_rate": 0.0, "collision_rate": 0.0, "steps_mean": 400.0, "return_mean": 30.0}
    assert better(gets_close, crashes_early) and not better(crashes_early, gets_close)
    fast = {"episodes": 50, "success_rate": 0.9, "collision_rate": 0.0, "steps_mean": 60.0, "return_mean": 70.0}
    slow = {"episodes": 50, "success_rate": 0.9, "collision_rate": 0.0, "steps_mean": 90.0, "return_mean": 75.0}
    assert better(fast, slow)


@pytest.mark.training  # trains
def test_rl_train_on_a_full_disk_says_so_and_keeps_its_checkpoint(tmp_path, capsys, monkeypatch):
    from rl.cli.train import main
    from rl.training import TrainConfig, TrainingRun

    with small_disk(tmp_path / "disk", "12m") as disk:
        out = (disk or tmp_path) / "run"
        argv = [
            "--segment",
            "3",
            "--algo",
            "ddpg",
            "--episodes",
            "2",
            "--max-steps",
            "10",
            "--checkpoint-every",
            "1",
            "--validation-tasks",
            "0",
            "--eval-episodes",
            "0",
            "--out",
            str(out),
            "--no-progress",
        ]
        assert main(argv) == 0
        if disk is not None:
            fill_disk(disk, leave=64 * 1024)
        else:
            import rl.checkpoint as ckpt

            def full(*a, **k):
                raise OSError(errno.ENOSPC, "No space left on device", str(out / "checkpoints" / "x" / "params.pt"))

            monkeypatch.setattr(ckpt, "save_tensors", full)
        capsys.readouterr()
        argv[argv.index("--episodes") + 1] = "4"
        assert main([*argv, "--resume"]) == 1
        err = capsys.readouterr().err
        assert "Traceback" not in err and f"could not write to {out}" in err and "--resume" in err
        assert "No space left on device" in err
        run = TrainingRun(out, TrainConfig(segment=3, algo="ddpg", episodes=2))
        assert run.latest_checkpoint() is not None and run.latest_checkpoint().name == "ep000002"


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--routing-threshold", "nan"], "routing_threshold must be a finite number"),
        (["--routing-quantile", "nan"], "routing_quantile must be in (0, 1]"),
        (["--gamma", "nan"], "gamma must be in (0, 1]"),
    ],
)
def test_rl_train_refuses_nan_options(argv, words, tmp_path, capsys):
    from rl.cli.train import main

    assert main([*argv, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()
