"""Every planner option settable from the command line and the settings object (#35 item 4):
``--planner-option PLANNER.OPTION=VALUE`` reaches the planner, is recorded in run.json and the
records, binds a resumed run, and a typo, a stray planner or a malformed value is refused."""

import json

import pytest

from planning.cli.compare import main
from planning.compare import ComparisonSettings, SettingsError, load_records


def _run(out, *extra):
    return main(
        ["--segment", "2", "--planners", "rrtconnect,spline", "--trials", "2", "--workers", "1", "--no-progress", "--out", str(out), *extra]
    )


@pytest.mark.slow  # runs plan-compare twice over: make test runs it
def test_an_option_reaches_the_planner_and_is_recorded(tmp_path):
    out = tmp_path / "run"
    assert _run(out, "--planner-option", "rrtconnect.max_checks=3") == 0
    meta, records = load_records(out / "trials.json")
    rrt = [r for r in records if r.planner == "rrtconnect"]
    # 3 checks end the search after its first extension (one that connects the trees at once succeeds)
    assert any(r.failure_kind == "budget_exhausted" and "3 checks" in r.failure for r in rrt), [
        (r.failure, r.collision_checks) for r in rrt
    ]
    assert all(r.success for r in records if r.planner == "spline")  # its own options untouched
    assert "3" in str(meta["planner_settings"]["rrtconnect"])
    assert json.loads((out / "run.json").read_text())["planner_options"] == {"rrtconnect": {"max_checks": 3}}


def test_a_resumed_run_keeps_its_options_and_refuses_others(tmp_path, capsys):
    out = tmp_path / "run"
    assert _run(out, "--planner-option", "rrtconnect.max_checks=3") == 0
    capsys.readouterr()
    assert main(["--resume", str(out), "--no-progress", "--planner-option", "rrtconnect.max_checks=4"]) == 2
    assert "differs from the run's" in capsys.readouterr().err
    assert main(["--resume", str(out), "--no-progress"]) == 0  # nothing left to run: its own options


@pytest.mark.parametrize(
    "option, words",
    [
        ("rrtconnect.max_chekcs=5", "its options: algorithm"),  # a typo lists the planner's options
        ("rrtconect.max_checks=5", "which this run does not plan with"),
        ("rrtconnect", "takes PLANNER.OPTION=VALUE"),
        ("rrtconnect.max_checks=", "takes PLANNER.OPTION=VALUE"),
    ],
)
def test_a_bad_option_is_refused_before_any_work(tmp_path, capsys, option, words):
    out = tmp_path / "run"
    assert _run(out, "--planner-option", option) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and not (out / "trials.json").exists()


def test_the_settings_object_carries_the_options():
    s = ComparisonSettings(1, planner_options={"rrtconnect": {"max_checks": 200000}})
    assert s.options_of("rrtconnect") == {"max_checks": 200000} and s.options_of("rrt") == {}
    assert ComparisonSettings.from_json(s.to_json()) == s
    legacy = {k: v for k, v in s.to_json().items() if k != "planner_options"}  # a run.json from before the field
    assert ComparisonSettings.from_json(legacy).planner_options == {}
    with pytest.raises(SettingsError, match="planner_options"):
        ComparisonSettings(1, planner_options={"rrtconnect": {"max_checks": [1, 2]}})


def test_null_unsets_an_optional_option():
    from planning.cli.compare_options import planner_options

    assert planner_options(["aorrtc.refine_checks=null", "rrtconnect.max_checks=200000", "kto.solver=snopt"]) == {
        "aorrtc": {"refine_checks": None},
        "rrtconnect": {"max_checks": 200000},
        "kto": {"solver": "snopt"},
    }
