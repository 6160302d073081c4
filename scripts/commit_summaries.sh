#!/usr/bin/env bash
# Commits the sweep summaries that have landed under docs/results/runs/. With AVX2_SWEEP_BINARY=1 (the
# sweep ran on an AVX2-kernel build on an AVX-512 CPU, written before run.json named the kernels), the
# new runs' `machine` gets the ", avx2 matmuls" suffix first.
set -euo pipefail
cd "$(dirname "$0")/.."
new=$(git status --short docs/results/runs | awk '$1 == "??" {print $2}')
[ -z "$new" ] && { echo "no new summaries"; exit 0; }
if [ "${AVX2_SWEEP_BINARY:-0}" = 1 ]; then
  for f in $new; do
    find "$f" -name run.json -print0 |
      xargs -0 -r sed -i 's/"machine": "\([^"]*\), avx512"/"machine": "\1, avx512, avx2 matmuls"/'
  done
fi
git add docs/results/runs
git commit -qm "evaluation sweeps: summaries"
git log --oneline -1
