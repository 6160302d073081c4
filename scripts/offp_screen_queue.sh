#!/usr/bin/env bash
# Issue 38 part 2: the off-policy screen in order of information, two runs at a time: seed 100 first
# (seeds 101 and 102 after the rule, below), the issue's three failing cells (Hopper clean and noisy, then Walker2d clean), each
# arm of configs/sweeps/study/offp-screen.toml and DAC (offp-screen-dac.toml) beside it. Finished
# runs are skipped and a started one resumes, so rerun it after a stop:
#   nohup setsid scripts/offp_screen_queue.sh >> runs/offp-screen-queue.log 2>&1 &
# AEIRL: the binary (the screen so far ran 1f591f1's build, runs/bin-post39b/aeirl on the machine of
# 2026-12-25; later builds gave the same bits on short runs there: issue 40's note).
set -uo pipefail
cd "$(dirname "$0")/.."
B=${AEIRL:-runs/bin-post39b/aeirl}
S=configs/sweeps/study
export RAYON_NUM_THREADS=1 AEIRL_CONFIG_DIR="$PWD/configs"
# Seed 100 runs every arm. Seeds 101 and 102 run only the baseline, DAC and the arms that the
# pre-registered rule passes (and their combinations): so the queue stops after seed 100, and
# `scripts/offp_screen_rule.sh` says which arms go on (then `--only profile=...` with those).
for seed in 100; do
  "$B" sweep --config $S/offp-screen.toml --only seed=$seed --only env=hopper --jobs 2
  "$B" sweep --config $S/offp-screen-dac.toml --only seed=$seed --only env=hopper --jobs 2
  "$B" sweep --config $S/offp-screen.toml --only seed=$seed --only env=walker2d --only noise=clean --jobs 2
  "$B" sweep --config $S/offp-screen-dac.toml --only seed=$seed --only env=walker2d --only noise=clean --jobs 2
done
AEIRL="$B" scripts/offp_screen_rule.sh --seed 100 || true
