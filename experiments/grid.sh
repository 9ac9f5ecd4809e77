#!/usr/bin/env bash
# The issue-11 training grid (HM-DDPG vs ORI, HM1/3/5, segments 1-3, routing rules), run as a
# sequence of resumable rl-sweep calls into one folder: start it again and it skips every
# finished run and resumes the unfinished one from its checkpoint. One run at a time (one
# core); PPO and SAC run as a separate sweep into the same folder (see experiments/README.md).
#   bash experiments/grid.sh [OUT]   (default runs/grid)
set -uo pipefail  # a sweep with a failed run exits 1: go on with the next one
cd "$(dirname "$0")/.."
OUT=${1:-runs/grid}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
common=(--episodes 1000 --max-steps 400 --gamma 0.9 --no-ray --out "$OUT")
sweep() { .venv/bin/rl-sweep "$@" "${common[@]}" || echo "grid: rl-sweep $* exited $?" >&2; }
for seed in 0 1 2 3 4; do sweep --algos hm-ddpg,ddpg --segments 2 --seeds "$seed"; done
for seed in 0 1 2 3 4; do sweep --algos hm1,hm3,hm5 --segments 2 --seeds "$seed"; done
for seed in 0 1 2 3 4; do sweep --algos hm-ddpg,ddpg --segments 1,3 --seeds "$seed"; done
for seed in 0 1 2 3 4; do sweep --algos hm-ddpg --routings return-quantile,reward --segments 2 --seeds "$seed"; done
