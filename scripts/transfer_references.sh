#!/usr/bin/env bash
# The true reward's result for the transfer table (configs/sweeps/transfer.toml): a TRPO expert on
# the environment's reward, 1M env steps, on the standard Ant-v5 and on the disabled Ant, evaluation
# seeds 10-14, into runs/transfer-references/<task>-s<seed> (resumed where a run stopped).
set -euo pipefail
cd "$(dirname "$0")/.."
AEIRL=${AEIRL:-target/release/aeirl}
for task in ant ant_disabled; do
  for seed in 10 11 12 13 14; do
    dir=runs/transfer-references/$task-s$seed
    [ -f "$dir/done" ] && continue
    resume=(); [ -d "$dir/checkpoint" ] && resume=(--resume)
    "$AEIRL" expert train --env "$task" --set train.total_steps=1000000 --seed "$seed" \
      --run-dir "$dir" "${resume[@]}"
    touch "$dir/done"
  done
done
