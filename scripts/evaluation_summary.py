#!/usr/bin/env python3
"""The headline of the evaluation-seed report (issue 36), written from the report's own CSVs.

Reads DIR/aggregates.csv and DIR/improvement.csv (written by `aeirl report`) and writes
DIR/discussion.md, which the report appends to its README: per task group, the IQM of every method
with its 95% interval, the shipped AEIRL's against the targets (the paper's AEIRL means over its
five tasks, 0.94 clean and 0.81 noisy), and the probability that AEIRL's scaled score beats each
other method's, with its interval; a comparison whose interval holds 0.5 is called a tie. Every
figure in the file comes from those two CSVs, so the prose cannot drift from the data.

Usage: scripts/evaluation_summary.py docs/results/evaluation
"""
import csv
import sys
from pathlib import Path

TARGETS = {"clean": 0.94, "noisy": 0.81}
FIVE = "hopper halfcheetah walker2d swimmer ant"
SIX = FIVE + " humanoid"


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def interval(r):
    return f"{float(r['point']):.3f} [{float(r['low']):.3f}, {float(r['high']):.3f}]"


def main(out):
    out = Path(out)
    agg = rows(out / "aggregates.csv")
    imp = rows(out / "improvement.csv")
    lines = ["## The headline on the evaluation seeds (written by `scripts/evaluation_summary.py` from `aggregates.csv` and `improvement.csv`)", ""]
    for group, name in [(FIVE, "the paper's five tasks"), (SIX, "the six tasks")]:
        iqm = {(r["setting"], r["algorithm"]): r for r in agg
               if r["tasks"] == group and r["metric"] == "IQM"}
        if not iqm:
            continue
        methods = sorted({a for _, a in iqm})
        lines += [f"### IQM of the scaled score over {name} ({group.replace(' ', ', ')})", "",
                  "| method | runs clean / noisy | IQM clean [95% CI] | IQM noisy [95% CI] |",
                  "|---|---|---|---|"]
        for m in methods:
            c, n = iqm.get(("clean", m)), iqm.get(("noisy", m))
            runs = f"{c['runs'] if c else '-'} / {n['runs'] if n else '-'}"
            lines.append(f"| {m} | {runs} | {interval(c) if c else '-'} | {interval(n) if n else '-'} |")
        lines.append("")
        if group == FIVE:
            for setting, target in TARGETS.items():
                r = iqm.get((setting, "aeirl"))
                if r is None:
                    continue
                point, low = float(r["point"]), float(r["low"])
                if point >= target:
                    verdict = f"met (by {point - target:.3f}; the interval's low end {low:.3f} is " + \
                        ("above it)" if low >= target else "below it)")
                else:
                    verdict = f"missed, by {target - point:.3f}"
                lines.append(f"- AEIRL {setting}: IQM {interval(r)} against the target {target}: {verdict}.")
            lines.append("")
        pairs = [r for r in imp if r["tasks"] == group and r["x"] == "aeirl"]
        if pairs:
            lines += [f"Probability that AEIRL's scaled score exceeds the other method's, over {name} "
                      "(a tie when the interval holds 0.5), beside whether the two IQMs' intervals overlap:", "",
                      "| setting | against | P(aeirl > it) [95% CI] | reading | IQM intervals |",
                      "|---|---|---|---|---|"]
            for r in sorted(pairs, key=lambda r: (r["setting"], r["y"])):
                low, high = float(r["low"]), float(r["high"])
                reading = "tie" if low <= 0.5 <= high else ("aeirl better" if low > 0.5 else "aeirl worse")
                a, b = iqm.get((r["setting"], "aeirl")), iqm.get((r["setting"], r["y"]))
                overlap = "-"
                if a and b:
                    apart = float(a["low"]) > float(b["high"]) or float(b["low"]) > float(a["high"])
                    overlap = "apart" if apart else "overlap"
                lines.append(f"| {r['setting']} | {r['y']} | {interval(r)} | {reading} | {overlap} |")
            lines.append("")
    (out / "discussion.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/results/evaluation")
