#!/usr/bin/env python3
"""Summarises run folders (<algo>-<clean|noisy>) into a Markdown table of the final evaluation
(ground-truth return, policy mode, 10 episodes) and the wall time. Usage: summarize_runs.py RUNS_DIR"""
import csv
import json
import os
import sys

root = sys.argv[1]
rows = {}
for name in sorted(os.listdir(root)):
    run = os.path.join(root, name)
    evals = os.path.join(run, "eval.csv")
    if not os.path.isfile(evals) or "-" not in name:
        continue
    algo, noise = name.rsplit("-", 1)
    table = list(csv.DictReader(open(evals)))
    if not table:
        continue
    last = table[-1]
    best = max(float(r["eval/return_mean"]) for r in table)
    state = os.path.join(run, "checkpoint", "trainer.json")
    info = json.load(open(state)) if os.path.isfile(state) else {}
    rows.setdefault(algo, {})[noise] = (
        float(last["eval/return_mean"]),
        float(last["eval/return_std"]),
        best,
        int(float(last["env_steps"])),
        info.get("wall_seconds", float("nan")),
    )

print("| algorithm | clean: final return | clean: best | noisy: final return | noisy: best | env steps | wall (clean, s) |")
print("|---|---|---|---|---|---|---|")
for algo, cells in rows.items():
    def cell(noise):
        if noise not in cells:
            return "-", "-"
        m, s, b, _, _ = cells[noise]
        return f"{m:.1f} ± {s:.1f}", f"{b:.1f}"
    c, cb = cell("clean")
    n, nb = cell("noisy")
    any_cell = next(iter(cells.values()))
    wall = cells.get("clean", any_cell)[4]
    print(f"| {algo} | {c} | {cb} | {n} | {nb} | {any_cell[3]} | {wall:.0f} |")
