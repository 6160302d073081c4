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
  study/triage4 study/triage7 study/triage8 study/triage9 aeirl-1m gail-schedule variants-1m vae-eq9 humanoid \
  off-policy evaluation evaluation-gail-schedule evaluation-humanoid evaluation-humanoid-gail-schedule}
for s in $sweeps; do
  "$aeirl" sweep --config "configs/sweeps/$s.toml" --jobs "${JOBS:-2}"
done
AEIRL=$aeirl JOBS=${JOBS:-2} scripts/analyses.sh
# Reports the committed summaries among the named folders of docs/results/runs into OUT (nothing if
# none is there yet); the remaining arguments go to `aeirl report`.
report_runs() {
  local out=$1 names=$2 dirs=()
  shift 2
  for n in $names; do
    [ -d "docs/results/runs/$n" ] && dirs+=("docs/results/runs/$n")
  done
  if [ ${#dirs[@]} -gt 0 ]; then
    "$aeirl" report "${dirs[@]}" "$@" --out "$out"
  fi
}
paper=(--paper docs/results/paper-tables.csv)
shopt -s nullglob
# Humanoid (issue 16): the main tables take the baselines and, as their aeirl row, the paper-schedule
# AEIRL; the issue-12 schedule's aeirl and aeirl-vae join the schedule report.
humanoid_main=(docs/results/runs/humanoid/{gail,pwil,bc,wgail,fairl,aeirl-paper}-humanoid-*)
humanoid_schedule=(docs/results/runs/humanoid/{aeirl,aeirl-vae}-humanoid-*)
# Their references are pinned (docs/results/main-references.csv: the experts these runs imitated; the
# Humanoid expert and dataset in data/ have since been replaced, issue 36).
report_runs docs/results "core aeirl-d10 extended walker-ant swimmer-gamma" "${humanoid_main[@]}" \
  --rename aeirl-paper=aeirl "${paper[@]}" --references docs/results/main-references.csv
# AEIRL at the authors' 1e7-step budget, reported apart from the 1M-step tables.
report_runs docs/results/long long "${paper[@]}"
# Issue 12: the study's triages and the shipped AEIRL schedule (with GAIL on it, and the AE variants).
report_runs docs/results/study "study/triage1 study/triage2 study/triage4 study/triage7 study/triage8 study/triage9"
report_runs docs/results/schedule "aeirl-1m gail-schedule variants-1m vae-eq9" "${humanoid_schedule[@]}" "${paper[@]}"
# Issue 36: the quoted tables, on the evaluation seeds 10-19 (docs/evaluation.md). Their references are
# pinned: the five tasks' from docs/results/schedule/references.csv (the machine of most of the five-task
# runs), Humanoid's from its new expert, evaluated on the machine of the Humanoid runs (AMD EPYC Zen 5) by
#   aeirl report docs/results/runs/evaluation-humanoid --out DIR    (DIR/references.csv's humanoid row).
# Its discussion (the IQMs against the targets, the probabilities of improvement) is written from the
# report's own CSVs by scripts/evaluation_summary.py, then the report is written again to include it.
evaluation_report() {
  report_runs docs/results/evaluation \
    "evaluation evaluation-gail-schedule evaluation-humanoid evaluation-humanoid-gail-schedule" "${paper[@]}" \
    --task-group hopper,halfcheetah,walker2d,swimmer,ant --task-group hopper,halfcheetah,walker2d,swimmer,ant,humanoid \
    --references docs/results/evaluation-references.csv \
    --readme README.md
}
evaluation_report
python3 scripts/evaluation_summary.py docs/results/evaluation
evaluation_report
# Issue 16: off-policy AEIRL and DAC next to on-policy AEIRL (issue 12's schedule) and GAIL on their four tasks.
report_runs docs/results/off-policy off-policy docs/results/runs/aeirl-1m/aeirl-{hopper,walker2d,halfcheetah,ant}-* \
  docs/results/runs/core/gail-{hopper,halfcheetah}-* docs/results/runs/walker-ant/gail-{walker2d,ant}-*
