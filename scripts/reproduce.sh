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
sweeps=${SWEEPS:-core aeirl-d10 long extended walker-ant swimmer-gamma authors study/triage1 study/triage2 \
  study/triage4 study/triage7 study/triage8 study/triage9 aeirl-1m gail-schedule variants-1m}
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
# Issue 12: the study's triages and the shipped AEIRL schedule (with GAIL on it, and the AE variants).
study=()
for t in triage1 triage2 triage4 triage7 triage8 triage9; do
  [ -d "docs/results/runs/study/$t" ] && study+=("docs/results/runs/study/$t")
done
[ ${#study[@]} -gt 0 ] && "$aeirl" report "${study[@]}" --out docs/results/study
schedule=()
for s in aeirl-1m gail-schedule variants-1m; do
  [ -d "docs/results/runs/$s" ] && schedule+=("docs/results/runs/$s")
done
if [ ${#schedule[@]} -gt 0 ]; then
  "$aeirl" report "${schedule[@]}" --paper docs/results/paper-tables.csv --out docs/results/schedule
fi
