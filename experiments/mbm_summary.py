"""The MotionBenchMaker results page: one table per robot, a row per problem set and planner,
from ``plan-compare --segment all`` runs of imported cells, beside VAMP's published figures.

    python experiments/mbm_summary.py ROBOT=RUN_DIR [ROBOT=RUN_DIR ...] > docs/results/motionbenchmaker.md

``RUN_DIR`` is a ``--segment all`` output folder (``segment-N/trials.json`` and ``run.json``) of
a cell made by ``cell-import mbm --robot ROBOT``; a robot may have several (the budgeted tree
planners on every problem, the slower ones on a few), each a table of its own. Planners a run
could not run are listed with their reason.
"""

from __future__ import annotations

import collections
import json
import sys
from pathlib import Path

import numpy as np

from planning.compare import load_records
from planning.compare.summary import wilson_interval

#: VAMP's published reference (its resources/README.md, RRT-Connect, one AMD Ryzen 9 7950X core):
#: solved, valid, total problems over the seven sets, and the median planning time (us).
VAMP = {"panda": (699, 699, 700, 35.0), "ur5": (608, 608, 700, 39.0)}
INVALID = {"invalid_start", "invalid_goal"}
#: Where the page is written (its links are relative to it).
PAGE_DIR = Path("docs/results")


def _table(robot: str, run: Path) -> list[str]:
    spec = json.loads((run / "run.json").read_text())
    import os

    self_margin = spec.get("planning_self_margin")
    if self_margin is None and (run / "cell.yaml").is_file():  # a run.json from before the key: the run's cell.yaml
        import yaml

        self_margin = (yaml.safe_load((run / "cell.yaml").read_text()) or {}).get("planning_self_margin", 0.0)
    options = "".join(
        f" --planner-option {name}.{key}={value}"
        for name, given in (spec.get("planner_options") or {}).items()
        for key, value in given.items()
    )
    margins = f"planning margin {1e3 * spec['planning_margin']:g} mm, {1e3 * float(self_margin or 0.0):g} mm between the arm's links"

    report = run / "report.md"
    lines = [
        f"## {robot}: {', '.join(spec['planners'])}, {spec['trials']} problems a set",
        "",
        *(
            [f"[The run's report]({os.path.relpath(report, PAGE_DIR)}): each set's table, its common-task medians and plot.", ""]
            if report.is_file()
            else []
        ),
        f"`plan-compare --models <cell-import mbm --robot {robot}> --segment all --trials {spec['trials']} --seed {spec['seed']} "
        f"--planners {','.join(spec['planners'])}{options}` (cell fingerprint {spec['cell_fingerprint']}; {margins}); per set: the planner's successes "
        "among the problems whose start and goal are free, every success certified; the problems invalid in the imported geometry; "
        "the failures by kind.",
        "",
        "| set | planner | success of valid [95 % Wilson] | certified | invalid | plan ms median | failures |",
        "|---|---|---|---|---|---|---|",
    ]
    totals: dict[str, list[int]] = collections.defaultdict(lambda: [0, 0])
    times: dict[str, list[float]] = collections.defaultdict(list)
    unavailable: dict[str, str] = {}
    done = [p for p in run.glob("segment-*") if p.is_dir() and (p / "trials.json").is_file()]
    for folder in sorted(done, key=lambda p: int(p.name.split("-")[1])):
        meta, records = load_records(folder / "trials.json")
        move = _move_name(run, int(folder.name.split("-")[1]))
        for planner, reason in (meta.get("unavailable") or {}).items():
            unavailable.setdefault(planner, reason)
        for planner in spec["planners"]:
            if planner in (meta.get("unavailable") or {}):
                continue
            rs = [r for r in records if r.planner == planner]
            invalid = sum(r.failure_kind in INVALID for r in rs)
            valid = [r for r in rs if r.failure_kind not in INVALID]
            ok = sum(r.success for r in valid)
            lo, hi = wilson_interval(ok, len(valid))
            kinds = collections.Counter(r.failure_kind for r in valid if not r.success)
            plan = [r.planning_time * 1e3 for r in valid if r.success]
            times[planner] += plan
            totals[planner][0] += ok
            totals[planner][1] += len(valid)
            lines.append(
                f"| {move} | {planner} | {ok}/{len(valid)} ({ok / max(len(valid), 1):.0%}) [{lo:.0%}-{hi:.0%}] | "
                f"{sum(r.certified for r in valid if r.success)}/{ok} | {invalid} | {np.median(plan) if plan else float('nan'):.1f} | "
                f"{', '.join(f'{k} {v}' for k, v in kinds.most_common()) or '-'} |"
            )
    solved, valid, total, median = VAMP[robot]
    lines += ["", "| all sets | planner | solved / valid | plan ms median |", "|---|---|---|---|"]
    for planner, (ok, n) in totals.items():
        median_ms = np.median(times[planner]) if times[planner] else float("nan")
        lines.append(f"| {robot} | {planner} | {ok} / {n} ({ok / max(n, 1):.1%}) | {median_ms:.1f} |")
    lines.append(f"| {robot} | VAMP's RRT-Connect (published) | {solved} / {valid} of {total} | {median / 1e3:.3f} |")
    if unavailable:
        lines += ["", "Not run (the first set's reason):", ""]
        lines += [f"- `{planner}`: {reason}" for planner, reason in unavailable.items()]
    return lines + [""]


def _move_name(run: Path, number: int) -> str:
    """Move ``number``'s name, from a copy of the cell's ``cell.yaml`` kept beside the run, else
    from the cell folder the run names."""
    import yaml

    spec = json.loads((run / "run.json").read_text())
    for folder in (run, Path(spec["models"]) if spec.get("models") else None):
        if folder is not None and (folder / "cell.yaml").is_file():
            return str(yaml.safe_load((folder / "cell.yaml").read_text())["moves"][number - 1]["name"])
    return f"segment {number}"


def main(argv: list[str]) -> int:
    if not argv or any("=" not in a for a in argv):
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    print("# MotionBenchMaker's problem sets: the classical planners\n")
    print(
        "Made by `python experiments/mbm_summary.py " + " ".join(argv) + "` from the runs it names; the cells by "
        "`cell-import mbm` ([how they are imported and judged](../motionbenchmaker.md)). VAMP's figures are its own, on "
        "another machine and collision model (spheres, no certificate): the anchor, not a row of the same run. The learned "
        "planners' rows are not run: no policy for these sets is trained yet (their observation holds each problem's scene, "
        "`rl.scene`, and their training tasks come from the set's scenario, `planning.scenarios`; issue 37).\n"
    )
    for arg in argv:
        robot, _, run = arg.partition("=")
        print("\n".join(_table(robot, Path(run))))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
