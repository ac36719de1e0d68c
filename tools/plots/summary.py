#!/usr/bin/python3
"""Markdown table of a sweep's results (or a directory of runs) grouped by one column:
successes, mean / median / min / max timesteps of the successful trainings, and the median
wall time per training. --stats adds the 95 % Wilson interval of the success rate, the mean
over all trainings with a failure counted at the budget it spent (comparable between rows
that succeed on different seeds), and how many fresh re-evaluation test sets the successful
trainings' final policies passed entirely. --best lists the cells (all axis values but the
seed) with the lowest mean among those where every case succeeded.

  summary.py runs/fig7 --by curriculum.function
  summary.py runs/fig9a --best 3
  summary.py runs/table5_3link_30 --by curriculum.adaptive --stats"""
import argparse
import collections
import json
import math
import os
import statistics

from common import load, number


def wilson(k, n, z=1.96):
    """95 % Wilson score interval of a success rate k/n."""
    p, d = k / n, 1 + z * z / n
    c, h = p + z * z / (2 * n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # Clamped: at k = 0 or k = n rounding leaves the bound a hair outside [0, 1] ("-0 %").
    return max(0.0, (c - h) / d), min(1.0, (c + h) / d)


def stats_cells(rs, ok):
    lo, hi = wilson(len(ok), len(rs))
    censored = statistics.mean(r["timesteps"] for r in rs)  # a failed run records its budget
    sets = [e for r in rs if r["success"] for e in reeval_sets(r)]
    share = f"{sum(e['pass'] for e in sets)}/{len(sets)}" if sets else "–"
    return f" {100 * lo:.0f}–{100 * hi:.0f} % | {censored:,.0f} | {share} |".replace(",", " ")


def reeval_sets(r):
    """The fresh test sets of one training (its summary.json), [] if it is not at hand."""
    path = os.path.join(r["run"], "summary.json") if "run" in r else r.get("summary")
    if not path or not os.path.exists(path):
        return []
    return json.load(open(path)).get("reeval", [])


def row(name, rs, stats=False):
    ok = [r["timesteps"] for r in rs if r["success"]]
    wall = statistics.median(r["wall_s"] for r in rs)
    extra = stats_cells(rs, ok) if stats else ""
    if not ok:
        return f"| {name} | 0/{len(rs)} | – | – | – | – | {wall:.1f} |{extra}"
    return (f"| {name} | {len(ok)}/{len(rs)} | {statistics.mean(ok):,.0f} | {statistics.median(ok):,.0f} | "
            f"{min(ok):,} | {max(ok):,} | {wall:.1f} |").replace(",", " ") + extra


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results")
    p.add_argument("--by", help="group by this column (default: all rows together)")
    p.add_argument("--best", type=int, default=0, help="also list the N best cells")
    p.add_argument("--stats", action="store_true",
                   help="add the success rate's 95 %% interval, the mean with failures at the budget, "
                        "and the fresh test sets passed")
    a = p.parse_args()
    rows = load(a.results)
    cells = os.path.join(a.results if os.path.isdir(a.results) else os.path.dirname(a.results), "cells")
    for r in rows:
        if "cell" in r:
            r["summary"] = os.path.join(cells, r["cell"], "summary.json")
    head = f"| {a.by or 'all'} | successes | mean | median | min | max | wall s / training (median) |"
    rule = "|---|---|---|---|---|---|---|"
    if a.stats:
        head += " success rate, 95 % interval | mean, failures at budget | fresh test sets passed (all tests) |"
        rule += "---|---|---|"
    print(head)
    print(rule)
    if a.by:
        groups = collections.defaultdict(list)
        for r in rows:
            groups[r[a.by]].append(r)
        for k in sorted(groups, key=number):
            print(row(k, groups[k], a.stats))
    else:
        print(row("all", rows, a.stats))
    if a.best:
        skip = {"cell", "seed", "success", "timesteps", "wall_s", "eval_passed", "eval_tests",
                "reeval_passed", "reeval_tests", "evaluations"}
        cells = collections.defaultdict(list)
        for r in rows:
            cells[tuple((k, v) for k, v in r.items() if k not in skip)].append(r)
        full = [(statistics.mean(r["timesteps"] for r in rs), key, len(rs)) for key, rs in cells.items()
                if all(r["success"] for r in rs)]
        print()
        for mean, key, n in sorted(full)[: a.best]:
            print(f"- {', '.join(f'{k} = {v}' for k, v in key)}: {n}/{n}, mean {mean:,.0f}".replace(",", " ").replace("  ", ", "))


if __name__ == "__main__":
    main()
