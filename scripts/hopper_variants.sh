#!/usr/bin/env bash
# Trains every imitation variant on Hopper-v5 from the shipped 25-episode dataset, clean and with the
# paper's noise, one seed, a fixed budget (default 1M env steps; BC: 100k iterations), and writes the
# table of final ground-truth returns to docs/results/hopper-variants.md.
# Usage: scripts/hopper_variants.sh [steps] [algo ...]
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-1000000}
shift || true
algos=("$@")
[ ${#algos[@]} -gt 0 ] || algos=(aeirl aeirl-vae aeirl-exp aeirl-sigmoid gail wgail fairl airl pwil bc aeirl_d10)
cargo build --release --bin aeirl
out=runs/hopper-variants
mkdir -p "$out"
for algo in "${algos[@]}"; do
  for noise in clean noisy; do
    run=$out/$algo-$noise
    [ -f "$run/checkpoint/trainer.json" ] && [ -f "$run/done" ] && continue
    rm -rf "$run"
    extra=()
    [ "$noise" = noisy ] && extra=(--config configs/noise/paper.toml)
    # aeirl_d10: AEIRL with 10 auto-encoder updates per iteration instead of the authors' 1.
    file=$algo
    [ "$algo" = aeirl_d10 ] && file=aeirl && extra+=(--set imitation.d_steps=10)
    target/release/aeirl train --algo "$file" --env hopper --seed 0 --run-dir "$run" \
      --set "train.total_steps=$steps" "${extra[@]}" > "$run.log" 2>&1
    touch "$run/done"
  done
done
{
  echo "# Hopper-v5: every imitation variant after $steps env steps"
  echo
  echo "Made by \`scripts/hopper_variants.sh $steps\` (one seed, 0; the shipped 25-episode expert dataset, whose"
  echo "episodes average 3654.35; noisy = \`configs/noise/paper.toml\`, sigma 0.3 on every observation and action"
  echo "dimension; TRPO at the paper's settings; BC: 100k Adam steps, no env steps). Returns are the ground truth"
  echo "of the policy's mode over 10 episodes: at the end (final, ± std over episodes) and the best evaluation"
  echo "(every 20,480 env steps). \`aeirl_d10\` is AEIRL with 10 auto-encoder updates per iteration"
  echo "(\`--set imitation.d_steps=10\`) instead of the authors' 1."
  echo
  python3 scripts/summarize_runs.py "$out"
} > docs/results/hopper-variants.md
cat docs/results/hopper-variants.md
