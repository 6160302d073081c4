"""The evaluation curves of run folders side by side as a markdown table (one row per evaluation
point, one column per run), with each run's training milliseconds per env step after a warm-up.

    python scripts/curve_table.py --warmup 10000 docs/results/runs/off-policy-check/*

Reads each run's eval.csv and metrics.csv (`wall_seconds` is the training's own clock: evaluations are
not in it).
"""

import argparse
import csv
import os


def curve(run):
    with open(os.path.join(run, "eval.csv")) as f:
        return {int(float(r["env_steps"])): float(r["eval/return_mean"]) for r in csv.DictReader(f)}


def ms_per_step(run, warmup):
    with open(os.path.join(run, "metrics.csv")) as f:
        clock = [
            (float(r["env_steps"]), float(r["wall_seconds"]))
            for r in csv.DictReader(f)
            if r.get("wall_seconds")
        ]
    after = [c for c in clock if c[0] >= warmup]
    if len(after) < 2:
        return float("nan")
    (s0, w0), (s1, w1) = after[0], after[-1]
    return (w1 - w0) / (s1 - s0) * 1e3


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--warmup", type=int, default=0, help="env steps left out of the timing")
    p.add_argument("runs", nargs="+")
    args = p.parse_args()
    runs = [r.rstrip("/") for r in args.runs if os.path.isdir(r)]
    curves = [curve(r) for r in runs]
    steps = sorted(set().union(*curves))
    print("| env steps | " + " | ".join(os.path.basename(r) for r in runs) + " |")
    print("|---|" + "---|" * len(runs))
    for s in steps:
        cells = [f"{c[s]:.1f}" if s in c else "" for c in curves]
        print(f"| {s} | " + " | ".join(cells) + " |")
    cells = [f"{ms_per_step(r, args.warmup):.2f}" for r in runs]
    print("| ms per env step | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
