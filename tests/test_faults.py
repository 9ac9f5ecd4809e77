"""Bad inputs and faults, as a new user meets them: a clear error, nothing lost, nothing wrong.

One test (or a few) per item of the fault list: the probe's input and the expected error or
the data that must survive. Everything runs the real cell, planners and training on tiny budgets.
"""

import csv
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from planning.cell import TextileCell
from planning.cell_config import DEFAULT_MODEL_DIR
from planning.compare import load_records, run_comparison
from planning.errors import CellModelError, UnknownSegmentError
from planning.files import OutputError, RunFolder
from planning.planners import registry
from planning.tasks import load_test_set
from planning.timing import time_parameterize
from rl.algorithms import Hyperparameters
from rl.policy import PolicyFileError, load_policy
from rl.checkpoint import CheckpointError
from rl.training import TrainConfig, TrainingRun, train

TESTS = Path(__file__).resolve().parent


def _strict_json(path: Path):
    def no_constant(token):
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(Path(path).read_text(), parse_constant=no_constant)


def _config(episodes=3, **kw):
    kw.setdefault("checkpoint_every", 1)
    return TrainConfig(segment=2, algo="hm-ddpg", episodes=episodes, max_steps=20, seed=3,
                       hp=Hyperparameters(learning_starts=30, net_arch=[16, 16], saturation_episode=2), **kw)


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


# --------------------------------------------------------------------------- 1. run folders


@pytest.mark.slow  # trains
def test_training_into_a_folder_with_a_run_is_refused_and_keeps_it(tmp_path):
    out = tmp_path / "run"
    train(_config(episodes=2, validation_tasks=1, checkpoint_every=2, command="first"), out, progress=False)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with pytest.raises(OutputError, match="already holds a run.*--resume.*--overwrite"):
        train(_config(episodes=2, command="second"), out, progress=False)
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before  # episodes.csv, checkpoints, best/, validation.csv untouched


@pytest.mark.slow  # trains
def test_overwrite_replaces_the_whole_previous_run(tmp_path):
    out = tmp_path / "run"
    train(_config(episodes=2, validation_tasks=1, checkpoint_every=2, command="first"), out, progress=False)
    assert (out / "best" / "params.pt").is_file()
    train(_config(episodes=2, command="second"), out, overwrite=True, progress=False)
    assert json.loads((out / "config.json").read_text())["command"] == "second"
    assert not (out / "best").exists() and not (out / "validation.csv").exists()  # nothing of the old run exported
    assert [int(r["episode"]) for r in _rows(out / "episodes.csv")] == [1, 2]
    run = TrainingRun(out, _config())
    assert run.latest_checkpoint().name == "ep000002"


@pytest.mark.slow  # trains
def test_checkpoints_keep_the_newest_two(tmp_path):
    out = tmp_path / "run"
    train(_config(episodes=4), out, progress=False)
    ckpts = sorted(p.name for p in (out / "checkpoints").glob("ep*"))
    assert ckpts == ["ep000003", "ep000004"]
    assert json.loads((out / "checkpoints" / "latest.json").read_text())["checkpoint"] == "ep000004"


@pytest.mark.slow  # trains
def test_a_folder_in_use_is_refused_and_a_stale_lock_is_taken_over(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".lock").write_text(str(sleeper.pid))
        with pytest.raises(OutputError, match=f"in use by another process \\(pid {sleeper.pid}"):
            train(_config(episodes=1), out, progress=False)
        assert not (out / "episodes.csv").exists()
    finally:
        sleeper.kill()
        sleeper.wait()
    # The owner is gone: its lock is stale and the next run takes it over, then removes it.
    train(_config(episodes=1), out, progress=False)
    assert not (out / ".lock").exists()
    with RunFolder(out):  # held here: another process is refused
        code = f"from planning.files import RunFolder; RunFolder({str(out)!r}).acquire()"
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
        assert res.returncode != 0 and f"in use by another process (pid {os.getpid()}" in res.stderr


