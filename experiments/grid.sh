#!/usr/bin/env bash
# The issue-11 training grid (HM-DDPG vs ORI, HM1/3/5, segments 1-3, routing rules), run as a
# sequence of resumable rl-sweep calls into one folder: start it again and it skips every
# finished run and resumes the unfinished one from its checkpoint. One run per lane; the two
# lanes share no run, so they can go side by side on the two cores:
#   bash experiments/grid.sh [OUT] [LANE]   (default runs/grid, all)
#   LANE a: segment 2 (HM/ORI, HM1/HM3/HM5, SAC/PPO, then HM with the return-quantile rule);
#   LANE b: segments 1 and 3 (HM/ORI), then HM with the reward rule on segment 2; all: a then b.
#   (The two lanes take about equal time.)
# The grid imports the code it trains with when each sweep starts. To keep that code fixed while
# the tree is edited, run it from a snapshot with the tree's virtual environment:
#   git archive HEAD | tar -x -C /work/grid-src
#   VENV=$PWD/.venv PYTHONPATH=/work/grid-src bash /work/grid-src/experiments/grid.sh $PWD/runs/grid a
set -uo pipefail  # a sweep with a failed run exits 1: go on with the next one
cd "$(dirname "$0")/.."
OUT=${1:-runs/grid}
LANE=${2:-all}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
common=(--episodes 1000 --max-steps 400 --gamma 0.9 --no-ray --out "$OUT")
VENV=${VENV:-.venv}
sweep() { "$VENV/bin/rl-sweep" "$@" "${common[@]}" || echo "grid: rl-sweep $* exited $?" >&2; }
lane_a() {
  for seed in 0 1 2 3 4; do sweep --algos hm-ddpg,ddpg --segments 2 --seeds "$seed"; done
  for seed in 0 1 2 3 4; do sweep --algos hm1,hm3,hm5 --segments 2 --seeds "$seed"; done
  for seed in 0 1 2 3 4; do sweep --algos sac,ppo --segments 2 --seeds "$seed"; done
  for seed in 0 1 2 3 4; do sweep --algos hm-ddpg --routings return-quantile --segments 2 --seeds "$seed"; done
}
lane_b() {
  for seed in 0 1 2 3 4; do sweep --algos hm-ddpg,ddpg --segments 1,3 --seeds "$seed"; done
  for seed in 0 1 2 3 4; do sweep --algos hm-ddpg --routings reward --segments 2 --seeds "$seed"; done
}
case "$LANE" in
  a) lane_a ;;
  b) lane_b ;;
  all) lane_a; lane_b ;;
  *) echo "grid.sh: LANE must be a, b or all (got '$LANE')" >&2; exit 2 ;;
esac
