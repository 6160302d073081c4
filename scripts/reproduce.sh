#!/usr/bin/env bash
# Reproduces docs/results/: the sweeps (a run whose summary is committed under docs/results/runs/ is not
# run again, so this continues where the committed results stop), the Section 5 analyses, and the report
# (docs/results/README.md, tables, curves).
# Usage: scripts/reproduce.sh            (JOBS=N parallel runs, default 2;
#                                         SWEEPS="core extended" to run only some sweeps)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
aeirl=target/release/aeirl
sweeps=${SWEEPS:-core aeirl-d10 long extended walker-ant swimmer-gamma}
for s in $sweeps; do
  "$aeirl" sweep --config "configs/sweeps/$s.toml" --jobs "${JOBS:-2}"
done
AEIRL=$aeirl JOBS=${JOBS:-2} scripts/analyses.sh
runs=()
for s in core aeirl-d10 extended walker-ant swimmer-gamma; do
  [ -d "docs/results/runs/$s" ] && runs+=("docs/results/runs/$s")
done
"$aeirl" report "${runs[@]}" --paper docs/results/paper-tables.csv --out docs/results
# AEIRL at the authors' 1e7-step budget, reported apart from the 1M-step tables.
if [ -d docs/results/runs/long ]; then
  "$aeirl" report docs/results/runs/long --paper docs/results/paper-tables.csv --out docs/results/long
fi
