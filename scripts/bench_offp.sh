#!/usr/bin/env bash
# Off-policy settings side by side inside real runs: `aeirl-sac` on Hopper-v5 at SAC's and the reward
# model's minibatch of 256 (seed 0), one run per variant in turn, REPEATS rounds, each variant a
# space-separated list of settings (KEY=VALUE) over the same base. For each run it prints the env
# steps per second of the steps after SAC's 10k-step warm-up (wall clock; the run evaluates only at
# its start and end, and checkpoints only at the end) and
# each phase's mean ms per env step there (from metrics.csv); then, for the last round, whether each
# variant logged the first one's values: every metrics.csv column but the time/ ones and the wall
# clock, and eval.csv.
#   scripts/bench_offp.sh [--steps 14000] [--repeats 2] [--threads 1] VARIANT...
#   e.g. scripts/bench_offp.sh "reward.update=hand-written" \
#          "reward.update=hand-written imitation.overlap_reward_update=true"
# AEIRL= names the binary (default target/release/aeirl); --threads sets RAYON_NUM_THREADS.
set -euo pipefail
cd "$(dirname "$0")/.."
steps=14000 repeats=2 threads=1
variants=()
while [ $# -gt 0 ]; do
  case "$1" in
    --steps) steps=$2; shift 2 ;;
    --repeats) repeats=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --*) echo "unknown option $1 (--steps, --repeats, --threads)" >&2; exit 2 ;;
    *) variants+=("$1"); shift ;;
  esac
done
[ ${#variants[@]} -ge 1 ] || { echo "give at least one variant (settings KEY=VALUE ...)" >&2; exit 2; }
B=${AEIRL:-target/release/aeirl}
[ -x "$B" ] || { echo "error: $B is not built (cargo build --release -p aeirl)" >&2; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export RAYON_NUM_THREADS=$threads AEIRL_CONFIG_DIR="$PWD/configs"
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores; binary $B; $steps env steps; RAYON_NUM_THREADS=$threads"
for r in $(seq "$repeats"); do
  for i in "${!variants[@]}"; do
    sets=()
    for kv in ${variants[$i]}; do sets+=(--set "$kv"); done
    "$B" train --algo aeirl-sac --env hopper --seed 0 --set train.total_steps="$steps" \
      --set optimizer.batch_size=256 --set imitation.reward_batch=256 \
      --set train.eval_every="$steps" --set train.checkpoint_every="$steps" "${sets[@]}" \
      --run-dir "$out/$i-$r" >/dev/null 2>&1
    python3 - "$out/$i-$r/metrics.csv" "${variants[$i]}" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
after = [r for r in rows if float(r["time/reward_update"] or 0) > 0]
first = rows[rows.index(after[0]) - 1]
steps = float(after[-1]["env_steps"]) - float(first["env_steps"])
rate = steps / (float(after[-1]["wall_seconds"]) - float(first["wall_seconds"]))
keys = ["time/policy_update", "time/reward_update", "time/relabel"]
means = {k: sum(float(r[k]) for r in after) / len(after) for k in keys}
print(f"{sys.argv[2]}: {rate:.0f} env steps/s; " + ", ".join(f"{k.split('/')[1]} {v:.3f} ms" for k, v in means.items())
      + f" per env step over {len(after)}k steps")
PY
  done
done
for i in "${!variants[@]}"; do
  [ "$i" = 0 ] && continue
  python3 - "$out/0-$repeats" "$out/$i-$repeats" "${variants[0]}" "${variants[$i]}" <<'PY'
import csv, sys
a, b = ([r for r in csv.DictReader(open(d + "/metrics.csv"))] for d in sys.argv[1:3])
differ = sorted({k for ra, rb in zip(a, b) for k in ra
                 if not k.startswith("time/") and k != "wall_seconds" and ra[k] != rb[k]})
same_eval = open(sys.argv[1] + "/eval.csv").read() == open(sys.argv[2] + "/eval.csv").read()
print(f"'{sys.argv[4]}' against '{sys.argv[3]}': same evaluations: {same_eval}; metrics columns that differ: {', '.join(differ) or 'none'}")
PY
done
