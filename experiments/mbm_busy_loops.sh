#!/usr/bin/env bash
# The budgets decide, not the clock: the same `--segment all` comparison of an imported
# MotionBenchMaker cell alone and beside three busy loops, then the records compared.
#   bash experiments/mbm_busy_loops.sh CELL_DIR [TRIALS] [PLANNERS]
# (2026-12-24, the Panda's seven sets, 2 problems each: 42 records the same.)
set -euo pipefail
cell=${1:?an imported cell folder (cell-import mbm)}
trials=${2:-2}
planners=${3:-rrtconnect,aorrtc,rrtconnect-fast}
out=$(mktemp -d)
run() { .venv/bin/plan-compare --models "$cell" --segment all --trials "$trials" --seed 7 --planners "$planners" --workers 1 --no-progress --out "$1" > "$1.log" 2>&1; }
start=$(date +%s)
run "$out/alone"
mid=$(date +%s)
pids=""
for _ in 1 2 3; do python3 -c "while True: pass" & pids="$pids $!"; done
trap 'kill $pids 2>/dev/null' EXIT
run "$out/loaded"
end=$(date +%s)
echo "alone $((mid - start)) s, beside three busy loops $((end - mid)) s (runs in $out)"
.venv/bin/python experiments/same_records.py "$out/alone" "$out/loaded"
