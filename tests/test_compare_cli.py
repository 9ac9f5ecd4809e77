"""plan-compare: the table, the records it writes, and its errors."""

import csv
import errno
import io
import json
import signal
import sqlite3
import subprocess
import sys
import time

import pytest
from helpers_cli import compare_cli, csv_rows, fill_disk, small_disk, wait_for_rows

from planning.cli.compare import main
from planning.compare import load_records, run_comparison
from planning.planners import registry


@pytest.mark.slow  # runs plan-compare end to end
def test_compare_writes_records_and_sqlite(tmp_path, capsys):
    out = tmp_path / "run"
    html = tmp_path / "replay.html"
    code = main(
        [
            "--segment",
            "2",
            "--planners",
            "rrtconnect,spline",
            "--trials",
            "3",
            "--seed",
            "1",
            "--out",
            str(out),
            "--html",
            str(html),
            "--no-progress",
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "rrtconnect" in text and "spline" in text and "plan ms med" in text
    rows = list(csv.DictReader(io.StringIO((out / "trials.csv").read_text())))
    assert len(rows) == 6 and {r["planner"] for r in rows} == {"rrtconnect", "spline"}
    meta, records = load_records(out / "trials.json")
    assert meta["segment"] == 2 and len(records) == 6 and records[0].path
    con = sqlite3.connect(out / "benchmark.db")
    try:
        assert con.execute("SELECT count(*) FROM runs").fetchone()[0] == 6
        assert con.execute("SELECT count(*) FROM experiments").fetchone()[0] == 1
        names = {n for (n,) in con.execute("SELECT name FROM plannerConfigs")}
        assert names == {"geometric_rrtconnect", "geometric_spline"}
        solved = con.execute(
            "SELECT solved, time FROM runs r JOIN plannerConfigs p ON r.plannerid = p.id WHERE p.name = 'geometric_rrtconnect'"
        ).fetchall()
        assert len(solved) == 3 and all(t > 0 for _, t in solved)
    finally:
        con.close()
    page = html.read_text()
    assert len(page) > 100_000 and "<html" in page.lower()


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--segment", "4"], "this cell's segments (moves) are 1 (A-to-B), 2 (B-to-C), 3 (C-to-A)"),
        (["--planners", "rrtconnect,warp-drive"], "valid planners: rrtconnect"),
        (["--trials", "0"], "--trials must be at least 1"),
        (["--time-limit", "-1"], "--time-limit must be a positive"),
    ],
)
def test_bad_arguments_exit_non_zero_with_the_valid_choices(argv, words, capsys):
    assert main(argv + ["--no-progress"]) == 2
    assert words in capsys.readouterr().err


