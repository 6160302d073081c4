#!/usr/bin/env bash
# Issue 41: a stronger expert for the paper's Table 4 (appendix A.7), and its 16-trajectory dataset.
#   scripts/strong_expert.sh TASK train [--set K=V ...]   train (or resume) configs/expert/TASK-sac.toml
#                                                         into runs/experts/TASK-sac, seed 1
#   scripts/strong_expert.sh TASK check                   each saved policy (snapshots every 50k env steps,
#                                                         best/) over 50 fresh episodes, reset seeds
#                                                         5000-5049 (not the dataset's 1000-1015)
#   scripts/strong_expert.sh TASK ship POLICY             copy POLICY's actor (a folder `check` listed) and
#                                                         the run's config and logs to data/experts/TASK-sac,
#                                                         and collect data/TASK-strong-16.npz from it
#                                                         (episode i reset with seed 1000 + i)
# AEIRL names the binary (default target/release/aeirl), RUN_DIR the run folder, DATA the data folder.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { sed -n '2,12p' "$0" >&2; exit 2; }
task=$1 step=$2
shift 2
B=${AEIRL:-target/release/aeirl}
run=${RUN_DIR:-runs/experts/$task-sac}
export RAYON_NUM_THREADS=${RAYON_NUM_THREADS:-1}
case "$step" in
  train)
    resume=()
    [ -f "$run/checkpoint/trainer.json" ] && resume=(--resume)
    sets=()
    for s in "$@"; do sets+=("$s"); done
    "$B" expert train --env "$task" --config "configs/expert/$task-sac.toml" --run-dir "$run" \
      --seed 1 "${resume[@]}" "${sets[@]}"
    ;;
  check)
    tmp=$(mktemp -d)
    trap 'rm -rf "$tmp"' EXIT
    for policy in "$run"/snapshots/* "$run/best"; do
      [ -d "$policy" ] || continue
      line=$("$B" expert collect --policy "$policy" --episodes 50 --seed 5000 --out "$tmp/check.npz" \
        --overwrite 2>&1 | tail -1)
      line=${line#*: }
      echo "$policy: ${line%%; wrote*}"
    done
    ;;
  ship)
    [ $# -eq 1 ] && [ -d "$1" ] || { echo "ship needs the policy folder to ship" >&2; exit 2; }
    policy=${1%/}
    data=${DATA:-data}
    dest=$data/experts/$task-sac
    mkdir -p "$dest"
    cp "$run/config.toml" "$run/eval.csv" "$run/metrics.csv" "$dest/"
    name=$(basename "$policy")
    [ "$(basename "$(dirname "$policy")")" = snapshots ] && name=snapshots/$name
    mkdir -p "$dest/$name"
    # What acting needs: the actor and where training stood (as data/experts/humanoid-sac128 ships).
    for f in sac_actor.bpk trainer.json sac.json; do
      [ -f "$policy/$f" ] && cp "$policy/$f" "$dest/$name/"
    done
    "$B" expert collect --policy "$dest/$name" --episodes 16 --out "$data/$task-strong-16.npz"
    "$B" dataset "$data/$task-strong-16.npz"
    ;;
  *) echo "unknown step $step (train, check or ship)" >&2; exit 2 ;;
esac
