#!/usr/bin/env python3
"""Adds `seed_role` and `method` to the committed run summaries made before run.json carried them (issue
36), once; stdlib only, run from the repository root after a release build.

- seed_role: "tuning" (every sweep before the protocol ran seeds 0-9, which chose settings as well).
- method: the algorithm file and profile axis the run was made from (`gail+aeirl-schedule`), except for
  runs whose `algo` axis says `aeirl` but whose resolved config is the paper's schedule: their config is
  compared key by key with what `aeirl config --algo aeirl-paper` resolves for the same task and noise
  today, and they get `aeirl-paper` when no key differs but the sweep's own axes and [set] overrides and
  keys added since (absent from the old config). A run that matches neither is left alone and listed.
Behaviour versions are not guessed: such runs keep none.
"""
import glob, json, subprocess, sys, tomllib

def leaves(t, p=""):
    out = {}
    for k, v in t.items():
        key = f"{p}.{k}" if p else k
        out.update(leaves(v, key)) if isinstance(v, dict) else out.__setitem__(key, v)
    return out

# The keys each sweep sets over the algorithm's file in its [set] table, by the folder of its summaries
# (each run's own grid axes, in its run.json, are left out of the comparison too).
SWEEP_KEYS = {}
# The config files a sweep layers over every run (`configs = [...]`), part of the method's name.
SWEEP_LAYERS = {}
for f in glob.glob("configs/sweeps/**/*.toml", recursive=True):
    sweep = tomllib.load(open(f, "rb"))
    if "summaries" in sweep:
        folder = sweep["summaries"].rstrip("/")
        SWEEP_KEYS[folder] = set(leaves(sweep.get("set", {})))
        SWEEP_LAYERS[folder] = [c.rsplit("/", 1)[-1].removesuffix(".toml") for c in sweep.get("configs", [])]

def identity(t):
    skip = ("seed", "out_dir", "imitation.dataset")
    return {k: v for k, v in leaves(t).items()
            if k not in skip and not k.startswith(("env.", "imitation.noise", "imitation.collect"))}

resolved = {}
def current(algo, task, noisy):
    key = (algo, task, noisy)
    if key not in resolved:
        args = ["target/release/aeirl", "config", "--algo", algo, "--env", task]
        args += ["--config", "configs/noise/paper.toml"] if noisy else []
        resolved[key] = identity(tomllib.loads(subprocess.check_output(args, text=True)))
    return resolved[key]

def same(old, new, ignored):
    for k in set(old) | set(new):
        if k in ignored or k not in old:
            continue
        a, b = old.get(k), new.get(k)
        if isinstance(a, float) and isinstance(b, float) and abs(a - b) <= 1e-6 * max(1.0, abs(b)):
            continue
        if a != b:
            return False
    return True

unmatched = []
changed = 0
for meta in sorted(glob.glob("docs/results/runs/**/run.json", recursive=True)):
    run = meta[: -len("/run.json")]
    record = json.load(open(meta))
    if "method" in record and "seed_role" in record:
        continue
    method = record.get("algo", "base")
    for layer in SWEEP_LAYERS.get(run.rsplit("/", 1)[0], []):
        method += "+" + layer
    if record.get("profile", "none") != "none":
        method += "+" + record["profile"].split("/")[-1]
    if method == "aeirl":
        old = identity(tomllib.load(open(run + "/config.toml", "rb")))
        noisy = record.get("noise", "clean") != "clean"
        axes = set(record) - {"algo", "env", "noise", "seed", "profile"}
        axes |= SWEEP_KEYS.get(run.rsplit("/", 1)[0], set())
        if same(old, current("aeirl-paper", record["env"], noisy), axes):
            method = "aeirl-paper"
        elif not same(old, current("aeirl", record["env"], noisy), axes):
            unmatched.append(run)
    record.setdefault("seed_role", "tuning")
    record.setdefault("method", method)
    open(meta, "w").write(json.dumps(record, indent=2))
    changed += 1
print(f"{changed} run.json files given a seed role and a method")
if unmatched:
    print("algo `aeirl` runs that match neither aeirl nor aeirl-paper today (method left `aeirl`):")
    print("\n".join(unmatched))
