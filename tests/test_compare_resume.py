"""plan-compare --resume: an interrupted (Ctrl-C) or killed run continued to the records of an
uninterrupted one, and a resume with other settings refused."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from planning.cli.compare import main
from planning.compare import load_records

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))
from same_records import differences  # noqa: E402

ARGS = ["--planners", "rrtconnect,spline,hm-ddpg", "--trials", "8", "--seed", "3", "--workers", "1", "--no-progress"]


def _start(out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "planning.cli.compare", *ARGS, *extra, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for_trials(out: Path, n: int, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + 240
    path = out / "trials.partial.jsonl"
    while time.monotonic() < deadline and proc.poll() is None:
        if path.is_file() and len(path.read_text().splitlines()) >= n:
            return
        time.sleep(0.05)
    raise AssertionError(f"the run did not reach {n} trials")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole") / "run"
    assert main([*ARGS, "--out", str(out)]) == 0
    return out


@pytest.mark.slow  # two runs of 24 trials
@pytest.mark.parametrize("how", ["sigint", "sigkill"])
def test_an_interrupted_run_resumes_to_the_records_of_an_uninterrupted_one(tmp_path, uninterrupted, how):
    out = tmp_path / "run"
    proc = _start(out)
    try:
        _wait_for_trials(out, 10, proc)
        proc.send_signal(signal.SIGINT if how == "sigint" else signal.SIGKILL)
        _, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    if how == "sigint":
        assert proc.returncode == 130, stderr[-2000:]
        meta, kept = load_records(out / "trials.json")
        assert meta["interrupted"] and 10 <= len(kept) < 24
    else:
        assert proc.returncode == -signal.SIGKILL
        kept = [json.loads(line) for line in (out / "trials.partial.jsonl").read_text().splitlines()]
        assert 10 <= len(kept) < 24
    assert (out / "run.json").is_file()
    assert main(["--resume", str(out), "--no-progress", "--workers", "2"]) == 0  # another worker count is allowed
    meta, records = load_records(out / "trials.json")
    assert not meta["interrupted"] and len(records) == 24
    assert not (out / "trials.partial.jsonl").exists() and not (out / "trials.partial.csv").exists()
    assert differences(uninterrupted, out) == []


@pytest.mark.slow  # runs plan-compare end to end
def test_a_resume_with_other_settings_or_no_run_is_refused(tmp_path, uninterrupted, capsys):
    assert main(["--resume", str(uninterrupted), "--trials", "9"]) == 2
    assert "--trials 9 differs from the run's 8" in capsys.readouterr().err
    assert main(["--resume", str(uninterrupted), "--overwrite"]) == 2
    assert main(["--resume", str(tmp_path)]) == 2
    assert "holds no run.json" in capsys.readouterr().err
    before = (uninterrupted / "trials.json").read_text()
    assert main(["--resume", str(uninterrupted), "--no-progress"]) == 0  # a finished run: nothing to run
    assert json.loads((uninterrupted / "trials.json").read_text())["records"] == json.loads(before)["records"]
