#!/usr/bin/env bash
# Issue 38 part 2: applies the rule written in configs/sweeps/study/offp-screen.toml's header (before
# seed 100's last arms had finished) to the committed seed-100 summaries, so that which arms run on to
# seeds 101 and 102, and which are combined, is computed from the data rather than read by eye:
#   an arm runs on if its mean of the last 5 evaluations beats the baseline arm's by at least 0.1 of
#   the expert's return in one cell and trails it by no more than that in any; the arms that run on
#   are combined (the two best by their mean scaled score over the cells, and all of them if three or
#   more run on).
# Cells: Hopper clean and noisy, Walker2d clean (the off-policy table's failing cells).
#
#   scripts/offp_screen_rule.sh [--seed 100] [--out DIR] [--cells "clean/hopper noisy/hopper"]
#                               [--write-profiles DIR]
#
# Runs `aeirl report --final last-5` on the seed's runs (AEIRL: the binary, default
# target/release/aeirl) into DIR (default a temporary folder) and prints one row per arm and the
# decision. Exits 3, saying which, while a cell of an arm has no finished run. --cells looks at a
# subset while the screen runs (a partial look: the rule is over the three cells). --write-profiles
# writes the combinations the rule asks for into DIR (configs/profile/study for the screen) as
# offp-combo-<arm>-<arm>.toml (the two best) and offp-combo-all.toml (three or more), each an include of
# its arms' profiles.
set -euo pipefail
cd "$(dirname "$0")/.."
seed=100
out=""
cells="clean/hopper noisy/hopper clean/walker2d"
profiles=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seed) seed="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --cells) cells="$2"; shift 2 ;;
    --write-profiles) profiles="$2"; shift 2 ;;
    *) echo "error: unknown option $1 (--seed, --out, --cells, --write-profiles)" >&2; exit 2 ;;
  esac
