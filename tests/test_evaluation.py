"""rl.evaluation's success under a looser position tolerance: counted on hand-made episodes,
and checked against episodes played again with the env's tolerance really loosened."""

import json
import math
from pathlib import Path

import pytest

import rl.env
from planning.cell.config import DEFAULT_MODEL_DIR
from planning.tasks import POSITION_TOLERANCE
from rl.cli.eval import main as rl_eval_main
from rl.evaluation import EpisodeResult, play_test_set, success_rate_within
from rl.policy import load_policy

SHIPPED_SEGMENT1 = "models/policies/hm-ddpg-segment1"


def _episode(closest_m: float) -> EpisodeResult:
    return EpisodeResult("t", closest_m <= POSITION_TOLERANCE, False, 10, 0.0, closest_position_error=closest_m)


def test_success_within_counts_the_closest_oriented_pose():
    results = [_episode(e) for e in (0.005, 0.012, 0.03, math.inf)]
    assert success_rate_within(results, POSITION_TOLERANCE) == pytest.approx(0.25)
    assert success_rate_within(results, 0.015) == pytest.approx(0.5)
    assert success_rate_within(results, 0.05) == pytest.approx(0.75)  # inf: never met the orientation tolerance
    with pytest.raises(ValueError, match="at least the toolkit's 10 mm"):
        success_rate_within(results, 0.005)
    with pytest.raises(ValueError, match="no episodes"):
        success_rate_within([], 0.02)


@pytest.mark.slow  # seconds of planning or rollouts: make test runs it
def test_success_within_equals_episodes_played_with_the_looser_tolerance(cell, monkeypatch):
    # 100 steps cut the shipped segment-1 policy's approach short on some tasks, so the test
    # set holds episodes that end 10-25 mm from the goal (measured: 15 of 20 succeed at 10 mm).
    policy = load_policy(SHIPPED_SEGMENT1)
    played = play_test_set(policy, 1, episodes=20, max_steps=100, cell=cell)
    assert success_rate_within(played, POSITION_TOLERANCE) == pytest.approx(sum(r.success for r in played) / 20)
    assert 0 < sum(r.success for r in played) < 20
    for tolerance in (0.012, 0.025):
        monkeypatch.setattr(rl.env, "POSITION_TOLERANCE", tolerance)
        again = play_test_set(policy, 1, episodes=20, max_steps=100, cell=cell)
        assert [r.success for r in again] == [r.closest_position_error <= tolerance for r in played]
        assert [r.success for r in again] != [r.success for r in played]  # the looser tolerance changed something


def test_rl_eval_reports_success_within_looser_tolerances(tmp_path, capsys):
    out = tmp_path / "eval.json"
    rc = rl_eval_main(
        [
            "--policy",
            SHIPPED_SEGMENT1,
            "--episodes",
            "5",
            "--max-steps",
            "100",
            "--tolerances-mm",
            "10,25",
            "--json",
            str(out),
            "--no-progress",
        ]
    )
    assert rc == 0
    assert "success within 25 mm" in capsys.readouterr().out
    within = json.loads(out.read_text())["success_within_mm"]
    assert set(within) == {"10", "25"} and within["10"] <= within["25"]
    assert rl_eval_main(["--policy", SHIPPED_SEGMENT1, "--tolerances-mm", "8"]) == 2
    assert "at least the toolkit's 10 mm" in capsys.readouterr().err


# --------------------------------------------------------------------------- bad input and faults


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--episodes", "501"], "--episodes must be from 1 to 500"),
        (["--noise-test", "--noise-episodes", "0"], "argument --noise-episodes: 0 episodes: give 1 to"),
        (["--json", "/proc/no-such-place/eval.json"], "cannot be written"),
    ],
)
def test_rl_eval_checks_its_options_first(argv, words, capsys):
    from rl.cli.eval import main

    assert _exit_code(main, ["--policy", str(DEFAULT_MODEL_DIR / "policies" / "hm-ddpg-segment2"), "--no-progress", *argv]) == 2
    assert words in capsys.readouterr().err


def _exit_code(main, argv) -> int:
    """A command's exit code, whether it returns it or argparse exits with it (bad options)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


def test_rl_eval_refuses_a_negative_seed_and_a_policy_without_provenance(tmp_path, capsys):
    from rl.cli.eval import main

    policies = Path(__file__).resolve().parents[1] / "models" / "policies"
    assert _exit_code(main, ["--policy", str(policies / "hm-ddpg-segment2"), "--seed", "-1"]) == 2
    assert "argument --seed: -1 seed: give 0 to" in capsys.readouterr().err
    for suffix in (".pt", ".json"):
        (tmp_path / f"p{suffix}").write_bytes((policies / f"hm-ddpg-segment2{suffix}").read_bytes())
    meta = json.loads((tmp_path / "p.json").read_text())
    del meta["provenance"]
    (tmp_path / "p.json").write_text(json.dumps(meta))
    assert main(["--policy", str(tmp_path / "p"), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "missing provenance" in err and "Traceback" not in err
