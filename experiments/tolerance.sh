#!/usr/bin/env bash
# How much of the grid's test success hangs on the goal's 10 mm position tolerance: every run
# of a sweep folder that still has its exported policy is tested again on its segment's first
# 500 frozen test tasks, without noise, at the grid's 400-step limit (the same episodes as its
# result.json's test), and rl-eval counts the success the same episodes would have had with a
# looser position tolerance (rl.evaluation.success_rate_within; orientation stays 5 degrees).
#   bash experiments/tolerance.sh [SWEEP] [SEGMENTS]   (default runs/grid, "1 2 3")
# Writes docs/results/grid-tolerance/<run>.json (skips runs done before) and the table of all
# of them, summary.md, which it prints.
set -euo pipefail
cd "$(dirname "$0")/.."
SRC=${1:-runs/grid}
SEGMENTS=${2:-1 2 3}
DST=docs/results/grid-tolerance
VENV=${VENV:-.venv}
mkdir -p "$DST"
for seg in $SEGMENTS; do
  for policy in "$SRC"/*-segment"$seg"-*/policy.pt; do
    [ -f "$policy" ] || continue
    run=$(basename "$(dirname "$policy")")
    [ -f "$DST/$run.json" ] && continue
    OMP_NUM_THREADS=1 "$VENV/bin/rl-eval" --policy "${policy%.pt}" --episodes 500 --max-steps 400 \
      --tolerances-mm 10,12,15,20,25,30 --json "$DST/$run.json" --no-progress > /dev/null
    echo "tested $run" >&2
  done
done
"$VENV/bin/python" - "$DST" <<'EOF' | tee "$DST/summary.md"
import json, sys
from pathlib import Path

rows = []
for f in sorted(Path(sys.argv[1]).glob("*.json")):
    doc = json.loads(f.read_text())
    rows.append((doc["segment"], f.stem, doc["success_within_mm"]))
tols = list(rows[0][2]) if rows else []
print("| segment | run | " + " | ".join(f"within {t} mm" for t in tols) + " |")
print("| --- | --- | " + " | ".join("---" for _ in tols) + " |")
for seg, run, within in sorted(rows):
    print(f"| {seg} | {run} | " + " | ".join(f"{100 * within[t]:.1f}%" for t in tols) + " |")
EOF
