#!/usr/bin/env bash
# Redraws the committed analysis figures of docs/results/analysis/ from their committed data, with no
# runs, simulation or policy levels: the t-SNE and denseness figures from their tsne.csv and
# denseness.csv (`aeirl analyze replot`), the stability figures from the runs' committed metrics.csv
# (`aeirl analyze stability`, which reads nothing else). The tables stay as they are.
# Usage: scripts/replot_analyses.sh        (AEIRL=path to use another binary)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${AEIRL:-}" ]; then
  cargo build --release
  AEIRL=target/release/aeirl
fi
out=docs/results/analysis
for t in hopper:Hopper-v5 swimmer:Swimmer-v5 walker2d:Walker2d-v5; do
  "$AEIRL" analyze replot "$out/tsne-${t%%:*}" --task "${t#*:}" --columns 5
done
"$AEIRL" analyze replot "$out/tsne-hopper-barnes-hut" --task Hopper-v5 --columns 5
for t in hopper:Hopper-v5 walker2d:Walker2d-v5; do
  "$AEIRL" analyze replot "$out/denseness-${t%%:*}" --task "${t#*:}"
done
"$AEIRL" analyze stability docs/results/runs/analysis --out "$out/stability"
