"""The learned planners in plan-compare: absent policies are reported, present ones roll out."""

import json
import shutil

import numpy as np
import pytest

from planning.cell.config import DEFAULT_MODEL_DIR
from planning.compare import run_comparison
from planning.planners import register_planner
from rl.algorithms import Hyperparameters
from rl.policy import PolicyFileError, export_policy, load_policy
from rl.policy_files import policy_path
from rl.training import TrainConfig, train


def test_absent_policy_is_listed_as_not_run(cell, tmp_path):
    register_planner("tmp-absent", "rl.planner:PolicyPlanner", policy="hm-ddpg", directory=str(tmp_path))
    comparison = run_comparison(
        cell, ["tmp-absent", "rrtconnect"], segment=2, trials=2, seed=0, time_limit=0.5, simplify=True, progress=False
    )
    assert "no trained policy at" in comparison.unavailable["tmp-absent"]
    assert "--segment 2 --algo hm-ddpg --gamma 0.9 --max-steps 400 --export" in comparison.unavailable["tmp-absent"]
    assert {r.planner for r in comparison.records} == {"rrtconnect"}  # no invented row


@pytest.mark.parametrize("planner,segment", [("hm-ddpg", 1), ("hm-ddpg", 2), ("hm-ddpg", 3), ("ddpg", 2)])
def test_shipped_policies_solve_test_tasks_in_plan_compare(cell, planner, segment):
    """The shipped files load, and their rollouts pass the harness's timing and dense checks."""
    assert policy_path(planner, segment).is_file()
    comparison = run_comparison(cell, [planner], segment=segment, trials=6, seed=0, time_limit=0.5, simplify=True, progress=False)
    assert not comparison.unavailable
    recs = comparison.records
    assert len(recs) == 6 and all(r.ik_calls == 0 for r in recs)
    assert sum(r.success for r in recs) >= 5, [r.failure for r in recs]


def test_a_policy_file_rolls_out_and_is_measured_like_any_planner(cell, tmp_path):
    cfg = TrainConfig(
        segment=2,
        algo="ddpg",
        episodes=2,
        max_steps=30,
        seed=0,
        checkpoint_every=10,
        hp=Hyperparameters(learning_starts=20, net_arch=[16, 16]),
    )
    result = train(cfg, tmp_path / "run", progress=False)
    export_policy(result.model, tmp_path / "policies" / "ddpg-segment2", {"seed": 0, "cell_fingerprint": cell.fingerprint})
    register_planner("tmp-ddpg", "rl.planner:PolicyPlanner", policy="ddpg", directory=str(tmp_path / "policies"), max_steps=30)
    comparison = run_comparison(cell, ["tmp-ddpg"], segment=2, trials=3, seed=0, time_limit=0.5, simplify=True, progress=False)
    assert not comparison.unavailable
    recs = comparison.records
    assert len(recs) == 3 and all(r.planner == "tmp-ddpg" for r in recs)
    for r in recs:
        assert r.ik_calls == 0 and r.collision_checks > 0 and np.isfinite(r.planning_time)
        # An untrained policy fails, and says how.
        assert r.success or r.failure.startswith("policy rollout")


# --------------------------------------------------------------------------- bad input and faults


def test_unknown_activation_in_a_policy_file_is_rejected(tmp_path):
    for f in ("hm-ddpg-segment2.pt", "hm-ddpg-segment2.json"):
        shutil.copyfile(DEFAULT_MODEL_DIR / "policies" / f, tmp_path / f)
    js = tmp_path / "hm-ddpg-segment2.json"
    meta = json.loads(js.read_text())
    meta["hidden_activation"] = "swish"
    js.write_text(json.dumps(meta))
    with pytest.raises(PolicyFileError, match="unknown hidden_activation 'swish'"):
        load_policy(tmp_path / "hm-ddpg-segment2")


@pytest.mark.training  # trains
def test_export_names_are_taken_literally(tmp_path, capsys):
    from rl.cli.train import main

    (tmp_path / "a" / "b").mkdir(parents=True)
    for old in ("mypol.pt", "mypol.json"):
        (tmp_path / "a" / "b" / old).write_text("an older policy that must survive")
    stem = tmp_path / "a" / "b" / "mypol.v2"
    argv = [
        "--segment",
        "3",
        "--algo",
        "ddpg",
        "--episodes",
        "1",
        "--max-steps",
        "5",
        "--validation-tasks",
        "0",
        "--eval-episodes",
        "0",
        "--out",
        str(tmp_path / "run"),
        "--export",
        str(stem),
        "--no-progress",
    ]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert f"exported to {stem}.pt and {stem}.json" in out
    assert (tmp_path / "a" / "b" / "mypol.v2.pt").is_file() and (tmp_path / "a" / "b" / "mypol.v2.json").is_file()
    assert (tmp_path / "a" / "b" / "mypol.pt").read_text() == "an older policy that must survive"
    assert (tmp_path / "a" / "b" / "mypol.json").read_text() == "an older policy that must survive"