@pytest.mark.slow  # trains
def test_rl_train_cli_refuses_an_existing_run(tmp_path, capsys):
    from rl.cli.train import main

    out = tmp_path / "run"
    argv = ["--segment", "2", "--episodes", "1", "--max-steps", "10", "--validation-tasks", "0", "--eval-episodes", "0",
            "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    csv_before = (out / "episodes.csv").read_text()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "already holds a run" in err and "Traceback" not in err
    assert (out / "episodes.csv").read_text() == csv_before


# --------------------------------------------------------------------------- 2. paths a planner returns


def test_timing_rejects_nan_waypoints_instead_of_dropping_them(cell):
    h = cell.home
    with pytest.raises(ValueError, match="waypoint 2 is not finite"):
        time_parameterize(np.array([h, h + 0.2, np.full(6, np.nan), h + 0.5]), cell.velocity_limits, cell.acceleration_limits)


def test_bad_paths_are_failed_trials_and_records_are_strict_json(tmp_path, monkeypatch, capsys):
    from planning.cli.compare import main

    monkeypatch.syspath_prepend(str(TESTS))
    bad = {"nan-knot": "NanKnotPlanner", "huge-jump": "HugeJumpPlanner", "wrong-shape": "WrongShapePlanner",
           "empty": "EmptyPathPlanner", "none": "NonePlanner", "negative-time": "NegativeTimePlanner",
           "exits": "ExitingPlanner"}
    argv = []
    for name, cls in bad.items():
        argv += ["--register", f"{name}=helpers_planners:{cls}"]
    out = tmp_path / "run"
    code = main(argv + ["--planners", ",".join(["rrtconnect", *bad]), "--trials", "2", "--seed", "4",
                        "--out", str(out), "--no-progress"])
    assert code == 0
    data = _strict_json(out / "trials.json")  # no NaN tokens
    meta, records = load_records(out / "trials.json")
    by = {}
    for r in records:
        by.setdefault(r.planner, []).append(r)
    assert all(r.success for r in by["rrtconnect"])
    expected = {"nan-knot": "path waypoint 5 is not finite", "huge-jump": "outside its limits",
                "wrong-shape": "shape (n, 6)", "empty": "0 waypoint(s)", "none": "returned NoneType",
                "negative-time": "planning_time must be a finite, non-negative", "exits": "planner raised SystemExit"}
    for name, words in expected.items():
        assert len(by[name]) == 2 and not any(r.success for r in by[name]), name
        assert all(words in r.failure for r in by[name]), (name, by[name][0].failure)
    assert np.isnan(by["none"][0].duration)  # null in the file, NaN again when loaded
    assert data["records"][-1]["duration"] is None


# --------------------------------------------------------------------------- 3. Meshcat


def _listening_addresses(port: int, pid: int | None = None) -> set[str]:
    """Local addresses that process ``pid`` (default this one) or a child listens on at ``port``."""
    from planning.sockets import listening_sockets, process_tree

    return {addr for addr, p, _, _ in listening_sockets(process_tree(pid or os.getpid())) if p == port}


def test_cell_view_serves_on_loopback_only():
    proc = subprocess.Popen([sys.executable, "-m", "planning.cli.cell_view", "--port", "7350"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url = ""
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if "serving the cell at" in line:
                url = line.split(" at ")[1].split()[0]
                break
            if not line and proc.poll() is not None:
                break
        assert url.startswith("http://127.0.0.1:"), url
        port = int(url.rsplit(":", 1)[1].strip("/"))
        assert _listening_addresses(port, proc.pid) == {"127.0.0.1"}
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)


def test_start_meshcat_warns_when_exposed(capsys):
    from planning.viz import start_meshcat

    local = start_meshcat(port=7360)
    assert _listening_addresses(local.port()) == {"127.0.0.1"}
    assert capsys.readouterr().err == ""
    wide = start_meshcat("0.0.0.0", port=7370)
    assert "reachable from other machines" in capsys.readouterr().err
    assert _listening_addresses(wide.port()) == {"0.0.0.0"}
    del local, wide


# --------------------------------------------------------------------------- 4. plug-ins


def test_broken_plugins_and_policy_files_cost_only_their_own_rows(tmp_path, monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(TESTS))
    (tmp_path / "plugin_that_does_not_import.py").write_text("import a_module_that_is_not_there\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    policies = tmp_path / "policies"
    policies.mkdir()
    shutil.copyfile(DEFAULT_MODEL_DIR / "policies" / "hm-ddpg-segment2.pt", policies / "damaged-segment2.pt")
    meta = json.loads((DEFAULT_MODEL_DIR / "policies" / "hm-ddpg-segment2.json").read_text())
    del meta["shapes"]
    (policies / "damaged-segment2.json").write_text(json.dumps(meta))
    registry.register_planner("no-import", "plugin_that_does_not_import:Planner")
    registry.register_planner("no-class", "helpers_planners:NoSuchPlanner")
    registry.register_planner("bad-init", "helpers_planners:BrokenInitPlanner")
    registry.register_planner("bad-prepare", "helpers_planners:BrokenPreparePlanner")
    registry.register_planner("damaged-policy", "rl.planner:PolicyPlanner", policy="damaged", directory=str(policies))
    names = ["no-import", "rrtconnect", "no-class", "bad-init", "bad-prepare", "damaged-policy"]
    cmp = run_comparison(TextileCell(), names, segment=2, trials=2, seed=0, time_limit=0.5, simplify=True, progress=False)
    assert [r.planner for r in cmp.records] == ["rrtconnect", "rrtconnect"]
    assert set(cmp.unavailable) == {"no-import", "no-class", "bad-init", "bad-prepare", "damaged-policy"}
    assert "a_module_that_is_not_there" in cmp.unavailable["no-import"]
    assert "deliberate failure in __init__" in cmp.unavailable["bad-init"]
    assert "deliberate failure in prepare" in cmp.unavailable["bad-prepare"]
    assert "missing shapes" in cmp.unavailable["damaged-policy"]


# --------------------------------------------------------------------------- 5. plan-compare results


@pytest.mark.slow  # seconds of planning
def test_plan_compare_never_replaces_results_silently(tmp_path, monkeypatch, capsys):
    from planning.cli.compare import main

    monkeypatch.chdir(tmp_path)
    argv = ["--planners", "spline", "--trials", "1", "--no-progress"]
    assert main(argv) == 0 and main(argv) == 0  # default folders: one new folder per run
    runs = sorted((tmp_path / "runs" / "plan-compare" / "segment-2-seed-0").iterdir())
    assert len(runs) == 2 and all((r / "trials.json").is_file() for r in runs)
    out = runs[0]
    before = (out / "trials.json").read_bytes()
    capsys.readouterr()
    assert main(argv + ["--out", str(out)]) == 2
    assert "already holds results" in capsys.readouterr().err
    assert (out / "trials.json").read_bytes() == before
    assert main(argv + ["--out", str(out), "--overwrite"]) == 0
    assert load_records(out / "trials.json")[1][0].planner == "spline"


def test_a_run_where_no_planner_could_run_writes_nothing(tmp_path, capsys):
    from planning.cli.compare import main

    out = tmp_path / "run"
    assert main(["--planners", "spline", "--trials", "1", "--out", str(out), "--no-progress"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    registry.register_planner("gone", "no_such_module_anywhere:Planner")
    assert main(["--planners", "gone", "--trials", "1", "--out", str(out), "--overwrite", "--no-progress"]) == 2
    assert "no planner could run, nothing written" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


@pytest.mark.slow  # seconds of planning
def test_sigint_keeps_every_finished_trial(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "planning.cli.compare", "--planners", "rrtconnect,spline", "--trials", "300",
                             "--no-progress", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            csv_path = out / "trials.partial.csv"  # the finished trials, streamed as they finish
            if csv_path.is_file() and len(csv_path.read_text().splitlines()) >= 6:
                break
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr[-2000:]
    assert "interrupted after" in stderr and "Traceback" not in stderr
    meta, records = load_records(out / "trials.json")
    assert meta["interrupted"] and len(records) >= 5 and meta["finished_trials"] == len(records)
    assert len(_rows(out / "trials.csv")) == len(records)
    con = sqlite3.connect(out / "benchmark.db")
    try:
        assert con.execute("SELECT count(*) FROM runs").fetchone()[0] == len(records)
    finally:
        con.close()


# --------------------------------------------------------------------------- 6. outputs checked first


@pytest.mark.parametrize("make_argv, words", [
    (lambda d: ["--out", str(d / "a-file")], "is a file, not a folder"),
    (lambda d: ["--out", "/proc/no-such-place/run"], "cannot be written"),
    (lambda d: ["--out", str(d / "run"), "--html", str(d / "a-file" / "replay.html")], "is a file, not a folder"),
    (lambda d: ["--out", str(d / "run"), "--seed", str(2**63)], "--seed must be an integer from 0"),
])
def test_plan_compare_checks_its_outputs_before_working(tmp_path, capsys, make_argv, words):
    from planning.cli.compare import main

    (tmp_path / "a-file").write_text("x")
    assert main(["--planners", "spline", "--trials", "1", "--no-progress", *make_argv(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not (tmp_path / "run" / "trials.csv").exists()


@pytest.mark.parametrize("argv, words", [
    (["--eval-episodes", "501"], "eval_episodes must be from 0 to 500"),
    (["--validation-tasks", "100000"], "validation_tasks must be a whole number from 0 to 1000"),
    (["--seed", str(2**32)], "seed must be a whole number from 0 to 4294967295"),
])
def test_rl_train_checks_its_options_before_training(tmp_path, capsys, argv, words):
    from rl.cli.train import main

    out = tmp_path / "run"
    assert main(["--episodes", "1", "--out", str(out), "--no-progress", *argv]) == 2
    assert words in capsys.readouterr().err
    assert not out.exists()


def test_sweep_spec_checked_before_any_run(tmp_path):
    from rl.sweep import SweepSpec

    spec = tmp_path / "spec.yaml"
    spec.write_text("algos: [ddpg]\nsegments: [2]\nseeds: [0]\neval_episodes: 501\n")
    with pytest.raises(ValueError, match="eval_episodes must be from 0 to 500"):
        SweepSpec.from_yaml(spec)


# --------------------------------------------------------------------------- 7. Drake's assertions


def test_arguments_that_would_abort_drake_raise_instead(cell, tmp_path):
    from pydrake.math import RigidTransform

    from planning.ik import solve_ik
    from planning.query import EMPTY_QUERY

    with pytest.raises(ValueError, match="influence_distance must be a positive"):
        cell.clearance(cell.home, EMPTY_QUERY, influence_distance=-1)
    with pytest.raises(ValueError, match="X_WT must be finite"):
        solve_ik(cell, RigidTransform(np.array([np.nan, 0.1, 0.2])), EMPTY_QUERY)
    models = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, models, ignore=shutil.ignore_patterns("policies"))
    urdf = models / "ur5_claw.urdf"
    urdf.write_text(urdf.read_text().replace('lower="-3.14159265" upper="3.14159265"', 'lower="3.1" upper="-3.1"', 1))
    with pytest.raises(CellModelError, match="lower limit 3.1 > upper limit -3.1"):
        TextileCell(models)


# --------------------------------------------------------------------------- 8. resume


def _trained(tmp_path, episodes=3):
    out = tmp_path / "run"
    train(_config(episodes=episodes, command="first"), out, progress=False)
    return out


@pytest.mark.slow  # trains
def test_resume_without_memory_names_the_missing_file(tmp_path):
    out = _trained(tmp_path)
    (out / "checkpoints" / "ep000003" / "memory.npz").unlink()
    config_before = (out / "config.json").read_text()
    with pytest.raises(CheckpointError, match="memory.npz is missing"):
        train(_config(episodes=5, command="second --resume"), out, resume=True, progress=False)
    assert (out / "config.json").read_text() == config_before  # the failed resume is not in the provenance


@pytest.mark.slow  # trains
def test_resume_names_a_damaged_file(tmp_path):
    out = _trained(tmp_path)
    (out / "checkpoints" / "ep000003" / "params.pt").write_bytes(b"not a tensor file")
    with pytest.raises(CheckpointError, match="ep000003/params.pt is damaged"):
        train(_config(episodes=5), out, resume=True, progress=False)


@pytest.mark.slow  # trains
def test_resume_falls_back_to_the_older_checkpoint(tmp_path):
    out = _trained(tmp_path)
    shutil.rmtree(out / "checkpoints" / "ep000003")  # latest.json now dangles
    res = train(_config(episodes=4, command="again --resume"), out, resume=True, progress=False)
    assert res.episodes == 4
    assert [int(r["episode"]) for r in _rows(out / "episodes.csv")] == [1, 2, 3, 4]  # episode 3 trained again
    assert json.loads((out / "config.json").read_text())["command"] == "first && again --resume"


# --------------------------------------------------------------------------- 9. models


@pytest.fixture()
def model_copy(tmp_path):
    d = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, d, ignore=shutil.ignore_patterns("policies"))
    return d


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


@pytest.mark.parametrize("file, old, new, words", [
    ("cell.yaml", "acceleration_limits: [4.0,", "acceleration_limits: [0.0,", "acceleration limit 0.0"),
    ("ur5_claw.urdf", 'velocity="3.14159265"', 'velocity="-1"', "velocity limit -1;"),
    ("cell.yaml", "home_deg: [150.0,", "home_deg: [200.0,", "home pose is unusable"),
    ("cell.yaml", "home_deg: [150.0, -100.0, 35.0", "home_deg: [150.0, -80.0, 35.0", "is in collision"),
])
def test_unusable_models_are_rejected(model_copy, file, old, new, words):
    _edit(model_copy / file, old, new)
    with pytest.raises(CellModelError, match=words):
        TextileCell(model_copy)


def test_a_cell_from_another_folder_uses_its_own_test_sets(model_copy):
    data = json.loads((model_copy / "test_sets" / "segment_2.json").read_text())
    data["tasks"] = data["tasks"][:3]
    (model_copy / "test_sets" / "segment_2.json").write_text(json.dumps(data))
    cell = TextileCell(model_copy)
    cmp = run_comparison(cell, ["spline"], segment=2, trials=3, seed=0, time_limit=0.5, simplify=True, progress=False)
    assert {t.task_id for t in cmp.tasks} == {t["task_id"] for t in data["tasks"]}
    with pytest.raises(ValueError, match="between 1 and 3"):
        run_comparison(cell, ["spline"], segment=2, trials=4, seed=0, time_limit=0.5, simplify=True, progress=False)
    shutil.rmtree(model_copy / "test_sets")
    with pytest.raises(FileNotFoundError, match=f"{model_copy}/test_sets/segment_2.json"):
        run_comparison(cell, ["spline"], segment=2, trials=1, seed=0, time_limit=0.5, simplify=True, progress=False)


# --------------------------------------------------------------------------- 10. smaller


def test_a_sweep_with_another_budget_does_not_count_old_runs(tmp_path, capsys):
    from rl.cli.sweep import main
    from rl.sweep import SweepSpec, cell_config

    old = SweepSpec(algos=["ddpg"], segments=[2], seeds=[0], episodes=200, max_steps=400, gamma=0.9)
    cell = old.cells()[0]
    (tmp_path / cell.name).mkdir()
    (tmp_path / cell.name / "config.json").write_text(json.dumps(cell_config(cell, old).to_dict()))
    (tmp_path / cell.name / "result.json").write_text(json.dumps({"episodes": 200}))
    code = main(["--algos", "ddpg", "--segments", "2", "--seeds", "0", "--episodes", "1000", "--max-steps", "400",
                 "--gamma", "0.9", "--no-ray", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert "episodes 200 (asked 1000)" in err and "saturation_episode 150 (asked 750)" in err


@pytest.mark.parametrize("text, words", [
    ("algos: [ddpg]\nsegments: [2]\nseeds: 3\n", "seeds must be a list of whole numbers"),
    ("algos: [ddpg]\nsegments: [2]\nseeds: [0]\nepisodes: '1000'\n", "episodes must be a whole number"),
    ("algos: ddpg\nsegments: [2]\nseeds: [0]\n", "algos must be a list of names"),
    ("algos: [ddpg]\nsegments: [2]\nseeds: [0]\ngamma: high\n", "gamma must be a number"),
])
def test_sweep_spec_fields_of_the_wrong_type(tmp_path, text, words):
    from rl.sweep import SweepSpec

    spec = tmp_path / "spec.yaml"
    spec.write_text(text)
    with pytest.raises(ValueError, match=words):
        SweepSpec.from_yaml(spec)


def test_best_iterate_without_successes_is_not_the_one_that_collides_soonest():
    from rl.validation import better

    crashes_early = {"episodes": 50, "success_rate": 0.0, "collision_rate": 1.0, "steps_mean": 12.0, "return_mean": -9.0}
    gets_close = {"episodes": 50, "success_rate": 0.0, "collision_rate": 0.0, "steps_mean": 400.0, "return_mean": 30.0}
    assert better(gets_close, crashes_early) and not better(crashes_early, gets_close)
    fast = {"episodes": 50, "success_rate": 0.9, "collision_rate": 0.0, "steps_mean": 60.0, "return_mean": 70.0}
    slow = {"episodes": 50, "success_rate": 0.9, "collision_rate": 0.0, "steps_mean": 90.0, "return_mean": 75.0}
    assert better(fast, slow)


def test_unknown_activation_in_a_policy_file_is_rejected(tmp_path):
    for f in ("hm-ddpg-segment2.pt", "hm-ddpg-segment2.json"):
        shutil.copyfile(DEFAULT_MODEL_DIR / "policies" / f, tmp_path / f)
    js = tmp_path / "hm-ddpg-segment2.json"
    meta = json.loads(js.read_text())
    meta["hidden_activation"] = "swish"
    js.write_text(json.dumps(meta))
    with pytest.raises(PolicyFileError, match="unknown hidden_activation 'swish'"):
        load_policy(tmp_path / "hm-ddpg-segment2")


def test_segment_must_be_a_whole_number():
    for bad in (2.5, True, "2.5"):
        with pytest.raises(UnknownSegmentError):
            load_test_set(bad)
    assert len(load_test_set(2.0)) == 500


@pytest.mark.parametrize("argv, words", [
    (["--episodes", "501"], "--episodes must be from 1 to 500"),
    (["--noise-test", "--noise-episodes", "0"], "--noise-episodes must be from 1 to 500"),
    (["--json", "/proc/no-such-place/eval.json"], "cannot be written"),
])
def test_rl_eval_checks_its_options_first(argv, words, capsys):
    from rl.cli.eval import main

    assert main(["--policy", str(DEFAULT_MODEL_DIR / "policies" / "hm-ddpg-segment2"), "--no-progress", *argv]) == 2
    assert words in capsys.readouterr().err
