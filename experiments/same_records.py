"""Whether two ``plan-compare`` runs made the same records: the check that a change to the code
left its behaviour alone.

    python experiments/same_records.py RUN_A RUN_B

``RUN_A`` and ``RUN_B`` are ``--out`` folders of two runs with the same options (a single
segment's folder with ``trials.json``, or a ``--segment all`` folder with ``segment-N/``). Every
record field is compared except those that measure the wall clock (times, the progress series);
PRM's records are compared by task only, since OMPL's PRM is not seed-deterministic. Records
written before the record format changed (:func:`current_format`) are read as they are written
now. Prints each difference and exits 1 if there is one, 0 if the records are the same.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from planning.compare.records import TIMING_FIELDS  # the fields that measure the wall clock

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
    "BUG: certified collision-free" (now the kind ``certificate_disagrees``)."""
    r = dict(record)
    extra = dict(r.get("extra") or {})
    if "fallback" not in r:
        r["fallback"] = extra.pop("fallback", None)
        r["extra"] = extra
    if r.get("failure_kind") == "timing_collision" and str(r.get("failure", "")).startswith("BUG: certified collision-free"):
        r["failure_kind"] = "certificate_disagrees"
        r["failure"] = "certified collision-free, but the dense check says it" + r["failure"].split("the trajectory", 1)[-1]
    return r


def differences(a: Path, b: Path) -> list[str]:
    """Every difference between the records of runs ``a`` and ``b`` (empty: the same)."""
    runs_a, runs_b = _runs(a), _runs(b)
    if not runs_a or set(runs_a) != set(runs_b):
        return [f"the runs hold different segments: {sorted(runs_a)} and {sorted(runs_b)}"]
    out = []
    for name in runs_a:
        ra = json.loads(runs_a[name].read_text())
        rb = json.loads(runs_b[name].read_text())
        if ra["meta"]["task_ids"] != rb["meta"]["task_ids"]:
            out.append(f"{name}: different tasks")
        if set(ra["meta"]["unavailable"]) != set(rb["meta"]["unavailable"]):
            out.append(f"{name}: planners not run differ: {sorted(ra['meta']['unavailable'])} and {sorted(rb['meta']['unavailable'])}")
        keys_a = [(r["planner"], r["trial"]) for r in ra["records"]]
        keys_b = [(r["planner"], r["trial"]) for r in rb["records"]]
        if keys_a != keys_b:
            out.append(f"{name}: the records are of different planners or trials")
            continue
        for x, y in zip(map(current_format, ra["records"]), map(current_format, rb["records"])):
            fields = {"planner", "trial", "task_id", "seed"} if x["planner"] in NOT_SEED_DETERMINISTIC else set(x) - TIMING_FIELDS
            for k in sorted(fields):
                if x.get(k) != y.get(k):
                    out.append(f"{name} {x['planner']} trial {x['trial']}: {k}: {str(x.get(k))[:60]} != {str(y.get(k))[:60]}")
    return out


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    a, b = Path(args[0]), Path(args[1])
    diffs = differences(a, b)
    for d in diffs:
        print(d)
    n = sum(len(json.loads(p.read_text())["records"]) for p in _runs(a).values())
    print(f"{n} records: {'the same' if not diffs else f'{len(diffs)} differences'}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
