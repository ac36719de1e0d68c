#!/usr/bin/env python3
"""The gate study's tables: successes, mean (± standard error), median of the timesteps of the
successful trainings, and the mean's ratio to the paper's Table 4, per group of a sweep's
results.csv.  usage: summarize.py RESULTS_DIR... [--by COL,COL]"""
import argparse
import csv
import math
import statistics
from collections import defaultdict

PAPER_MEAN = {"1": 26168, "2": 48055, "3": 278937}  # paper Table 4 (successes 10, 7, 5 of 10)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--by", default="model.links", help="columns to group by, comma-separated")
    ap.add_argument("--links", default="", help="the number of links when the sweep fixes it (no column)")
    a = ap.parse_args()
    by = a.by.split(",")
    groups = defaultdict(list)
    for d in a.dirs:
        with open(f"{d}/results.csv", newline="") as f:
            for row in csv.DictReader(f):
                groups[(d,) + tuple(row.get(c, a.links if c == "model.links" else "") for c in by)].append(row)
    print(f"| sweep | {' | '.join(by)} | successes | mean ± SE | median | mean / paper |")
    print("|---" * (len(by) + 5) + "|")
    for key in sorted(groups, key=lambda k: (k[0],) + tuple(float(x) if x.replace('.', '').isdigit() else x for x in k[1:])):
        rows = groups[key]
        t = [int(r["timesteps"]) for r in rows if r["success"] == "true"]
        links = rows[0].get("model.links", a.links)
        if t:
            se = statistics.stdev(t) / math.sqrt(len(t)) if len(t) > 1 else 0.0
            mean = statistics.mean(t)
            ratio = f"{mean / PAPER_MEAN[links]:.3f}" if links in PAPER_MEAN else "–"
            cells = f"{len(t)}/{len(rows)} | {mean:,.0f} ± {se:,.0f} | {statistics.median(t):,.0f} | {ratio}"
        else:
            cells = f"0/{len(rows)} | – | – | –"
        print(f"| {key[0].rstrip('/').split('/')[-1]} | {' | '.join(key[1:])} | {cells.replace(',', ' ')} |")


if __name__ == "__main__":
    main()
