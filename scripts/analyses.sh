#!/usr/bin/env bash
# The paper's Section 5 analyses (issue 5), into docs/results/analysis/:
#   1. the runs: configs/sweeps/analysis.toml (AEIRL, AEIRL-VAE, GAIL, WGAIL, FAIRL on Hopper and
#      Swimmer, clean and noisy, seed 0, 1M steps, gradient-variance diagnostic on; summaries with their
#      final checkpoints in docs/results/runs/analysis, so a fresh clone skips them);
#   2. the policy levels: a Hopper TRPO expert run (configs/expert/hopper.toml, 2M steps) with a
#      snapshot every 40,960 env steps (50 snapshots, step 0 included) in runs/levels/hopper;
#   3. aeirl analyze tsne (Figure 4), denseness (Figure 5) and stability (Figure 11).
# Usage: scripts/analyses.sh        (JOBS=N for the sweep's parallel runs, default 2;
#                                    AEIRL=path to use another binary)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${AEIRL:-}" ]; then
  cargo build --release
  AEIRL=target/release/aeirl
fi
"$AEIRL" sweep --config configs/sweeps/analysis.toml --jobs "${JOBS:-2}"

levels=runs/levels/hopper
if [ ! -f "$levels/done" ]; then
  rm -rf "$levels"
  "$AEIRL" expert train --env hopper --config configs/expert/hopper.toml --seed 0 \
    --set train.snapshot_every=40960 --run-dir "$levels"
  touch "$levels/done"
fi

runs=docs/results/runs/analysis
out=docs/results/analysis
algos="aeirl aeirl-vae gail wgail fairl"
for task in hopper swimmer; do
  panels=()
  for noise in clean paper; do
    for a in $algos; do panels+=("$runs/$a-$task-$noise-s0"); done
  done
  "$AEIRL" analyze tsne "${panels[@]}" --columns 5 --out "$out/tsne-$task"
done
clean=()
for a in $algos; do clean+=("$runs/$a-hopper-clean-s0"); done
"$AEIRL" analyze denseness --levels "$levels" "${clean[@]}" --out "$out/denseness-hopper"
"$AEIRL" analyze stability "$runs" --out "$out/stability"
