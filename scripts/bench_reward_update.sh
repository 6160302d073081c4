#!/usr/bin/env bash
# The reward model's update, burn's autodiff against the hand-written pass (`reward.update`), inside
# real off-policy runs: `aeirl-sac` on Hopper-v5 at SAC's and the reward model's minibatch of 256,
# alternating the two updates, one thread; prints the mean per-env-step time of each phase over the
# steps after SAC's 10k-step warm-up, from each run's metrics.csv; then whether the two updates' runs
# (same seed) logged the same values: every metrics.csv column but the time/ ones and the wall clock,
# and eval.csv.
#   scripts/bench_reward_update.sh [--steps 14000] [--repeats 2]     (AEIRL= names the binary)
set -euo pipefail
cd "$(dirname "$0")/.."
steps=14000 repeats=2
while [ $# -gt 0 ]; do
  case "$1" in
    --steps) steps=$2; shift 2 ;;
    --repeats) repeats=$2; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
B=${AEIRL:-target/release/aeirl}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export RAYON_NUM_THREADS=1 AEIRL_CONFIG_DIR="$PWD/configs"
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), binary $B, $steps env steps"
for r in $(seq "$repeats"); do
  for update in autodiff hand-written; do
    "$B" train --algo aeirl-sac --env hopper --seed 0 --set train.total_steps="$steps" \
      --set optimizer.batch_size=256 --set imitation.reward_batch=256 --set reward.update=$update \
      --run-dir "$out/$update-$r" >/dev/null 2>&1
    python3 - "$out/$update-$r/metrics.csv" "$update" <<'PY'
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if float(r["time/reward_update"] or 0) > 0]
keys = ["time/reward_update", "time/policy_update", "time/relabel"]
means = {k: sum(float(r[k]) for r in rows) / len(rows) for k in keys}
print(f"{sys.argv[2]:>12}: " + ", ".join(f"{k.split('/')[1]} {v:.3f} ms" for k, v in means.items())
      + f" per env step over {len(rows)}k steps")
PY
  done
done
python3 - "$out/autodiff-$repeats" "$out/hand-written-$repeats" <<'PY'
import csv, sys
a, b = ([r for r in csv.DictReader(open(d + "/metrics.csv"))] for d in sys.argv[1:])
differ = sorted({k for ra, rb in zip(a, b) for k in ra
                 if not k.startswith("time/") and k != "wall_seconds" and ra[k] != rb[k]})
same_eval = open(sys.argv[1] + "/eval.csv").read() == open(sys.argv[2] + "/eval.csv").read()
print(f"same evaluations: {same_eval}; metrics columns that differ: {', '.join(differ) or 'none'}")
PY
