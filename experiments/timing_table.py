"""The table comparing TOPP-RA with jerk-limited (Ruckig) timing, from two ``plan-compare`` runs
of the same planners and tasks, one per ``--timing``:

    python experiments/timing_table.py RUNS_DIR > RUNS_DIR/table.md

``RUNS_DIR`` holds ``toppra/trials.csv`` and ``ruckig/trials.csv``. Medians over each planner's
successful trials: duration (s), peak jerk over the limit, RMS jerk (rad/s^3) and the timing
stage's time (ms).
"""

from __future__ import annotations

import csv
import statistics
import sys
from pathlib import Path

TIMINGS = {"toppra": "TOPP-RA", "ruckig": "Ruckig"}


def table(runs: Path) -> str:
    """The markdown table of the two runs in ``runs``."""
    rows = {}
    for timing in TIMINGS:
        with open(runs / timing / "trials.csv", newline="") as fh:
            for r in csv.DictReader(fh):
                if r["success"] == "True":
                    rows.setdefault(r["planner"], {}).setdefault(timing, []).append(r)
    lines = [
        "| planner | timing | successes | duration s | peak jerk / limit | RMS jerk rad/s^3 | timing ms |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for planner, by_timing in rows.items():
        for timing, label in TIMINGS.items():
            recs = by_timing.get(timing, [])
            if not recs:
                continue

            def med(key: str, scale: float = 1.0, recs: list = recs) -> float:
                return statistics.median(float(r[key]) * scale for r in recs)

            lines.append(
                f"| {planner} | {label} | {len(recs)} | {med('duration'):.2f} | {med('peak_jerk_ratio'):.2f} | "
                f"{med('rms_jerk'):.0f} | {med('timing_time', 1e3):.1f} |"
            )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.stdout.write(table(Path(sys.argv[1])))
