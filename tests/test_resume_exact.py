"""Resume is exact and refuses changed settings (fault round 2, items 8 and 9).

A run interrupted at any checkpoint (episode boundaries only) and resumed gives the same
``episodes.csv`` and policy as the same run uninterrupted; a resume that changes a setting
other than a larger episode budget is refused with the difference named.
"""

import csv
import json
import shutil
import signal
import subprocess
import sys
import time

import pytest
import torch
from helpers_cli import csv_rows, tiny_config, trained_run

from rl.algorithms import Hyperparameters
from rl.checkpoint import CheckpointError
from rl.training import TrainConfig, train


def _config(algo, episodes):
    return TrainConfig(
        segment=2,
        algo=algo,
        episodes=episodes,
        max_steps=30,
        seed=4,
        checkpoint_every=2,
        hp=Hyperparameters(learning_starts=50, net_arch=[16, 16], saturation_episode=3),
    )


def _flat(params, prefix=""):
    out = {}
    for k, v in params.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _same_parameters(a, b) -> bool:
    fa, fb = _flat(a.get_parameters()), _flat(b.get_parameters())
    return fa.keys() == fb.keys() and all(torch.equal(fa[k], fb[k]) if torch.is_tensor(fa[k]) else fa[k] == fb[k] for k in fa)


