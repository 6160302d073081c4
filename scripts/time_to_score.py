"""Env steps and wall-clock seconds until a run's evaluation first reaches a fraction of the expert's
return, from the run folders' eval.csv and metrics.csv (a run that never does prints "-").

    python scripts/time_to_score.py --expert 3654.35 --fraction 0.9 docs/results/runs/aeirl-1m/aeirl-hopper-clean-s*

The wall clock is the training's own (`wall_seconds` of the last metrics row at or before that
evaluation): evaluation time is not in it.
"""

import argparse
import csv
import os


def first_hit(run, threshold):
    with open(os.path.join(run, "eval.csv")) as f:
        evals = list(csv.DictReader(f))
    with open(os.path.join(run, "metrics.csv")) as f:
        clock = [
            (float(r["env_steps"]), float(r["wall_seconds"]))
            for r in csv.DictReader(f)
            if r.get("wall_seconds")
        ]
    final = float(evals[-1]["eval/return_mean"])
    for e in evals:
        if float(e["eval/return_mean"]) >= threshold:
            steps = float(e["env_steps"])
            walls = [w for s, w in clock if s <= steps]
            return steps, (max(walls) if walls else 0.0), final
    return None, None, final


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--expert", type=float, required=True, help="the expert's return")
    p.add_argument("--fraction", type=float, default=0.9)
    p.add_argument("runs", nargs="+")
    args = p.parse_args()
    threshold = args.fraction * args.expert
    print(f"| run | env steps to {threshold:.1f} | training seconds to it | final evaluation |")
    print("|---|---|---|---|")
    for run in args.runs:
        steps, wall, final = first_hit(run, threshold)
        hit = f"{steps:.0f} | {wall:.0f}" if steps is not None else "- | -"
        print(f"| {os.path.basename(run.rstrip('/'))} | {hit} | {final:.1f} |")


if __name__ == "__main__":
    main()
