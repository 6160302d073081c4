#!/usr/bin/env python3
"""Prints the rows of data/README.md's expert table from the shipped runs (stdlib only; uses the
`aeirl dataset` command for the datasets). Run from the repository root after a release build."""
import csv, json, re, subprocess, sys, tomllib

PAPER = {"hopper": "2719.8", "walker2d": "4904.2", "halfcheetah": "1969.2", "swimmer": "142.2",
         "ant": "2646.1", "inverted_pendulum": "-", "humanoid": "5187.9"}
# The checkpoint each dataset was collected from (default: the run's last).
SHIPPED = {"walker2d": "best", "humanoid": "checkpoint-1200000"}
# The run folder under data/experts/ (default: the task's name).
RUNS = {"humanoid": "humanoid-sac128"}
TASKS = ["inverted_pendulum", "hopper", "walker2d", "halfcheetah", "swimmer", "ant", "humanoid"]
for task in sys.argv[1:] or TASKS:
    run = f"data/experts/{RUNS.get(task, task)}"
    shipped = SHIPPED.get(task, "checkpoint")
    try:
        state = json.load(open(f"{run}/{shipped}/trainer.json"))
    except FileNotFoundError:
        continue
    evals = list(csv.DictReader(open(f"{run}/eval.csv")))
    # The evaluation of the shipped checkpoint: the last one, or the best one.
    last = [r for r in evals if int(float(r["env_steps"])) <= state["env_steps"]][-1]
    # The dataset the task's runs imitate by default, as its task file names it.
    data = tomllib.load(open(f"configs/env/{task}.toml", "rb"))["imitation"]["dataset"]
    out = subprocess.run(["target/release/aeirl", "dataset", data], capture_output=True, text=True).stdout
    ret = re.search(r"return (\S+ \+- [0-9.]+)", out)
    print(f"| {task} | `{run}/{shipped}` | {state['env_steps']} | {state['wall_seconds']:.0f} s | "
          f"{float(last['eval/return_mean']):.1f} ± {float(last['eval/return_std']):.1f} | `{data}` | "
          f"{ret.group(1).replace('+-', '±') if ret else '?'} | {PAPER[task]} |")