@pytest.mark.training  # trains
@pytest.mark.parametrize("algo", ["hm-ddpg", "ddpg", "sac"])
def test_resume_from_every_checkpoint_equals_the_uninterrupted_run(tmp_path, algo):
    whole = train(_config(algo, 6), tmp_path / "whole", progress=False)
    train(_config(algo, 2), tmp_path / "pieces", progress=False)  # the checkpoint at episode 2 (inside learning_starts)
    train(_config(algo, 4), tmp_path / "pieces", resume=True, progress=False)  # and at episode 4
    pieces = train(_config(algo, 6), tmp_path / "pieces", resume=True, progress=False)
    assert (tmp_path / "pieces" / "episodes.csv").read_text() == (tmp_path / "whole" / "episodes.csv").read_text()
    assert _same_parameters(whole.model, pieces.model)
    saved = json.loads((tmp_path / "pieces" / "config.json").read_text())
    assert saved["episodes"] == 6
    assert saved["extensions"] == [{"from_episodes": 2, "to_episodes": 4}, {"from_episodes": 4, "to_episodes": 6}]


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.mark.training  # trains
@pytest.mark.parametrize(
    "validation", [["--checkpoint-every", "1000", "--validation-tasks", "0"], ["--checkpoint-every", "4", "--validation-tasks", "3"]]
)  # the best validated iterate exported
def test_ctrl_c_stops_at_the_end_of_the_episode_and_the_resume_is_exact(tmp_path, validation):
    base = [
        sys.executable,
        "-m",
        "rl.cli.train",
        "--segment",
        "3",
        "--algo",
        "hm-ddpg",
        "--episodes",
        "12",
        "--max-steps",
        "30",
        "--seed",
        "3",
        *validation,
        "--eval-episodes",
        "0",
        "--no-progress",
    ]
    whole = subprocess.run([*base, "--out", str(tmp_path / "whole")], capture_output=True, text=True, timeout=600)
    assert whole.returncode == 0, whole.stderr[-2000:]
    out = tmp_path / "cut"
    proc = subprocess.Popen([*base, "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline and not ((out / "episodes.csv").is_file() and len(_rows(out / "episodes.csv")) >= 3):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    assert "checkpoint written at episode" in err and "--resume" in err
    latest = json.loads((out / "checkpoints" / "latest.json").read_text())
    done = latest["episodes_done"]
    rows = _rows(out / "episodes.csv")
    assert 3 <= done < 12 and len(rows) == done  # the checkpoint holds exactly the finished episodes
    state = json.loads((out / "checkpoints" / latest["checkpoint"] / "state.json").read_text())
    assert state["timesteps"] == int(rows[-1]["timesteps"])  # no steps of an unfinished episode in it
    res = subprocess.run([*base, "--out", str(out), "--resume"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    assert (out / "episodes.csv").read_text() == (tmp_path / "whole" / "episodes.csv").read_text()
    assert (out / "policy.pt").read_bytes() == (tmp_path / "whole" / "policy.pt").read_bytes()
    if (tmp_path / "whole" / "validation.csv").is_file():  # validated where the uninterrupted run validated, and nowhere else
        assert (out / "validation.csv").read_text() == (tmp_path / "whole" / "validation.csv").read_text()


@pytest.mark.training  # trains
@pytest.mark.parametrize(
    "argv, words",
    [
        (["--gamma", "0.5"], "hp.gamma: 0.99 -> 0.5"),
        (["--routing", "reward"], "hp.routing: 'episode-success' -> 'reward'"),
        (["--episodes", "1"], "episodes: 3 -> 1 (a resume may only extend the budget)"),
        (["--max-steps", "11"], "max_steps: 10 -> 11"),
        (["--checkpoint-every", "7"], "checkpoint_every: 1 -> 7"),
    ],
)
def test_resume_refuses_changed_settings_and_names_them(tmp_path, capsys, argv, words):
    from rl.cli.train import main

    out = tmp_path / "run"
    first = [
        "--segment",
        "3",
        "--algo",
        "hm-ddpg",
        "--episodes",
        "3",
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
    assert main(first) == 0
    before = (out / "config.json").read_text()
    capsys.readouterr()
    assert main(["--out", str(out), "--resume", "--eval-episodes", "0", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert (out / "config.json").read_text() == before  # nothing recorded


@pytest.mark.training  # trains
def test_resume_takes_the_runs_own_settings_and_may_extend_it(tmp_path, capsys):
    from rl.cli.train import main

    out = tmp_path / "run"
    assert (
        main(
            [
                "--segment",
                "3",
                "--algo",
                "ddpg",
                "--episodes",
                "2",
                "--max-steps",
                "10",
                "--gamma",
                "0.9",
                "--validation-tasks",
                "0",
                "--eval-episodes",
                "0",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    assert main(["--out", str(out), "--resume", "--episodes", "3", "--eval-episodes", "0", "--no-progress"]) == 0
    saved = json.loads((out / "config.json").read_text())
    assert saved["hp"]["gamma"] == 0.9 and saved["max_steps"] == 10 and saved["episodes"] == 3
    assert saved["extensions"] == [{"from_episodes": 2, "to_episodes": 3}]
    assert len(_rows(out / "episodes.csv")) == 3


@pytest.mark.training  # trains
def test_resume_names_a_damaged_config_a_misshapen_memory_and_a_missing_noise(tmp_path, capsys):
    import numpy as np

    from rl.cli.train import main

    out = tmp_path / "run"
    argv = [
        "--segment",
        "3",
        "--algo",
        "hm-ddpg",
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
    resume = ["--out", str(out), "--resume", "--episodes", "3", "--eval-episodes", "0", "--no-progress"]
    good = tmp_path / "good"
    shutil.copytree(out, good)

    (out / "config.json").write_text("{damaged")
    capsys.readouterr()
    assert main(resume) == 2
    err = capsys.readouterr().err
    assert f"{out / 'config.json'} is damaged" in err and "Traceback" not in err

    def restore():
        shutil.rmtree(out)
        shutil.copytree(good, out)

    restore()
    ckpt = out / "checkpoints" / "ep000002"
    with np.load(ckpt / "memory.npz") as m:
        arrays = {k: m[k] for k in m.files}
    arrays["inf_obs"] = arrays["inf_obs"][:, :5]
    np.savez(ckpt / "memory.npz", **arrays)
    shutil.rmtree(out / "checkpoints" / "ep000001")  # no older checkpoint to fall back on
    assert main(resume) == 2
    err = capsys.readouterr().err
    assert f"{ckpt / 'memory.npz'} does not fit" in err and "state.json" not in err

    restore()
    state = json.loads((ckpt / "state.json").read_text())
    del state["noise"]
    (ckpt / "state.json").write_text(json.dumps(state))
    shutil.rmtree(out / "checkpoints" / "ep000001")
    assert main(resume) == 2
    err = capsys.readouterr().err
    assert f"{ckpt / 'state.json'} is damaged (no 'noise' entry)" in err


# --------------------------------------------------------------------------- bad input and faults


@pytest.mark.training  # trains
def test_resume_without_memory_names_the_missing_file(tmp_path):
    out = trained_run(tmp_path)
    (out / "checkpoints" / "ep000003" / "memory.npz").unlink()
    config_before = (out / "config.json").read_text()
    with pytest.raises(CheckpointError, match="memory.npz is missing"):
        train(tiny_config(episodes=5, command="second --resume"), out, resume=True, progress=False)
    assert (out / "config.json").read_text() == config_before  # the failed resume is not in the provenance


@pytest.mark.training  # trains
def test_resume_names_a_damaged_file(tmp_path):
    out = trained_run(tmp_path)
    (out / "checkpoints" / "ep000003" / "params.pt").write_bytes(b"not a tensor file")
    with pytest.raises(CheckpointError, match="ep000003/params.pt is damaged"):
        train(tiny_config(episodes=5), out, resume=True, progress=False)


@pytest.mark.training  # trains
def test_resume_falls_back_to_the_older_checkpoint(tmp_path):
    out = trained_run(tmp_path)
    shutil.rmtree(out / "checkpoints" / "ep000003")  # latest.json now dangles
    res = train(tiny_config(episodes=4, command="again --resume"), out, resume=True, progress=False)
    assert res.episodes == 4
    assert [int(r["episode"]) for r in csv_rows(out / "episodes.csv")] == [1, 2, 3, 4]  # episode 3 trained again
    assert json.loads((out / "config.json").read_text())["command"] == "first && again --resume"
