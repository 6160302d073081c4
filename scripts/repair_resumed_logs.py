#!/usr/bin/env python3
"""Repairs per-iteration logs (metrics.csv, eval.csv) of runs resumed before resume cut them back.

Before the fix, a resumed run kept the rows its killed predecessor had written after the last
checkpoint and appended the redone iterations again, so an iteration could appear twice with two
different values. The rows of the run that continued are the later ones: wherever the iteration
column goes back, the earlier rows from that iteration on are dropped. Files are rewritten in place;
files without a repeated iteration are left untouched.

    scripts/repair_resumed_logs.py docs/results/runs
"""
import csv
import io
import pathlib
import sys


def repaired(text):
    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    col = header.index("iteration")
    kept = []
    for row in body:
        it = float(row[col])
        while kept and float(kept[-1][col]) >= it:
            kept.pop()
        kept.append(row)
    if len(kept) == len(body):
        return None
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows([header] + kept)
    return out.getvalue(), len(body) - len(kept)


def main(roots):
    for root in roots:
        for path in sorted(pathlib.Path(root).rglob("*.csv")):
            if path.name not in ("metrics.csv", "eval.csv"):
                continue
            fixed = repaired(path.read_text())
            if fixed is not None:
                path.write_text(fixed[0])
                print(f"{path}: dropped {fixed[1]} rows of the killed run")


if __name__ == "__main__":
    main(sys.argv[1:] or ["docs/results/runs"])