done
aeirl="${AEIRL:-target/release/aeirl}"
[[ -x "$aeirl" ]] || { echo "error: $aeirl is not built (cargo build --release -p aeirl)" >&2; exit 1; }
summaries=docs/results/runs/study/offp-screen
[[ -n "$out" ]] || out=$(mktemp -d)
# Only this seed's runs, linked into one folder for the report.
runs="$out/runs"
rm -rf "$runs"
mkdir -p "$runs"
found=0
for d in "$summaries"/*-s"$seed"; do
  [[ -f "$d/done" ]] || continue
  ln -s "$(cd "$d" && pwd)" "$runs/$(basename "$d")"
  found=1
done
[[ $found == 1 ]] || { echo "error: no finished seed-$seed runs under $summaries" >&2; exit 3; }
AEIRL_CONFIG_DIR="${AEIRL_CONFIG_DIR:-$PWD/configs}" "$aeirl" report "$runs" \
  --references docs/results/evaluation-references.csv --final last-5 --out "$out/report" > /dev/null
awk -F, -v base="aeirl-sac profile=study/offp-sb3-batch" -v cell_list="$cells" '
  FNR == 1 { file++; next }
  file == 1 { expert[$1] = $3; next }                     # references.csv: task,random,expert,...
  { key = $1 "/" $3; mean[$2, key] = $5; scaled[$2, key] = $7; arms[$2] = 1 }
  END {
    ncell = split(cell_list, cells, " ")
    missing = ""
    for (a in arms) for (c = 1; c <= ncell; c++)
      if (!((a, cells[c]) in mean)) missing = missing "\n  " a " " cells[c]
    for (c = 1; c <= ncell; c++)
      if (!((base, cells[c]) in mean)) missing = missing "\n  " base " " cells[c]
    if (missing != "") { print "incomplete: no finished run for" missing; exit 3 }
    printf "| arm |"
    for (c = 1; c <= ncell; c++) printf " %s |", cells[c]
    printf " mean scaled | runs on |\n|---|"
    for (c = 1; c <= ncell; c++) printf "---|"
    printf "---|---|\n"
    # The arms in name order (awk walks an array in no fixed order).
    na = 0
    for (a in arms) if (a != base) names[++na] = a
    for (i = 1; i <= na; i++) for (j = i + 1; j <= na; j++)
      if (names[j] < names[i]) { t = names[i]; names[i] = names[j]; names[j] = t }
    n = 0
    for (k = 1; k <= na; k++) {
      a = names[k]
      beats = 0; trails = 0; line = ""; total = 0
      for (c = 1; c <= ncell; c++) {
        split(cells[c], kt, "/")
        d = mean[a, cells[c]] - mean[base, cells[c]]
        margin = 0.1 * expert[kt[2]]
        if (d >= margin) beats = 1
        if (d < -margin) trails = 1
        line = line sprintf(" %.1f (%+.1f) |", mean[a, cells[c]], d)
        total += scaled[a, cells[c]]
      }
      on = (beats && !trails) ? "yes" : "no"
      printf "| %s |%s %.3f | %s |\n", a, line, total / ncell, on
      if (on == "yes") { n++; pass[n] = a; score[n] = total / ncell }
    }
    line = ""
    for (c = 1; c <= ncell; c++) line = line sprintf(" %.1f |", mean[base, cells[c]])
    printf "| %s (baseline) |%s | |\n", base, line
    printf "\nCells: the mean return of the last 5 evaluations (its difference from the baseline); margin: 0.1 of the expert return ("
    for (t in expert) printf "%s %.1f ", t, 0.1 * expert[t]
    printf ")\n"
    # The passing arms by mean scaled score, best first.
    for (i = 1; i <= n; i++) for (j = i + 1; j <= n; j++)
      if (score[j] > score[i]) { t = score[i]; score[i] = score[j]; score[j] = t; t = pass[i]; pass[i] = pass[j]; pass[j] = t }
    printf "runs on to seeds 101-102: %d arm(s)", n
    for (i = 1; i <= n; i++) printf "%s %s", (i == 1 ? ":" : ","), pass[i]
    printf "\n"
    if (n >= 2) printf "combined: %s + %s\n", pass[1], pass[2]
    if (n >= 3) { printf "combined: all %d", n; printf "\n" }
    # What to run next: the profiles (configs/profile/study/...) of the baseline and the arms that go on.
    if (n >= 1) {
      list = "study/offp-sb3-batch"
      for (i = 1; i <= n; i++) { p = pass[i]; sub(/^.*profile=/, "", p); list = list "," p }
      printf "next, per cell as scripts/offp_screen_queue.sh runs them (each combination a profile of its own, include = [...] of its arms, added to the profile axis of the sweep file and to this list):\n"
      printf "  aeirl sweep --config configs/sweeps/study/offp-screen.toml --only seed=101,102 --only profile=%s --only env=hopper --jobs 2\n", list
    }
  }' "$out/report/references.csv" "$out/report/tables.csv" | tee "$out/decision.txt"
[[ -n "$profiles" ]] || exit 0
# The arms that go on, best first, as their profile files' stems (offp-power, ...).
arms=$(grep '^runs on to seeds' "$out/decision.txt" | sed 's/^[^:]*: [0-9]* arm(s)//; s/^: //; s/, /\n/g' \
  | sed 's#.*profile=study/##' | grep . || true)
n=$(printf '%s\n' "$arms" | grep -c . || true)
write_combo() {
  local name=$1; shift
  local file="$profiles/$name.toml" includes=""
  for a in "$@"; do includes="$includes${includes:+, }\"$a.toml\""; done
  printf '# Issue 38 part 2: a combination the screen'"'"'s rule chose on seed %s (scripts/offp_screen_rule.sh): %s.\ninclude = [%s]\n' \
    "$seed" "$*" "$includes" > "$file"
  echo "wrote $file"
}
if [[ $n -ge 2 ]]; then
  # shellcheck disable=SC2086
  set -- $arms
  write_combo "offp-combo-${1#offp-}-${2#offp-}" "$1" "$2"
fi
if [[ $n -ge 3 ]]; then
  # shellcheck disable=SC2086
  write_combo offp-combo-all $arms
fi
