"""The second fault round, tried as a new user would: one test (or a few) per item of issue 22.

Items 1 and 10 (Ray on loopback, Ctrl-C in a sweep) are in ``test_ray_security.py``; item 8
(exact resume) and 9 (resume refuses changed settings) in ``test_resume_exact.py``.
Everything runs the real cell, planners and training on tiny budgets.
"""

import contextlib
import errno
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from planning.compare import load_records, run_comparison
from planning.planners import registry
from planning.tasks import Task, load_test_set

TESTS = Path(__file__).resolve().parent


@pytest.fixture()
def model_copy(tmp_path):
    """The shipped cell folder with its regions, without its policies and test sets."""
    import shutil

    from planning.cell_config import DEFAULT_MODEL_DIR

    d = tmp_path / "models"
    shutil.copytree(DEFAULT_MODEL_DIR, d, ignore=shutil.ignore_patterns("test_sets", "policies"))
    return d


def _compare(argv, capsys=None):
    from planning.cli.compare import main

    code = main(["--no-progress", *argv])
    return code, (capsys.readouterr() if capsys is not None else None)


@contextlib.contextmanager
def small_disk(path: Path, size: str):
    """A tmpfs of ``size`` at ``path`` (root on Linux); None where it cannot be mounted."""
    path.mkdir(parents=True, exist_ok=True)
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                             capture_output=True).returncode == 0 if os.geteuid() == 0 else False
    try:
        yield path if mounted else None
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(path)], capture_output=True)


