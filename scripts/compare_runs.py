#!/usr/bin/env python3
"""Compare two run folders' metrics.csv and eval.csv value by value (timing columns excepted), e.g. the
same short training by two builds of aeirl, to show a refactor left the numbers bit-identical (and
bc.csv where a run has one):

  aeirl-old train --algo aeirl --env hopper --set train.total_steps=15360 --seed 1 --run-dir /tmp/a
  aeirl-new train --algo aeirl --env hopper --set train.total_steps=15360 --seed 1 --run-dir /tmp/b
  scripts/compare_runs.py /tmp/a /tmp/b

Exits 1 if any compared value differs.
"""
import csv
import os
import sys


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def main(a, b):
    differ = False
    # Every per-iteration log either folder has (BC runs write bc.csv, not metrics.csv).
    names = [n for n in ["eval.csv", "metrics.csv", "bc.csv"]
             if os.path.isfile(f"{a}/{n}") or os.path.isfile(f"{b}/{n}")]
    for name in names:
        if not (os.path.isfile(f"{a}/{name}") and os.path.isfile(f"{b}/{name}")):
            print(f"{name}: in one folder only")
            differ = True
            continue
        ra, rb = rows(f"{a}/{name}"), rows(f"{b}/{name}")
        if len(ra) != len(rb):
            print(f"{name}: {len(ra)} rows vs {len(rb)}")
            differ = True
            continue
        cols = [c for c in ra[0] if c in rb[0] and not c.startswith("time/") and c != "wall_seconds"]
        bad = [(i, c, x[c], y[c]) for i, (x, y) in enumerate(zip(ra, rb)) for c in cols if x[c] != y[c]]
        only = sorted(set(ra[0]) ^ set(rb[0]))
        print(f"{name}: {len(ra)} rows x {len(cols)} columns compared, {len(bad)} differ"
              + (f"; columns in one only: {only}" if only else ""))
        for d in bad[:5]:
            print("  row %d %s: %s vs %s" % d)
        differ |= bool(bad)
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
