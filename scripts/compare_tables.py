#!/usr/bin/env python3
"""Side-by-side per-task table of algorithms from different `aeirl report` outputs.

Each argument is TABLES_CSV:ALGORITHM[:LABEL] (the `tables.csv` an `aeirl report` wrote, and a row label of
its `algorithm` column). Prints, per setting (clean, noisy), a Markdown table of mean +- std (seeds) per
task and the averaged scaled score over the tasks every column has. Used by docs/results/discussion.md to
put the shipped AEIRL next to GAIL on its own defaults and on AEIRL's schedule:

  scripts/compare_tables.py docs/results/schedule/tables.csv:aeirl \
      docs/results/tables.csv:gail:"gail (defaults)" \
      docs/results/schedule/tables.csv:"gail profile=aeirl-schedule":"gail (AEIRL's schedule)"
"""
import csv
import sys


def main(args):
    if not args:
        sys.exit(__doc__)
    columns = []
    for arg in args:
        parts = arg.split(":")
        if len(parts) not in (2, 3):
            sys.exit(f"expected TABLES_CSV:ALGORITHM[:LABEL], got {arg!r}")
        path, algo = parts[0], parts[1]
        label = parts[2] if len(parts) == 3 else algo
        rows = {}
        with open(path) as f:
            for r in csv.DictReader(f):
                if r["algorithm"] == algo:
                    rows[(r["setting"], r["task"])] = r
        if not rows:
            sys.exit(f"{path} has no rows for algorithm {algo!r}")
        columns.append((label, rows))
    for setting in ("clean", "noisy"):
        tasks = sorted({t for _, rows in columns for (s, t) in rows if s == setting})
        if not tasks:
            continue
        shared = [t for t in tasks if all((setting, t) in rows for _, rows in columns)]
        print(f"\n{setting} ({', '.join(shared)} in the scaled score)\n")
        print("| task | " + " | ".join(label for label, _ in columns) + " |")
        print("|---|" + "---|" * len(columns))
        for task in tasks:
            cells = []
            for _, rows in columns:
                r = rows.get((setting, task))
                cells.append(
                    "-"
                    if r is None
                    else f"{float(r['mean']):.1f} ± {float(r['std']):.1f} ({r['seeds']}), "
                    f"{float(r['scaled']):.3f}"
                )
            print(f"| {task} | " + " | ".join(cells) + " |")
        scores = []
        for _, rows in columns:
            v = [float(rows[(setting, t)]["scaled"]) for t in shared]
            scores.append(f"{sum(v) / len(v):.3f}" if v else "-")
        print("| scaled score | " + " | ".join(scores) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
