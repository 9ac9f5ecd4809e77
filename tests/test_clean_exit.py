"""The benchmark's documented invocation runs, and a process that planned with every OMPL
planner exits without nanobind's leak report."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # runs a benchmark in a subprocess
def test_bench_planning_without_the_parallel_runs_ends_cleanly():
    run = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "bench_planning.py"),
            "--planners",
            "rrtconnect,rrt,rrtstar,prm,aorrtc",
            "--trials",
            "2",
            "--parallel-trials",
            "0",
            "--time-limit",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert "Traceback" not in run.stderr
    assert "aorrtc" in run.stdout and "post/plan" in run.stdout
    assert "leaked" not in run.stderr, run.stderr[-3000:]  # OMPL objects freed before the interpreter exits
    bad = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench_planning.py"), "--parallel-trials", "-1"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert bad.returncode == 2 and "--parallel-trials at least 0" in bad.stderr
