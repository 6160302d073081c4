#!/usr/bin/env bash
# aeirl's SAC beside Stable-Baselines3's, on one machine, in one command (issue 38): both at SB3's
# defaults (256-256, batch 256, one gradient step per env step, 10k random warm-up steps), one thread
# each, alternating, REPEATS times each. Prints the machine, the core's FMA peak and both tables.
#
#   scripts/bench_sac_vs_sb3.sh [--env hopper] [--steps 5000] [--repeats 2]
#
# Builds nothing: set AEIRL to the binary to time (default target/release/aeirl; build it with
# `--features avx512` for AVX-512 matmuls). SB3 runs in a venv made on first use under
# target/python/sb3 (stable-baselines3 2.7.0, torch 2.15.0, gymnasium 1.2.0 with mujoco; about 6 GB,
# since PyPI's torch wheel brings CUDA libraries it does not use here). Stop other work on the machine
# first: the figures are only as quiet as the cores.
set -euo pipefail
cd "$(dirname "$0")/.."
env=hopper
steps=5000
repeats=2
while [[ $# -gt 0 ]]; do
  case "$1" in
    --env) env="$2"; shift 2 ;;
    --steps) steps="$2"; shift 2 ;;
    --repeats) repeats="$2"; shift 2 ;;
    *) echo "error: unknown option $1 (--env, --steps, --repeats)" >&2; exit 2 ;;
  esac
done
aeirl="${AEIRL:-target/release/aeirl}"
[[ -x "$aeirl" ]] || { echo "error: $aeirl is not built (cargo build --release -p aeirl)" >&2; exit 1; }
venv=target/python/sb3
want="stable-baselines3==2.7.0 torch==2.15.0 gymnasium[mujoco]==1.2.0"
if [[ "$(cat "$venv/installed.txt" 2>/dev/null)" != "$want" ]]; then
  rm -rf "$venv"
  python3 -m venv "$venv"
  # shellcheck disable=SC2086
  "$venv/bin/pip" install --quiet --disable-pip-version-check $want
  echo "$want" > "$venv/installed.txt"
fi
# Gymnasium's task id for the file stem (hopper -> Hopper-v5).
gym_id=$(grep -m1 '^kind' "configs/env/$env.toml" | sed 's/.*"\(.*\)"/\1/')
for ((i = 1; i <= repeats; i++)); do
  echo "## aeirl, run $i"
  RAYON_NUM_THREADS=1 "$aeirl" bench sac --env "$env" --steps "$steps" 2>/dev/null
  echo "## Stable-Baselines3, run $i ($("$venv/bin/python" -c 'import stable_baselines3 as s, torch as t; print(f"SB3 {s.__version__}, torch {t.__version__}, {t.backends.cpu.get_cpu_capability()}")'))"
  OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 "$venv/bin/python" scripts/bench_sb3_sac.py --env "$gym_id" --steps "$steps" --threads 1
done
