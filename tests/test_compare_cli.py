"""plan-compare: the table, the records it writes, and its errors."""

import csv
import sqlite3
import subprocess
import sys

import pytest

from planning.cli.compare import main
from planning.compare import load_records


def test_compare_writes_records_and_sqlite(tmp_path, capsys):
    out = tmp_path / "run"
    html = tmp_path / "replay.html"
    code = main(["--segment", "2", "--planners", "rrtconnect,spline", "--trials", "3", "--seed", "1",
                 "--out", str(out), "--html", str(html), "--no-progress"])
    assert code == 0
    text = capsys.readouterr().out
    assert "rrtconnect" in text and "spline" in text and "plan ms med" in text
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert len(rows) == 6 and {r["planner"] for r in rows} == {"rrtconnect", "spline"}
    meta, records = load_records(out / "trials.json")
    assert meta["segment"] == 2 and len(records) == 6 and records[0].path
    con = sqlite3.connect(out / "benchmark.db")
    try:
        assert con.execute("SELECT count(*) FROM runs").fetchone()[0] == 6
        assert con.execute("SELECT count(*) FROM experiments").fetchone()[0] == 1
        names = {n for (n,) in con.execute("SELECT name FROM plannerConfigs")}
        assert names == {"geometric_rrtconnect", "geometric_spline"}
        solved = con.execute("SELECT solved, time FROM runs r JOIN plannerConfigs p ON r.plannerid = p.id "
                             "WHERE p.name = 'geometric_rrtconnect'").fetchall()
        assert len(solved) == 3 and all(t > 0 for _, t in solved)
    finally:
        con.close()
    page = html.read_text()
    assert len(page) > 100_000 and "<html" in page.lower()


@pytest.mark.parametrize("argv, words", [
    (["--segment", "4"], "valid segments are 1 (A->B), 2 (B->C) and 3 (C->A)"),
    (["--planners", "rrtconnect,warp-drive"], "valid planners: rrtconnect"),
    (["--trials", "0"], "--trials must be at least 1"),
    (["--time-limit", "-1"], "--time-limit must be a positive"),
])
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
