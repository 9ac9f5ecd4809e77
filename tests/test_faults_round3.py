"""Odd input and faults, third round: each ends in a clear message and exit code, with nothing
lost (no traceback)."""

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from planning.cell.config import SHIPPED_CELLS
from planning.cli.compare import main as plan_compare
from planning.cli.regions import main as cell_regions
from planning.cli.tasks import main as cell_tasks
from planning.compare import load_records
from planning.compare.writers import PARTIAL_JSONL
from planning.planners import registry

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("address", [":6379", "garbage", "127.0.0.1:99999", "127.0.0.1:1", "ray://:10001"])
def test_a_bad_ray_address_is_refused_at_once(address, capsys):
    for main in (plan_compare, cell_regions):
        t0 = time.monotonic()
        with pytest.raises(SystemExit) as exit_:
            main(["--address", address])
        assert exit_.value.code == 2 and time.monotonic() - t0 < 30
        err = capsys.readouterr().err
        assert "argument --address:" in err and ("is not a Ray address" in err or "nothing accepts connections" in err)


@pytest.mark.parametrize("listener", ["silent", "http"])
@pytest.mark.slow  # waits out a 5 s probe
def test_an_address_where_something_else_listens_is_refused_within_seconds(listener, capsys):
    """#38 item 10: a port held by a listener that is not a Ray head (one that never answers, an
    HTTP server) is refused before Ray is started, not waited on for minutes."""
    import http.server
    import socket
    import socketserver
    import threading

    if listener == "silent":
        server = socket.socket()
        server.bind(("127.0.0.1", 0))
        server.listen()
        port, stop = server.getsockname()[1], server.close
    else:
        httpd = socketserver.TCPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
        threading.Thread(target=httpd.serve_forever, daemon=True).start()
        port = httpd.server_address[1]

        def stop():
            httpd.shutdown()
            httpd.server_close()

    try:
        for main in (plan_compare, cell_regions):
            t0 = time.monotonic()
            with pytest.raises(SystemExit) as exit_:
                main(["--address", f"127.0.0.1:{port}"])
            assert exit_.value.code == 2 and time.monotonic() - t0 < 30
            err = capsys.readouterr().err
            assert f"127.0.0.1:{port} accepts connections but is no Ray head" in err, err
    finally:
        stop()


def test_a_bad_ray_address_in_the_environment_is_refused(monkeypatch, capsys):
    monkeypatch.setenv("RAY_ADDRESS", "garbage")
    assert plan_compare(["--trials", "1", "--planners", "rrtconnect"]) == 2
    assert "RAY_ADDRESS: 'garbage' is not a Ray address" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cell_regions(["--segment", "1"])
    assert "RAY_ADDRESS: 'garbage' is not a Ray address" in capsys.readouterr().err


@pytest.mark.parametrize("option", ["--workers", "--audit"])
def test_absurd_counts_are_refused(option, capsys):
    with pytest.raises(SystemExit) as exit_:
        cell_regions([option, "99999999999999999999"])
    assert exit_.value.code == 2 and "give 1 to" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        plan_compare(["--workers", "99999999999999999999"])
    assert "give 1 to 1024" in capsys.readouterr().err


