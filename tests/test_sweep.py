"""rl-sweep on a local Ray: kill it part-way, resume without redoing finished runs, report."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml
from helpers_cli import wait_for_rows

from rl.report import load_sweep, table4, table5, write_report
from rl.sweep import SweepSpec, run_sweep

TINY = {
    "algos": ["ddpg", "hm-ddpg"],
    "segments": [3],
    "seeds": [0, 1],
    "episodes": 3,
    "max_steps": 20,
    "checkpoint_every": 2,
    "eval_episodes": 2,
    "noise_episodes": 1,
    "learning_starts": 30,
    "gamma": 0.9,
}


def _sweep_cmd(spec_path, out):
    return [sys.executable, "-m", "rl.cli.sweep", "--spec", str(spec_path), "--out", str(out), "--num-cpus", "1"]


def _wait_until_stable(out, quiet=6.0, limit=60.0):
    t_end, last, t_last = time.time() + limit, None, time.time()
    while time.time() < t_end:
        now = sorted(p.parent.name for p in out.glob("*/result.json"))
        if now != last:
            last, t_last = now, time.time()
        elif time.time() - t_last > quiet:
            return
        time.sleep(0.5)


@pytest.mark.ray
@pytest.mark.training  # trains, and runs Ray
def test_sweep_killed_part_way_resumes_and_reports(tmp_path):
    spec_path = tmp_path / "spec.yaml"
    spec_path.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "sweep"
    with open(tmp_path / "sweep.log", "w") as log:  # a file, not a pipe nobody reads (it would fill and block the sweep)
        proc = subprocess.Popen(_sweep_cmd(spec_path, out), stdout=log, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        deadline = time.time() + 400
        finished = []
        while time.time() < deadline and proc.poll() is None:
            finished = sorted(out.glob("*/result.json"))
            if finished:
                break
            time.sleep(0.5)
        assert finished, "no run finished before the deadline: " + (tmp_path / "sweep.log").read_text()[-3000:]
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep's driver and its process group
        proc.wait(timeout=60)
    # Ray's own daemons notice the dead driver and stop its workers; let that settle.
    _wait_until_stable(out)
    done_before = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/result.json")}
    assert 1 <= len(done_before) < 4

    res = subprocess.run(_sweep_cmd(spec_path, out), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert f"{len(done_before)} skipped" in res.stdout
    after = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/result.json")}
    assert len(after) == 4
    assert all(json.loads(p.read_text())["hp"]["gamma"] == 0.9 for p in out.glob("*/config.json"))
    for name, mtime in done_before.items():
        assert after[name] == mtime, f"{name} was redone"

    runs = load_sweep(out)
    assert len(runs) == 4 and all(len(r.episodes) == 3 for r in runs)
    header, rows = table4(runs, 3, window=2)
    assert header[:3] == ["Method", "1-2", "3-3"] and [r[0] for r in rows] == ["ORI", "HM"]
    header5, rows5 = table5(runs)
    assert [r[2] for r in rows5] == ["ORI", "HM"] and "ou: steps (SD)" in header5
    res = subprocess.run(
        [sys.executable, "-m", "rl.cli.report", str(out), "--window", "2", "--out", str(tmp_path / "report")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert "Table 4" in res.stdout and "IQM" in res.stdout and "P(> ORI)" in res.stdout
    stats = (tmp_path / "report" / "stats_segment3.md").read_text()
    hm = next(line for line in stats.splitlines() if line.startswith("| HM "))
    assert hm.count("[") == 5  # three IQM intervals and the two probabilities of improvement's
    summary = (tmp_path / "report" / "summary.md").read_text()
    assert hm in summary.replace("| 3 | ou | HM ", "| HM ")  # the same row, with its segment and noise
    assert (tmp_path / "report" / "curves_segment3.png").is_file()


@pytest.mark.ray
@pytest.mark.training  # trains, and runs Ray
def test_a_two_noise_sweep_is_reported_noise_by_noise(tmp_path):
    spec = SweepSpec(**{**TINY, "algos": ["ddpg"], "seeds": [0], "noises": ["ou", "gaussian"], "noise_episodes": 0})
    out = tmp_path / "sweep"
    assert len(run_sweep(spec, out, use_ray=False, progress=lambda line: None).done) == 2
    runs = load_sweep(out)
    with pytest.raises(ValueError, match="not pooled"):
        table4(runs, 3, window=2)
    written = write_report(out, tmp_path / "report", window=2)
    assert {"table4_segment3_ou", "table4_segment3_gaussian", "stats_segment3_ou", "stats_segment3_gaussian"} <= set(written)
    report = written["report"].read_text()
    assert "segment 3, trained with ou noise" in report and "segment 3, trained with gaussian noise" in report
    summary = written["summary"].read_text()
    assert "| 3 | ou | ORI |" in summary and "| 3 | gaussian | ORI |" in summary


@pytest.mark.ray
@pytest.mark.training  # trains, and runs Ray
def test_a_failed_run_is_reported_and_the_others_finish(tmp_path):
    spec = SweepSpec(**{**TINY, "algos": ["hm-ddpg"], "seeds": [0, 1, 2], "noise_episodes": 0})
    out = tmp_path / "sweep"
    # A run folder with a damaged checkpoint: resuming it raises inside its Ray task.
    bad = out / "hm-ddpg-segment3-seed1-ou" / "checkpoints" / "ep000002"
    bad.mkdir(parents=True)
    (bad / "params.pt").write_bytes(b"not a tensor file")
    (bad.parent / "latest.json").write_text(json.dumps({"checkpoint": "ep000002", "episodes_done": 2}))
    (bad.parent.parent / "config.json").write_text(json.dumps({}))
    lines = []
    outcome = run_sweep(spec, out, use_ray=True, num_cpus=2, progress=lines.append)
    assert set(outcome.failed) == {"hm-ddpg-segment3-seed1-ou"}
    assert sorted(outcome.done) == ["hm-ddpg-segment3-seed0-ou", "hm-ddpg-segment3-seed2-ou"]
    err = json.loads((out / "hm-ddpg-segment3-seed1-ou" / "error.json").read_text())
    assert err["error"] and "Traceback" in err["traceback"]
    assert any("1 failed" in line for line in lines)


@pytest.mark.ray
@pytest.mark.training  # trains, and runs Ray
def test_sequential_fallback_gives_the_same_outputs(tmp_path):
    spec = SweepSpec(**{**TINY, "algos": ["hm-ddpg"], "seeds": [0], "noise_episodes": 0})
    outcome = run_sweep(spec, tmp_path / "seq", use_ray=False, progress=lambda line: None)
    assert outcome.done == ["hm-ddpg-segment3-seed0-ou"]
    folder = tmp_path / "seq" / "hm-ddpg-segment3-seed0-ou"
    assert {p.name for p in folder.iterdir()} >= {"config.json", "episodes.csv", "checkpoints", "policy.pt", "policy.json", "result.json"}


@pytest.mark.ray
@pytest.mark.training  # trains, and runs Ray
def test_bad_specs_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="valid algorithms"):
        SweepSpec(algos=["dqn"], segments=[2], seeds=[0])
    p = tmp_path / "s.yaml"
    p.write_text("algos: [ddpg]\nsegments: [2]\nseeds: [0]\nepisodez: 3\n")
    with pytest.raises(ValueError, match="unknown keys"):
        SweepSpec.from_yaml(p)
    with pytest.raises(ValueError, match="gamma must be in"):
        SweepSpec(algos=["ddpg"], segments=[2], seeds=[0], gamma=0.0)


# --------------------------------------------------------------------------- bad input and faults


def test_sweep_spec_checked_before_any_run(tmp_path):
    from rl.sweep import SweepSpec

    spec = tmp_path / "spec.yaml"
    spec.write_text("algos: [ddpg]\nsegments: [2]\nseeds: [0]\neval_episodes: 501\n")
    with pytest.raises(ValueError, match="eval_episodes must be from 0 to 500"):
        SweepSpec.from_yaml(spec)


def test_a_sweep_with_another_budget_does_not_count_old_runs(tmp_path, capsys):
    from rl.cli.sweep import main
    from rl.sweep import SweepSpec, cell_config

    old = SweepSpec(algos=["ddpg"], segments=[2], seeds=[0], episodes=200, max_steps=400, gamma=0.9)
    cell = old.cells()[0]
    (tmp_path / cell.name).mkdir()
    (tmp_path / cell.name / "config.json").write_text(json.dumps(cell_config(cell, old).to_dict()))
    (tmp_path / cell.name / "result.json").write_text(json.dumps({"episodes": 200}))
    code = main(
        [
            "--algos",
            "ddpg",
            "--segments",
            "2",
            "--seeds",
            "0",
            "--episodes",
            "1000",
            "--max-steps",
            "400",
            "--gamma",
            "0.9",
            "--no-ray",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "episodes 200 (asked 1000)" in err and "saturation_episode 150 (asked 750)" in err


@pytest.mark.parametrize(
    "text, words",
    [
        ("algos: [ddpg]\nsegments: [2]\nseeds: 3\n", "seeds must be a list of whole numbers"),
        ("algos: [ddpg]\nsegments: [2]\nseeds: [0]\nepisodes: '1000'\n", "episodes must be a whole number"),
        ("algos: ddpg\nsegments: [2]\nseeds: [0]\n", "algos must be a list of names"),
        ("algos: [ddpg]\nsegments: [2]\nseeds: [0]\ngamma: high\n", "gamma must be a number"),
    ],
)
def test_sweep_spec_fields_of_the_wrong_type(tmp_path, text, words):
    from rl.sweep import SweepSpec

    spec = tmp_path / "spec.yaml"
    spec.write_text(text)
    with pytest.raises(ValueError, match=words):
        SweepSpec.from_yaml(spec)


def test_a_sweep_seed_listed_twice_is_refused(tmp_path, capsys):
    from rl.cli.sweep import main

    assert main(["--algos", "ddpg", "--segments", "2", "--seeds", "0,0", "--out", str(tmp_path / "s"), "--no-ray"]) == 2
    assert "seeds lists 0 more than once" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_a_sweep_rerun_with_other_per_run_settings_is_refused(tmp_path, capsys):
    from dataclasses import asdict

    from rl.cli.sweep import main
    from rl.sweep import SweepSpec

    out = tmp_path / "s"
    out.mkdir()
    spec = SweepSpec(algos=["ddpg"], segments=[2], seeds=[0], eval_episodes=500)
    (out / "sweep.json").write_text(json.dumps(asdict(spec)))
    before = (out / "sweep.json").read_text()
    assert main(["--algos", "ddpg", "--segments", "2", "--seeds", "0", "--eval-episodes", "20", "--out", str(out), "--no-ray"]) == 2
    err = capsys.readouterr().err
    assert "eval_episodes: 500 -> 20" in err and "Traceback" not in err
    assert (out / "sweep.json").read_text() == before


@pytest.mark.training  # trains
def test_ctrl_c_stops_an_in_process_sweep_with_checkpoints(tmp_path):
    out = tmp_path / "s"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rl.cli.sweep",
            "--algos",
            "ddpg",
            "--segments",
            "3",
            "--seeds",
            "0,1",
            "--episodes",
            "3000",
            "--max-steps",
            "20",
            "--eval-episodes",
            "1",
            "--noise-episodes",
            "0",
            "--out",
            str(out),
            "--no-ray",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        wait_for_rows(out / "ddpg-segment3-seed0-ou" / "episodes.csv", 4)
        proc.send_signal(signal.SIGINT)
        said, _ = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, said[-2000:]
    assert "run the same command again to resume" in said and "Traceback" not in said
    run = out / "ddpg-segment3-seed0-ou"
    assert (run / "checkpoints" / "latest.json").is_file() and not (run / "error.json").exists()
    assert not (out / "ddpg-segment3-seed1-ou").exists()  # the sweep stopped, it did not go on to the next run


def test_rl_sweep_refuses_an_out_that_is_a_file(tmp_path, capsys):
    from rl.cli.sweep import main

    (tmp_path / "f").write_text("x")
    for out in (tmp_path / "f", tmp_path / "f" / "sub"):
        assert main(["--algos", "ddpg", "--segments", "2", "--seeds", "0", "--out", str(out), "--no-ray"]) == 2
        err = capsys.readouterr().err
        assert "--out folder" in err and "Traceback" not in err
