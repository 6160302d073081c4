#!/usr/bin/env bash
# Compares each run of configs/sweeps/redesign-check.toml with the committed pre-redesign run of the
# same resolved config (issue 13), value by value; exits 1 if any differs or a run is missing.
set -uo pipefail
cd "$(dirname "$0")/.."
new=docs/results/runs/redesign-check
status=0
while read -r ref run; do
    if [ ! -f "$new/$run/done" ]; then
        echo "$run: not run yet"; status=1; continue
    fi
    echo "== $run vs $ref"
    python3 scripts/compare_runs.py "docs/results/runs/$ref" "$new/$run" || status=1
done <<'PAIRS'
core/gail-hopper-clean-s0 gail-hopper-clean-s0
aeirl-1m/aeirl-hopper-clean-s0 aeirl-hopper-clean-s0
core/aeirl-hopper-clean-s0 aeirl-paper-hopper-clean-s0
core/pwil-hopper-clean-s0 pwil-hopper-clean-s0
core/bc-hopper-clean-s0 bc-hopper-clean-s0
extended/wgail-hopper-clean-s0 wgail-hopper-clean-s0
extended/fairl-hopper-clean-s0 fairl-hopper-clean-s0
variants-1m/aeirl-vae-hopper-clean-s0 aeirl-vae-hopper-clean-s0
variants-1m/aeirl-exp-hopper-clean-s0 aeirl-exp-hopper-clean-s0
variants-1m/aeirl-sigmoid-hopper-clean-s0 aeirl-sigmoid-hopper-clean-s0
PAIRS
exit $status