def _wait_for_rows(path: Path, rows: int, limit: float = 240.0) -> None:
    """Wait until the CSV at ``path`` has ``rows`` lines (its header counted), or ``limit`` s."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline and not (path.is_file() and len(path.read_text().splitlines()) >= rows):
        time.sleep(0.1)


def _fill(folder: Path, leave: int) -> None:
    """Fill the file system of ``folder`` up to ``leave`` bytes."""
    st = os.statvfs(folder)
    free = st.f_bavail * st.f_frsize
    with open(folder / "filler", "wb") as fh:
        with contextlib.suppress(OSError):
            fh.write(b"\0" * max(0, free - leave))


# --------------------------------------------------------------------------- 2. export names


@pytest.mark.slow  # trains
def test_export_names_are_taken_literally(tmp_path, capsys):
    from rl.cli.train import main

    (tmp_path / "a" / "b").mkdir(parents=True)
    for old in ("mypol.pt", "mypol.json"):
        (tmp_path / "a" / "b" / old).write_text("an older policy that must survive")
    stem = tmp_path / "a" / "b" / "mypol.v2"
    argv = ["--segment", "3", "--algo", "ddpg", "--episodes", "1", "--max-steps", "5", "--validation-tasks", "0",
            "--eval-episodes", "0", "--out", str(tmp_path / "run"), "--export", str(stem), "--no-progress"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert f"exported to {stem}.pt and {stem}.json" in out
    assert (tmp_path / "a" / "b" / "mypol.v2.pt").is_file() and (tmp_path / "a" / "b" / "mypol.v2.json").is_file()
    assert (tmp_path / "a" / "b" / "mypol.pt").read_text() == "an older policy that must survive"
    assert (tmp_path / "a" / "b" / "mypol.json").read_text() == "an older policy that must survive"


# --------------------------------------------------------------------------- 3. huge time limits


@pytest.mark.parametrize("limit", ["1e9", "1e10", "1e300"])
def test_a_time_limit_above_one_day_is_refused(tmp_path, capsys, limit):
    code, cap = _compare(["--planners", "rrtconnect", "--trials", "1", "--time-limit", limit, "--out", str(tmp_path / "r")], capsys)
    assert code == 2 and "--time-limit must be at most 86400 s" in cap.err and "Traceback" not in cap.err
    assert not (tmp_path / "r" / "trials.json").exists()


def test_ompl_clamps_a_huge_limit_given_through_the_library(cell):
    from planning.planners.ompl import OmplPlanner

    task = load_test_set(2)[3]
    planner = OmplPlanner(cell, algorithm="rrtconnect")
    res = planner.plan(task, seed=1, time_limit=1e10, simplify=False)
    assert res.path is not None and res.stopped_by == "solution"  # not "no path after one check"


# --------------------------------------------------------------------------- 4. duplicates


def test_a_planner_named_twice_is_refused(tmp_path, capsys, cell):
    code, cap = _compare(["--planners", "rrtconnect,rrtconnect", "--trials", "1", "--out", str(tmp_path / "r")], capsys)
    assert code == 2 and "named more than once: rrtconnect" in cap.err
    with pytest.raises(ValueError, match="named more than once"):
        run_comparison(cell, ["spline", "spline"], segment=2, trials=1, seed=0, time_limit=5.0, simplify=True, progress=False)


def test_a_sweep_seed_listed_twice_is_refused(tmp_path, capsys):
    from rl.cli.sweep import main

    assert main(["--algos", "ddpg", "--segments", "2", "--seeds", "0,0", "--out", str(tmp_path / "s"), "--no-ray"]) == 2
    assert "seeds lists 0 more than once" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("value", ["", ",,,", " , "])
def test_empty_planner_lists_are_refused(tmp_path, capsys, value):
    code, cap = _compare(["--planners", value, "--trials", "1", "--out", str(tmp_path / "r")], capsys)
    assert code == 2 and "names no planner" in cap.err


@pytest.mark.parametrize("cli, argv", [
    ("planning.cli.compare", ["--out", ""]),
    ("rl.cli.train", ["--out", ""]),
    ("rl.cli.sweep", ["--algos", "ddpg", "--segments", "2", "--seeds", "0", "--out", ""]),
    ("rl.cli.eval", ["--policy", ""]),
    ("rl.cli.report", [""]),
])
def test_empty_paths_are_refused(cli, argv, capsys):
    import importlib

    with pytest.raises(SystemExit) as exc:
        importlib.import_module(cli).main(argv)
    assert exc.value.code == 2 and "an empty path" in capsys.readouterr().err


# --------------------------------------------------------------------------- 5. taken names


def test_registering_a_taken_name_is_refused(tmp_path, capsys):
    code, cap = _compare(["--register", "rrtconnect=helpers_planners:FlakyPlanner", "--planners", "rrtconnect",
                          "--trials", "1", "--out", str(tmp_path / "r")], capsys)
    assert code == 2 and "planner name 'rrtconnect' is taken" in cap.err
    assert registry.planner_entry("rrtconnect").target == "planning.planners.ompl:OmplPlanner"
    registry.register_planner("mine", "helpers_planners:FlakyPlanner")
    with pytest.raises(ValueError, match="is taken"):
        registry.register_planner("mine", "helpers_planners:NanKnotPlanner")
    registry.register_planner("mine", "helpers_planners:NanKnotPlanner", replace=True)  # the library's explicit way
    assert registry.planner_entry("mine").target.endswith("NanKnotPlanner")


# --------------------------------------------------------------------------- 6. --overwrite killed part-way


@pytest.mark.slow  # seconds of planning in a subprocess
def test_sigkill_during_overwrite_leaves_the_old_set_and_marked_partial_records(tmp_path):
    out = tmp_path / "run"
    assert _compare(["--planners", "spline", "--trials", "2", "--out", str(out)])[0] == 0
    old = {name: (out / name).read_bytes() for name in ("trials.csv", "trials.json", "benchmark.db")}
    proc = subprocess.Popen([sys.executable, "-m", "planning.cli.compare", "--planners", "rrtconnect,spline", "--trials", "300",
                             "--no-progress", "--workers", "1", "--out", str(out), "--overwrite"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    partial = out / "trials.partial.csv"
    try:
        _wait_for_rows(partial, 4)
    finally:
        proc.kill()
        proc.wait()
    assert {name: (out / name).read_bytes() for name in old} == old  # the old set, whole
    rows = partial.read_text().splitlines()
    assert len(rows) >= 4 and rows[0].startswith("planner,")  # the new run's trials, marked partial
    # A later run refuses the folder (it holds records) unless --overwrite, which replaces all.
    assert _compare(["--planners", "spline", "--trials", "1", "--out", str(out)])[0] == 2
    assert _compare(["--planners", "spline", "--trials", "1", "--out", str(out), "--overwrite"])[0] == 0
    assert not partial.exists() and len(load_records(out / "trials.json")[1]) == 1


def test_overwrite_replaces_a_symlinked_result_file_not_its_target(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    target = tmp_path / "precious.csv"
    target.write_text("not yours to overwrite\n")
    (out / "trials.csv").symlink_to(target)
    (out / "trials.partial.csv").symlink_to(target)
    assert _compare(["--planners", "spline", "--trials", "1", "--out", str(out), "--overwrite"])[0] == 0
    assert target.read_text() == "not yours to overwrite\n"
    assert not (out / "trials.csv").is_symlink() and "spline" in (out / "trials.csv").read_text()


# --------------------------------------------------------------------------- 7. --segment all cut short


@pytest.mark.slow  # seconds of planning in a subprocess
def test_an_interrupted_segment_all_report_says_so(tmp_path):
    out = tmp_path / "all"
    proc = subprocess.Popen([sys.executable, "-m", "planning.cli.compare", "--segment", "all", "--planners", "rrtconnect,spline",
                             "--trials", "300", "--workers", "1", "--no-progress", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_rows(out / "segment-1" / "trials.partial.csv", 4)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr[-2000:]
    report = (out / "report.md").read_text()
    assert "This run was interrupted" in report
    assert "## Segment 1" in report and "**Cut short**: interrupted after" in report
    assert "Segment(s) 2, 3: the run was interrupted before them" in report
    assert "(incomplete: interrupted)" in stdout


# --------------------------------------------------------------------------- 9 (sweeps), 10. rl-sweep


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


@pytest.mark.slow  # trains
def test_ctrl_c_stops_an_in_process_sweep_with_checkpoints(tmp_path):
    out = tmp_path / "s"
    proc = subprocess.Popen([sys.executable, "-m", "rl.cli.sweep", "--algos", "ddpg", "--segments", "3", "--seeds", "0,1",
                             "--episodes", "3000", "--max-steps", "20", "--eval-episodes", "1", "--noise-episodes", "0",
                             "--out", str(out), "--no-ray"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        _wait_for_rows(out / "ddpg-segment3-seed0-ou" / "episodes.csv", 4)
        proc.send_signal(signal.SIGINT)
        said, _ = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, said[-2000:]
    assert "run the same command again to resume" in said and "Traceback" not in said
    run = out / "ddpg-segment3-seed0-ou"
    assert (run / "checkpoints" / "latest.json").is_file() and not (run / "error.json").exists()
    assert not (out / "ddpg-segment3-seed1-ou").exists()  # the sweep stopped, it did not go on to the next run


# --------------------------------------------------------------------------- 11. full disk


def test_plan_compare_on_a_full_disk_prints_its_table_and_keeps_the_old_files(tmp_path, capsys, monkeypatch):
    with small_disk(tmp_path / "disk", "2m") as disk:
        out = (disk or tmp_path) / "run"
        assert _compare(["--planners", "spline", "--trials", "1", "--out", str(out)])[0] == 0
        old = {p.name: p.read_bytes() for p in out.iterdir()}
        if disk is not None:
            _fill(disk, leave=16 * 1024)  # the lock and the streamed rows fit, the full set does not
        else:  # no tmpfs here: a writer that finds the disk full
            import planning.compare.writers as writers

            def full(*a, **k):
                raise OSError(errno.ENOSPC, "No space left on device")

            monkeypatch.setattr(writers, "write_sqlite", full)
        code, cap = _compare(["--planners", "rrtconnect,spline", "--trials", "8", "--out", str(out), "--overwrite"], capsys)
        assert code == 1, cap.err[-2000:]
        assert "Traceback" not in cap.err and "could not be written to" in cap.err and str(out) in cap.err
        assert "rrtconnect" in cap.out and "spline" in cap.out  # the table is printed all the same
        after = {p.name: p.read_bytes() for p in out.iterdir() if p.name in old}
        assert after == old


@pytest.mark.slow  # trains
def test_rl_train_on_a_full_disk_says_so_and_keeps_its_checkpoint(tmp_path, capsys, monkeypatch):
    from rl.cli.train import main
    from rl.training import TrainConfig, TrainingRun

    with small_disk(tmp_path / "disk", "12m") as disk:
        out = (disk or tmp_path) / "run"
        argv = ["--segment", "3", "--algo", "ddpg", "--episodes", "2", "--max-steps", "10", "--checkpoint-every", "1",
                "--validation-tasks", "0", "--eval-episodes", "0", "--out", str(out), "--no-progress"]
        assert main(argv) == 0
        if disk is not None:
            _fill(disk, leave=64 * 1024)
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


# --------------------------------------------------------------------------- 12. clear messages


def _run_cli(module, argv, timeout=120):
    res = subprocess.run([sys.executable, "-m", module, *argv], capture_output=True, text=True, timeout=timeout)
    return res.returncode, res.stdout + res.stderr


@pytest.mark.parametrize("argv, words", [
    (["--port", "-1", "--html", "x.html"], "is not a port number"),
    (["--port", "70000", "--html", "x.html"], "is not a port number"),
    (["--host", "256.1.1.1", "--html", "x.html"], "'256.1.1.1' is not a valid IP address"),
    (["--host", "no-such-host.invalid", "--html", "x.html"], "cannot resolve host 'no-such-host.invalid'"),
])
def test_cell_view_checks_its_server_address(argv, words, tmp_path):
    code, said = _run_cli("planning.cli.cell_view", argv, timeout=60)
    assert code == 2 and words in said and "Traceback" not in said


def test_a_damaged_region_file_is_named(model_copy):
    (model_copy / "regions" / "segment_2.yaml").write_text("iris_regions: [this is: not, a region")
    for extra in (["--audit", "1"], ["--certify-only"]):
        code, said = _run_cli("planning.cli.regions", ["--segment", "2", "--models", str(model_copy), *extra])
        assert code == 2 and "segment_2.yaml cannot be read as IRIS regions" in said and "Traceback" not in said


def test_rl_eval_refuses_a_negative_seed_and_a_policy_without_provenance(tmp_path, capsys):
    from rl.cli.eval import main

    policies = Path(__file__).resolve().parents[1] / "models" / "policies"
    assert main(["--policy", str(policies / "hm-ddpg-segment2"), "--seed", "-1"]) == 2
    assert "--seed must be from 0" in capsys.readouterr().err
    for suffix in (".pt", ".json"):
        (tmp_path / f"p{suffix}").write_bytes((policies / f"hm-ddpg-segment2{suffix}").read_bytes())
    meta = json.loads((tmp_path / "p.json").read_text())
    del meta["provenance"]
    (tmp_path / "p.json").write_text(json.dumps(meta))
    assert main(["--policy", str(tmp_path / "p"), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "missing provenance" in err and "Traceback" not in err


def test_rl_sweep_refuses_an_out_that_is_a_file(tmp_path, capsys):
    from rl.cli.sweep import main

    (tmp_path / "f").write_text("x")
    for out in (tmp_path / "f", tmp_path / "f" / "sub"):
        assert main(["--algos", "ddpg", "--segments", "2", "--seeds", "0", "--out", str(out), "--no-ray"]) == 2
        err = capsys.readouterr().err
        assert "--out folder" in err and "Traceback" not in err


def test_rl_report_names_what_it_cannot_read(tmp_path, capsys):
    from rl.cli.report import main

    (tmp_path / "f").write_text("x")
    assert main([str(tmp_path / "f")]) == 2
    assert "is not a folder" in capsys.readouterr().err
    run = tmp_path / "sweep" / "ddpg-segment2-seed0-ou"
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps({"segment": 2, "algo": "ddpg", "episodes": 1}))
    (run / "episodes.csv").write_text("episode,steps,return,success\n1,3,-1.0,0\n")
    (run / "result.json").write_text("{not json")
    assert main([str(tmp_path / "sweep")]) == 2
    err = capsys.readouterr().err
    assert f"{run / 'result.json'} cannot be read" in err and "Traceback" not in err
    assert main([str(tmp_path / "sweep"), "--out", str(tmp_path / "f" / "report")]) == 2
    assert "--out folder" in capsys.readouterr().err


@pytest.mark.parametrize("argv, words", [
    (["--routing-threshold", "nan"], "routing_threshold must be a finite number"),
    (["--routing-quantile", "nan"], "routing_quantile must be in (0, 1]"),
    (["--gamma", "nan"], "gamma must be in (0, 1]"),
])
def test_rl_train_refuses_nan_options(argv, words, tmp_path, capsys):
    from rl.cli.train import main

    assert main([*argv, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()


# --------------------------------------------------------------------------- 13. kto under load


@pytest.mark.slow  # about a minute of optimisation, twice
def test_kto_outcomes_do_not_move_with_machine_load(cell):
    def run():
        c = run_comparison(cell, ["kto"], segment=2, trials=10, seed=7, time_limit=5.0, simplify=True, progress=False)
        return c.records

    alone = run()
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(3)]
    try:
        loaded = run()
    finally:
        for p in busy:
            p.kill()
            p.wait()
    assert [r.task_id for r in alone] == [r.task_id for r in loaded]
    for a, b in zip(alone, loaded):
        assert (a.success, a.failure_kind, a.stopped_by) == (b.success, b.failure_kind, b.stopped_by), a.task_id
        assert a.stopped_by in ("solution", "budget")  # the wall clock decided nothing
        if a.success:
            np.testing.assert_allclose(np.asarray(a.path), np.asarray(b.path), atol=1e-9)
    # The loaded run was slower: the time limit (5 s) would have decided some of these before.
    assert sum(r.planning_time for r in loaded) > sum(r.planning_time for r in alone)


# --------------------------------------------------------------------------- 14. start equal to goal


def test_a_task_whose_start_is_its_goal_is_refused_at_creation(tmp_path):
    task = load_test_set(2)[0]
    with pytest.raises(ValueError, match="start configuration equals its goal configuration"):
        Task(task.segment, "same", task.goal_q.copy(), task.goal_pose, task.goal_q.copy(), task.bobbin, task.spots)
    # In a test-set file: refused when loaded, naming the file.
    from planning.tasks import test_set_path

    src = test_set_path(2)
    doc = json.loads(src.read_text())
    doc["tasks"][0]["start_q"] = doc["tasks"][0]["goal_q"]
    (tmp_path / src.name).write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=f"{src.name}.*start configuration equals its goal"):
        load_test_set(2, directory=tmp_path)


# --------------------------------------------------------------------------- typed planner contract


def test_unknown_failure_kinds_and_stop_reasons_are_refused_by_name(cell):
    from planning.planners.base import PlanResult

    with pytest.raises(ValueError, match="unknown failure kind 'gave_up'; known: no_path"):
        PlanResult(path=None, planning_time=0.0, failure_kind="gave_up")
    with pytest.raises(ValueError, match="unknown stop reason 'tired'; known: solution, budget, time"):
        PlanResult(path=None, planning_time=0.0, stopped_by="tired")
    registry.register_planner("unknown-kind", "helpers_planners:UnknownKindPlanner")
    c = run_comparison(cell, ["unknown-kind"], segment=2, trials=1, seed=0, time_limit=5.0, simplify=True, progress=False)
    (rec,) = c.records
    assert rec.failure_kind == "invalid_output" and "unknown failure kind 'gave_up_early'" in rec.failure
