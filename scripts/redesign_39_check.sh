#!/usr/bin/env bash
# Issue 39: the redesign (core as the plugin contract, typed learners, the Teacher and the builder,
# the trainer as a driver over two strategies) changes no result. Trains each method with the binary
# from before the redesign and the one after, on the same config and seed, one process per core, then
# compares the two run folders value by value (scripts/compare_runs.py: every column of eval.csv,
# metrics.csv and bc.csv but the timing ones). Results are "same bits" only on one machine: run both
# binaries here.
#
#   PRE=runs/bin-pre39/aeirl     the build of 3760dad (the last commit before the redesign), with
#                                libmujoco.so.3.17.0 beside it
#   POST=target/release/aeirl    this checkout's build (cargo build --release --bin aeirl)
#   SCALE=1                      budgets: 1M env steps of clean Hopper per on-policy method, 100k for
#                                aeirl-sac and gail-sac; SCALE=0.05 runs a twentieth (a quick check)
#   scripts/redesign_39_check.sh [method ...]   (default: all of them)
set -uo pipefail
cd "$(dirname "$0")/.."
PRE=${PRE:-runs/bin-pre39/aeirl}
POST=${POST:-target/release/aeirl}
SCALE=${SCALE:-1}
out=runs/redesign-39
methods=("$@")
[ ${#methods[@]} -eq 0 ] && methods=(aeirl aeirl-paper aeirl-vae aeirl-exp aeirl-sigmoid gail wgail fairl airl pwil bc aeirl-sac gail-sac)
budget() {
    case $1 in
        *-sac) base=100000 ;;
        *) base=1000000 ;;
    esac
    python3 -c "print(max(1, round($base * $SCALE)))"
}
train() { # binary, side, method
    local steps extra=(); steps=$(budget "$3")
    # Behaviour cloning counts its own steps (100k by default).
    [ "$3" = bc ] && extra=(--set "imitation.bc.iterations=$(python3 -c "print(max(1, round(100000 * $SCALE)))")")
    RAYON_NUM_THREADS=1 AEIRL_CONFIG_DIR="$PWD/configs" "$1" train --algo "$3" --env hopper --seed 0 \
        --set train.total_steps="$steps" "${extra[@]}" --run-dir "$out/$2/$3" --fresh \
        > "$out/$2/$3.log" 2>&1 || echo "$2 $3: the training failed (see $out/$2/$3.log)"
}
mkdir -p "$out/pre" "$out/post"
for m in "${methods[@]}"; do
    echo "== $m ($(budget "$m") env steps)"
    train "$PRE" pre "$m" &
    train "$POST" post "$m"
    wait
done
status=0
for m in "${methods[@]}"; do
    echo "== $m"
    python3 scripts/compare_runs.py "$out/pre/$m" "$out/post/$m" || status=1
done
exit $status
