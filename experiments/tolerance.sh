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
import json, re, sys
from collections import defaultdict
from pathlib import Path

runs = []  # (segment, method, seed, run, {tolerance mm: success})
for f in sorted(Path(sys.argv[1]).glob("*.json")):
    doc = json.loads(f.read_text())
    m = re.fullmatch(r"(.+)-segment\d+-seed(\d+)-[^-]+(?:-route-(.+))?", f.stem)
    method = m.group(1) + (f" ({m.group(3)} routing)" if m.group(3) else "")
    runs.append((doc["segment"], method, int(m.group(2)), f.stem, doc["success_within_mm"]))
runs.sort()
tols = list(runs[0][4]) if runs else []
print("Test success of each seed (%, in seed order) had the goal's position tolerance been looser:\n")
print("| segment | method | seeds | within 10 mm | within 15 mm | within 20 mm |")
print("| --- | --- | --- | --- | --- | --- |")
groups = defaultdict(list)
for seg, method, seed, _, within in runs:
    groups[(seg, method)].append((seed, within))
for (seg, method), seeds in groups.items():
    cells = [", ".join(f"{100 * w[t]:.0f}" for _, w in seeds) for t in ("10", "15", "20")]
    print(f"| {seg} | {method} | {', '.join(str(s) for s, _ in seeds)} | " + " | ".join(cells) + " |")
print("\nEach run:\n")
print("| segment | run | " + " | ".join(f"within {t} mm" for t in tols) + " |")
print("| --- | --- | " + " | ".join("---" for _ in tols) + " |")
for seg, _, _, run, within in runs:
    print(f"| {seg} | {run} | " + " | ".join(f"{100 * within[t]:.1f}%" for t in tols) + " |")
EOF