@pytest.mark.slow  # a fresh interpreter and seconds of planning
def test_classical_only_run_never_imports_torch(tmp_path):
    code = (
        "import sys\n"
        "from planning.cli.compare import main\n"
        f"rc = main(['--planners', 'rrtconnect', '--trials', '2', '--no-progress', '--out', r'{tmp_path}'])\n"
        "assert rc == 0, rc\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
        "print('ok')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "ok" in res.stdout


# --------------------------------------------------------------------------- bad input and faults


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


@pytest.mark.slow  # runs plan-compare end to end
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
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "planning.cli.compare",
            "--planners",
            "rrtconnect,spline",
            "--trials",
            "300",
            "--no-progress",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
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
    assert len(csv_rows(out / "trials.csv")) == len(records)
    con = sqlite3.connect(out / "benchmark.db")
    try:
        assert con.execute("SELECT count(*) FROM runs").fetchone()[0] == len(records)
    finally:
        con.close()


@pytest.mark.parametrize(
    "make_argv, words",
    [
        (lambda d: ["--out", str(d / "a-file")], "is a file, not a folder"),
        (lambda d: ["--out", "/proc/no-such-place/run"], "cannot be written"),
        (lambda d: ["--out", str(d / "run"), "--html", str(d / "a-file" / "replay.html")], "is a file, not a folder"),
        (lambda d: ["--out", str(d / "run"), "--seed", str(2**63)], "--seed must be an integer from 0"),
    ],
)
def test_plan_compare_checks_its_outputs_before_working(tmp_path, capsys, make_argv, words):
    from planning.cli.compare import main

    (tmp_path / "a-file").write_text("x")
    assert main(["--planners", "spline", "--trials", "1", "--no-progress", *make_argv(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not (tmp_path / "run" / "trials.csv").exists()


@pytest.mark.parametrize("limit", ["1e9", "1e10", "1e300"])
def test_a_time_limit_above_one_day_is_refused(tmp_path, capsys, limit):
    code, cap = compare_cli(["--planners", "rrtconnect", "--trials", "1", "--time-limit", limit, "--out", str(tmp_path / "r")], capsys)
    assert code == 2 and "--time-limit must be at most 86400 s" in cap.err and "Traceback" not in cap.err
    assert not (tmp_path / "r" / "trials.json").exists()


def test_a_planner_named_twice_is_refused(tmp_path, capsys, cell):
    code, cap = compare_cli(["--planners", "rrtconnect,rrtconnect", "--trials", "1", "--out", str(tmp_path / "r")], capsys)
    assert code == 2 and "named more than once: rrtconnect" in cap.err
    with pytest.raises(ValueError, match="named more than once"):
        run_comparison(cell, ["spline", "spline"], segment=2, trials=1, seed=0, time_limit=5.0, simplify=True, progress=False)


@pytest.mark.parametrize("value", ["", ",,,", " , "])
def test_empty_planner_lists_are_refused(tmp_path, capsys, value):
    code, cap = compare_cli(["--planners", value, "--trials", "1", "--out", str(tmp_path / "r")], capsys)
    assert code == 2 and "names no planner" in cap.err


@pytest.mark.parametrize(
    "cli, argv",
    [
        ("planning.cli.compare", ["--out", ""]),
        ("rl.cli.train", ["--out", ""]),
        ("rl.cli.sweep", ["--algos", "ddpg", "--segments", "2", "--seeds", "0", "--out", ""]),
        ("rl.cli.eval", ["--policy", ""]),
        ("rl.cli.report", [""]),
    ],
)
def test_empty_paths_are_refused(cli, argv, capsys):
    import importlib

    with pytest.raises(SystemExit) as exc:
        importlib.import_module(cli).main(argv)
    assert exc.value.code == 2 and "an empty path" in capsys.readouterr().err


@pytest.mark.slow  # seconds of planning in a subprocess
def test_sigkill_during_overwrite_leaves_the_old_set_and_marked_partial_records(tmp_path):
    out = tmp_path / "run"
    assert compare_cli(["--planners", "spline", "--trials", "2", "--out", str(out)])[0] == 0
    old = {name: (out / name).read_bytes() for name in ("trials.csv", "trials.json", "benchmark.db")}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "planning.cli.compare",
            "--planners",
            "rrtconnect,spline",
            "--trials",
            "300",
            "--no-progress",
            "--workers",
            "1",
            "--out",
            str(out),
            "--overwrite",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    partial = out / "trials.partial.csv"
    try:
        wait_for_rows(partial, 4)
    finally:
        proc.kill()
        proc.wait()
    assert {name: (out / name).read_bytes() for name in old} == old  # the old set, whole
    rows = partial.read_text().splitlines()
    assert len(rows) >= 4 and rows[0].startswith("planner,")  # the new run's trials, marked partial
    # A later run refuses the folder (it holds records) unless --overwrite, which replaces all.
    assert compare_cli(["--planners", "spline", "--trials", "1", "--out", str(out)])[0] == 2
    assert compare_cli(["--planners", "spline", "--trials", "1", "--out", str(out), "--overwrite"])[0] == 0
    assert not partial.exists() and len(load_records(out / "trials.json")[1]) == 1


@pytest.mark.slow  # runs plan-compare end to end
def test_overwrite_replaces_a_symlinked_result_file_not_its_target(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    target = tmp_path / "precious.csv"
    target.write_text("not yours to overwrite\n")
    (out / "trials.csv").symlink_to(target)
    (out / "trials.partial.csv").symlink_to(target)
    assert compare_cli(["--planners", "spline", "--trials", "1", "--out", str(out), "--overwrite"])[0] == 0
    assert target.read_text() == "not yours to overwrite\n"
    assert not (out / "trials.csv").is_symlink() and "spline" in (out / "trials.csv").read_text()


@pytest.mark.slow  # seconds of planning in a subprocess
def test_an_interrupted_segment_all_report_says_so(tmp_path):
    out = tmp_path / "all"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "planning.cli.compare",
            "--segment",
            "all",
            "--planners",
            "rrtconnect,spline",
            "--trials",
            "300",
            "--workers",
            "1",
            "--no-progress",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_for_rows(out / "segment-1" / "trials.partial.csv", 4)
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


@pytest.mark.slow  # runs plan-compare end to end
def test_plan_compare_on_a_full_disk_prints_its_table_and_keeps_the_old_files(tmp_path, capsys, monkeypatch):
    with small_disk(tmp_path / "disk", "2m") as disk:
        out = (disk or tmp_path) / "run"
        assert compare_cli(["--planners", "spline", "--trials", "1", "--out", str(out)])[0] == 0
        old = {p.name: p.read_bytes() for p in out.iterdir()}
        if disk is not None:
            fill_disk(disk, leave=16 * 1024)  # the lock and the streamed rows fit, the full set does not
        else:  # no tmpfs here: a writer that finds the disk full
            import planning.compare.writers as writers

            def full(*a, **k):
                raise OSError(errno.ENOSPC, "No space left on device")

            monkeypatch.setattr(writers, "write_sqlite", full)
        code, cap = compare_cli(["--planners", "rrtconnect,spline", "--trials", "8", "--out", str(out), "--overwrite"], capsys)
        assert code == 1, cap.err[-2000:]
        assert "Traceback" not in cap.err and "could not be written to" in cap.err and str(out) in cap.err
        assert "rrtconnect" in cap.out and "spline" in cap.out  # the table is printed all the same
        after = {p.name: p.read_bytes() for p in out.iterdir() if p.name in old and p.name != "run.json"}
        assert after == {k: v for k, v in old.items() if k != "run.json"}
        assert json.loads((out / "run.json").read_text())["trials"] == 8  # beside the new run's streamed records: resumable
