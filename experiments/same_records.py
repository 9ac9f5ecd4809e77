"""Whether two ``plan-compare`` runs made the same records: the check that a change to the code
left its behaviour alone.

    python experiments/same_records.py RUN_A RUN_B [--planners a,b]

``RUN_A`` and ``RUN_B`` are ``--out`` folders of two runs with the same options (a single
segment's folder with ``trials.json``, or a ``--segment all`` folder with ``segment-N/``). Every
record field is compared except those that measure the wall clock (times, the progress series);
PRM's records are compared by task only, since OMPL's PRM is not seed-deterministic. Records
written before the record format changed (:func:`current_format`) are read as they are written
now. With ``--planners`` only those planners' records are compared (a run of a few planners
against a baseline of all). Prints each difference and exits 1 if there is one, 0 if the
records are the same.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from planning.compare.records import TIMING_FIELDS  # the fields that measure the wall clock

#: The notes of the OMPL planners' sphere filter: how verdicts were reached, not what they were.
SPHERE_FILTER_NOTES = {"sphere_free_checks", "sphere_filter_off"}
#: Planners whose records depend on thread timing (only their keys are compared).
NOT_SEED_DETERMINISTIC = {"prm"}


def _runs(root: Path) -> dict[str, Path]:
    if (root / "trials.json").is_file():
        return {".": root / "trials.json"}
    return {p.parent.name: p for p in sorted(root.glob("segment-*/trials.json"))}


def current_format(record: dict) -> dict:
    """A record as the toolkit writes it now: before #34, a hybrid's fallback flag was the note
    ``extra["fallback"]`` (now the field ``fallback``, None for a planner without one) and a
    certificate that a dense sample refuted was a ``timing_collision`` whose message began
    "BUG: certified collision-free" (now the kind ``certificate_disagrees``). The OMPL planners'
    sphere-filter notes (``sphere_free_checks``, ``sphere_filter_off``: how a verdict was
    reached, never what it was) are left out, so a run with the filter compares with one without."""
    r = dict(record)
    extra = {k: v for k, v in (r.get("extra") or {}).items() if k not in SPHERE_FILTER_NOTES}
    r["extra"] = extra
    if "fallback" not in r:
        r["fallback"] = extra.pop("fallback", None)
        r["extra"] = extra
    if r.get("failure_kind") == "timing_collision" and str(r.get("failure", "")).startswith("BUG: certified collision-free"):
        r["failure_kind"] = "certificate_disagrees"
        r["failure"] = "certified collision-free, but the dense check says it" + r["failure"].split("the trajectory", 1)[-1]
    return r


def differences(a: Path, b: Path, planners: set[str] | None = None) -> list[str]:
    """Every difference between the records of runs ``a`` and ``b`` (empty: the same), of
    ``planners`` only when given."""
    runs_a, runs_b = _runs(a), _runs(b)
    if not runs_a or set(runs_a) != set(runs_b):
        return [f"the runs hold different segments: {sorted(runs_a)} and {sorted(runs_b)}"]
    out = []
    for name in runs_a:
        ra = json.loads(runs_a[name].read_text())
        rb = json.loads(runs_b[name].read_text())
        if ra["meta"]["task_ids"] != rb["meta"]["task_ids"]:
            out.append(f"{name}: different tasks")
        kept_a = [r for r in ra["records"] if planners is None or r["planner"] in planners]
        kept_b = [r for r in rb["records"] if planners is None or r["planner"] in planners]
        not_run_a, not_run_b = ({p for p in run["meta"]["unavailable"] if planners is None or p in planners} for run in (ra, rb))
        if not_run_a != not_run_b:
            out.append(f"{name}: planners not run differ: {sorted(not_run_a)} and {sorted(not_run_b)}")
        if [(r["planner"], r["trial"]) for r in kept_a] != [(r["planner"], r["trial"]) for r in kept_b]:
            out.append(f"{name}: the records are of different planners or trials")
            continue
        for x, y in zip(map(current_format, kept_a), map(current_format, kept_b)):
            fields = {"planner", "trial", "task_id", "seed"} if x["planner"] in NOT_SEED_DETERMINISTIC else set(x) - TIMING_FIELDS
            for k in sorted(fields):
                if x.get(k) != y.get(k):
                    out.append(f"{name} {x['planner']} trial {x['trial']}: {k}: {str(x.get(k))[:60]} != {str(y.get(k))[:60]}")
    return out


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    planners = None
    if "--planners" in args:
        i = args.index("--planners")
        planners = set(args[i + 1].split(",")) if i + 1 < len(args) else set()
        del args[i : i + 2]
    if len(args) != 2 or planners == set():
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    a, b = Path(args[0]), Path(args[1])
    diffs = differences(a, b, planners)
    for d in diffs:
        print(d)
    records = (json.loads(p.read_text())["records"] for p in _runs(a).values())
    n = sum(1 for run in records for r in run if planners is None or r["planner"] in planners)
    print(f"{n} records: {'the same' if not diffs else f'{len(diffs)} differences'}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
