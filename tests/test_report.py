"""rl.report's statistics on hand-made runs (no training): episodes to learn, the two
probabilities of improvement, and how a method that never learns is ranked."""

import json

import numpy as np
import pytest

from rl.report import BOOTSTRAP_REPS, RunData, episodes_to_learn, episodes_to_learn_scores, probability_of_improvement, stats_table

#: Bootstrap resamples: fewer in the fast layer (the point estimates do not depend on them, the
#: intervals' properties tested here hold at any count); the report's full count in the slow one.
REPS = [50, pytest.param(BOOTSTRAP_REPS, marks=pytest.mark.slow, id="full")]


def _run(algo: str, seed: int, learnt_at: int | None, test_success: float, episodes: int = 300) -> RunData:
    """A run whose training episodes all fail until ``learnt_at`` and all succeed after it."""
    first = episodes if learnt_at is None else learnt_at
    rows = [{"episode": i + 1, "success": int(i >= first)} for i in range(episodes)]
    result = {"test_set": {"success_rate": test_success}}
    return RunData(algo, 2, seed, "ou", rows, result, "episode-success" if algo.startswith("hm") else "")


def test_episodes_to_learn_is_the_end_of_the_first_window_at_90_percent():
    run = _run("ddpg", 0, learnt_at=50, test_success=1.0)
    # Episodes 51.. succeed: the 100-episode window ending at episode 140 holds 90 successes.
    assert episodes_to_learn(run) == 140
    assert episodes_to_learn(_run("ddpg", 0, learnt_at=None, test_success=0.0)) is None
    scores = episodes_to_learn_scores([run, _run("ddpg", 1, None, 0.0)], budget=300)
    assert scores.tolist() == [140.0, 301.0]  # never learnt: behind every run that did


@pytest.mark.parametrize("reps", REPS)
def test_probability_of_improvement_counts_ties_half(reps):
    assert probability_of_improvement(np.array([0.9, 0.8]), np.array([0.5, 0.6]), reps=reps)[0] == pytest.approx(1.0)
    assert probability_of_improvement(np.array([0.5, 0.6]), np.array([0.9, 0.8]), reps=reps)[0] == pytest.approx(0.0)
    assert probability_of_improvement(np.array([0.7, 0.7]), np.array([0.7, 0.7]), reps=reps)[0] == pytest.approx(0.5)
    p, lo, hi = probability_of_improvement(np.array([0.9, 0.4, 0.8]), np.array([0.5, 0.6, 0.7]), reps=reps)
    assert p == pytest.approx(6 / 9) and 0.0 <= lo <= p <= hi <= 1.0


@pytest.mark.parametrize("reps", REPS)
def test_stats_table_says_which_method_learns_faster_and_which_tests_better(reps):
    # HM learns sooner on every seed but tests worse on every seed than ORI.
    runs = [_run("ddpg", s, learnt_at=150 + 10 * s, test_success=0.95) for s in range(3)]
    runs += [_run("hm-ddpg", s, learnt_at=60 + 10 * s, test_success=0.5) for s in range(3)]
    runs += [_run("hm1", s, learnt_at=None, test_success=0.0) for s in range(2)]
    header, rows = stats_table(runs, 2, "ou", window=100, reps=reps)
    assert header[-2].startswith("P(> ORI) on test success") and header[-1].startswith("P(faster than ORI")
    by = {r[0]: r for r in rows}
    assert by["ORI"][-2:] == ["-", "-"]
    assert by["HM"][-2].startswith("0.00") and by["HM"][-1].startswith("1.00")
    assert by["HM1"][4].endswith("(2 never)") and by["HM1"][-1].startswith("0.00")


@pytest.mark.parametrize("reps", REPS)
def test_intervals_do_not_depend_on_or_change_numpys_global_generator(reps):
    # rliable 1.2 resamples with np.random.choice whatever random_state it is given (before the
    # fix these scores gave two different P(x > y) intervals over the six global seeds).
    from rl.report import _iqm_interval

    x, y = np.array([0.93, 0.842, 0.71, 0.962, 0.55, 0.88]), np.array([0.6, 0.95, 0.8, 0.99, 0.7, 0.52])
    seen = set()
    for seed in range(6):
        np.random.seed(seed)
        before = np.random.get_state()[1].copy()
        seen.add((_iqm_interval(x, reps=reps), probability_of_improvement(x, y, reps=reps), probability_of_improvement(-x, -y, reps=reps)))
        assert np.array_equal(np.random.get_state()[1], before), "the caller's global generator was moved"
    assert len(seen) == 1


# --------------------------------------------------------------------------- bad input and faults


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
