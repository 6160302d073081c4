#!/usr/bin/env bash
# Issue 38 part 2: the off-policy screen in order of information, two runs at a time: seed by seed
# (100, 101, 102), the issue's three failing cells (Hopper clean and noisy, then Walker2d clean), each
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
for seed in 100 101 102; do
  "$B" sweep --config $S/offp-screen.toml --only seed=$seed --only env=hopper --jobs 2
  "$B" sweep --config $S/offp-screen-dac.toml --only seed=$seed --only env=hopper --jobs 2
  "$B" sweep --config $S/offp-screen.toml --only seed=$seed --only env=walker2d --only noise=clean --jobs 2
  "$B" sweep --config $S/offp-screen-dac.toml --only seed=$seed --only env=walker2d --only noise=clean --jobs 2
done
