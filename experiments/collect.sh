#!/usr/bin/env bash
# Copy the finished runs of a sweep folder (those with result.json) into docs/results/grid/,
# the files rl-report reads and the repository keeps: config.json, episodes.csv,
# validation.csv (where used) and result.json. Checkpoints and policies stay behind.
#   bash experiments/collect.sh [SWEEP]   (default runs/grid)
set -euo pipefail
cd "$(dirname "$0")/.."
SRC=${1:-runs/grid}
DST=docs/results/grid
mkdir -p "$DST"
for run in "$SRC"/*/; do
  [ -f "$run/result.json" ] || continue
  name=$(basename "$run")
  mkdir -p "$DST/$name"
  for f in config.json episodes.csv validation.csv result.json; do
    [ -f "$run/$f" ] && cp "$run/$f" "$DST/$name/$f"
  done
  echo "collected $name"
done
