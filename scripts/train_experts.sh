#!/usr/bin/env bash
# Trains the shipped experts and collects their 25-episode datasets (data/README.md lists the results).
# Usage: [FROM=best] scripts/train_experts.sh [task ...]   (default: every task with a configs/expert file)
# FROM=best collects from the run's best-evaluated checkpoint (<run>/best) instead of its last one.
set -euo pipefail
cd "$(dirname "$0")/.."
aeirl=target/release/aeirl
cargo build --release --workspace --tests
tasks=("$@")
[ ${#tasks[@]} -gt 0 ] || tasks=(inverted_pendulum hopper halfcheetah swimmer walker2d ant)
for task in "${tasks[@]}"; do
  run=data/experts/$task
  rm -rf "$run"
  "$aeirl" expert train --env "$task" --config "configs/expert/$task.toml" --run-dir "$run" --seed 0
  "$aeirl" expert collect --policy "$run/${FROM:-checkpoint}" --episodes 25 --out "data/$task-expert-25.npz" --overwrite
done
