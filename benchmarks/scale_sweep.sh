#!/usr/bin/env bash
# The quick profile's scale by learning per CPU-minute: Ours at quick's other settings at three scales, each
# set explicitly (width 8 / latent 4 and width 16 / latent 8 at batch 8; width 8 / latent 4 at batch 16),
# 4 training seeds on open_drawer and press_switch, held-out keyframe accuracy and 10 evaluation episodes at
# four checks each, the checks placed at about the same CPU seconds across scales (a width-16 update costs
# about 1.75x and a batch-16 update 2x a width-8 one).
# Usage: bash benchmarks/scale_sweep.sh [RUN_DIR] [JOBS]   (resumable: a finished curve is not rerun)
# Curves: RUN_DIR/<task>__ours__<name>.curve.json; benchmarks/results/scale/ keeps the committed ones.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${1:-runs/scale_sweep}
JOBS=${2:-2}
jobs_list() {
  for seed in 0 1 2 3; do
    for task in open_drawer press_switch; do
      echo "$task $seed 800 200 width=8 latent=4"
      echo "$task $seed 500 125 width=16 latent=8"
      echo "$task $seed 400 100 width=8 latent=4 batch_size=16"
    done
  done
}
run_one() {
  local task=$1 seed=$2 updates=$3 every=$4; shift 4
  local name="quick-${updates}"
  for kv in "$@"; do name+="-${kv/=/}"; done
  [ "$seed" != 0 ] && name+="-seed${seed}"
  if [ -f "$RUNS/${task}__ours__${name}.curve.json" ]; then echo "done: $task $name"; return; fi
  rm -rf "$RUNS/${task}__ours__${name}"
  local sets=(); [ $# -gt 0 ] && sets=(--set "$@")
  PYTHONPATH=$PWD python3 benchmarks/learning_curve.py --task "$task" --seed "$seed" --updates "$updates" \
    --every "$every" --episodes 10 --run-dir "$RUNS" "${sets[@]}" > "$RUNS/${task}__ours__${name}.log" 2>&1
  echo "finished: $task $name"
}
export -f run_one
export RUNS
mkdir -p "$RUNS"
jobs_list | xargs -P "$JOBS" -L 1 bash -c 'run_one $0 "$@"'
