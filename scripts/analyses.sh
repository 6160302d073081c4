#!/usr/bin/env bash
# The paper's Section 5 analyses (issue 5), into docs/results/analysis/:
#   1. the runs: configs/sweeps/analysis.toml (AEIRL, AEIRL-VAE, GAIL, WGAIL, FAIRL on Hopper, Swimmer
#      and Walker2d, clean and noisy, seed 0, 1M steps, gradient-variance diagnostic on; summaries with
#      their final checkpoints in docs/results/runs/analysis, so a fresh clone skips them);
#   2. the policy levels: a TRPO expert run per denseness task (configs/expert/<task>.toml: Hopper 2M
#      steps, Walker2d 1.5M) with 50 snapshots (step 0 included) in runs/levels/<task>;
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

# The policy levels of a task: its expert run with a snapshot every `every` env steps.
levels() {
  local task=$1 every=$2 dir=runs/levels/$1
  if [ ! -f "$dir/done" ]; then
    rm -rf "$dir"
    "$AEIRL" expert train --env "$task" --config "configs/expert/$task.toml" --seed 0 \
      --set train.snapshot_every="$every" --run-dir "$dir"
    touch "$dir/done"
  fi
}
levels hopper 40960
levels walker2d 30720

runs=docs/results/runs/analysis
out=docs/results/analysis
algos="aeirl aeirl-vae gail wgail fairl"
for task in hopper swimmer walker2d; do
  panels=()
  for noise in clean paper; do
    for a in $algos; do panels+=("$runs/$a-$task-$noise-s0"); done
  done
  "$AEIRL" analyze tsne "${panels[@]}" --columns 5 --out "$out/tsne-$task"
  if [ "$task" = hopper ]; then
    # The Barnes-Hut approximation (bhtsne) on the same samples, against the exact descent.
    "$AEIRL" analyze tsne "${panels[@]}" --columns 5 --method barnes-hut --out "$out/tsne-hopper-barnes-hut"
  fi
done
for task in hopper walker2d; do
  clean=()
  for a in $algos; do clean+=("$runs/$a-$task-clean-s0"); done
  "$AEIRL" analyze denseness --levels "runs/levels/$task" "${clean[@]}" --out "$out/denseness-$task"
done
"$AEIRL" analyze stability "$runs" --out "$out/stability"