@pytest.mark.slow  # runs cell-regions in a subprocess
def test_sigint_during_an_audit_ends_cleanly():
    proc = subprocess.Popen(
        [sys.executable, "-m", "planning.cli.regions", "--segment", "2", "--audit", "60"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    # The cell loaded (Drake reports its checker's contexts), then the audit under way: waiting on
    # the line, not a fixed sleep, so a loaded machine still sends the signal during the audit.
    head = []
    while not any("Allocating contexts" in line for line in head):
        line = proc.stderr.readline()
        if not line:
            break
        head.append(line)
    time.sleep(2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    err = "".join(head) + err
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err and "interrupted" in err


@pytest.mark.parametrize("name", list(SHIPPED_CELLS))
def test_a_cell_folder_that_cannot_take_the_files_is_refused_first(tmp_path, name, capsys):
    d = tmp_path / "cell"
    shutil.copytree(SHIPPED_CELLS[name], d, ignore=shutil.ignore_patterns("policies", "machine_tending", "regions", "test_sets"))
    (d / "test_sets").write_text("not a folder")
    (d / "regions").write_text("not a folder")
    assert cell_tasks(["--models", str(d), "--segment", "1", "--tasks", "2", "--no-progress"]) == 2
    assert "test-set folder" in capsys.readouterr().err
    assert cell_regions(["--models", str(d), "--segment", "1", "--max-regions", "1"]) == 2
    assert "regions folder" in capsys.readouterr().err


def test_a_count_too_large_for_sqlite_fails_that_trial_only(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        plan_compare(
            [
                "--planners",
                "huge,rrtconnect",
                "--trials",
                "2",
                "--workers",
                "1",
                "--no-progress",
                "--out",
                str(out),
                "--register",
                "huge=helpers_planners:HugeCountPlanner",
            ]
        )
        == 0
    )
    _, records = load_records(out / "trials.json")
    huge = [r for r in records if r.planner == "huge"]
    assert [r.failure_kind for r in huge] == ["invalid_output"] * 2 and "stored in SQLite" in huge[0].failure
    assert (out / "benchmark.db").is_file() and any(r.success for r in records if r.planner == "rrtconnect")


def _killed_run(tmp_path) -> Path:
    out = tmp_path / "run"
    assert (
        plan_compare(["--planners", "rrtconnect", "--trials", "3", "--seed", "4", "--workers", "1", "--no-progress", "--out", str(out)])
        == 0
    )
    lines = [json.dumps(r) for r in json.loads((out / "trials.json").read_text())["records"][:1]]
    for f in ("trials.json", "trials.csv", "benchmark.db"):
        (out / f).unlink()
    (out / PARTIAL_JSONL).write_text("\n".join(lines) + "\n")
    return out


@pytest.mark.slow  # runs plan-compare end to end
def test_a_resumed_run_replays_what_it_ran(tmp_path, capsys):
    out = _killed_run(tmp_path)
    html = tmp_path / "replay.html"
    assert plan_compare(["--resume", str(out), "--no-progress", "--html", str(html)]) == 0
    assert html.is_file() and len(load_records(out / "trials.json")[1]) == 3


def test_a_damaged_record_file_is_refused_on_resume(tmp_path, capsys):
    out = _killed_run(tmp_path)
    (out / PARTIAL_JSONL).write_text("[1, 2, 3]\n")
    assert plan_compare(["--resume", str(out), "--no-progress"]) == 2
    assert "not a trial record (a JSON list)" in capsys.readouterr().err
    (out / PARTIAL_JSONL).unlink()
    (out / "trials.json").write_text("[]")
    assert plan_compare(["--resume", str(out), "--no-progress"]) == 2
    assert "is not a plan-compare record file" in capsys.readouterr().err


@pytest.mark.ray  # a local Ray
def test_a_killed_ray_worker_is_replaced_and_its_trial_retried_or_recorded(tmp_path, monkeypatch):
    from planning.cell.model import Cell
    from planning.compare import ComparisonSettings, compare_planners, select_tasks

    cell = Cell()
    monkeypatch.setenv("KILL_MARKERS", str(tmp_path))
    registry.register_planner("killer", "helpers_planners:WorkerKillingPlanner")
    settings = ComparisonSettings(trials=4, seed=2, workers=2)
    tasks = select_tasks(2, 4, 2, cell=cell)
    (tmp_path / f"{tasks[1].task_id}.kill").write_text("once")
    (tmp_path / f"{tasks[2].task_id}.kill").write_text("always")
    result = compare_planners(cell, ["killer"], 2, settings, progress=False)
    by_trial = {r.trial: r for r in result.records}
    assert sorted(by_trial) == [0, 1, 2, 3] and not result.interrupted
    assert by_trial[1].failure_kind != "worker_lost"  # retried on a fresh worker
    assert by_trial[2].failure_kind == "worker_lost" and "died running it 2 times" in by_trial[2].failure
    assert all(by_trial[k].failure_kind != "worker_lost" for k in (0, 3))


def test_two_growths_on_one_regions_folder_are_refused(tmp_path, capsys):
    d = tmp_path / "cell"
    shutil.copytree(SHIPPED_CELLS["machine-tending"], d, ignore=shutil.ignore_patterns("policies"))
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (d / "regions" / ".lock").write_text(str(other.pid))  # a growth under way in another process
        assert cell_regions(["--models", str(d), "--segment", "1", "--restart", "--max-regions", "1"]) == 2
        assert f"is in use by another process (pid {other.pid}" in capsys.readouterr().err
    finally:
        other.kill()
        other.wait()
    assert (d / "regions" / ".lock").read_text() == str(other.pid)  # not taken from a running owner


def test_the_library_reads_no_ray_address_from_the_environment(monkeypatch):
    """#34 item 2: environment variables are read at the edge only: an exported RAY_ADDRESS is
    plan-compare's --address, not a setting the library picks up by itself."""
    from planning.compare import ComparisonSettings

    monkeypatch.setenv("RAY_ADDRESS", "127.0.0.1:1")
    assert ComparisonSettings(trials=1).address is None
