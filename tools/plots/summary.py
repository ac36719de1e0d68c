#!/usr/bin/python3
"""Markdown table of a sweep's results (or a directory of runs) grouped by one column:
successes, mean / median / min / max timesteps of the successful trainings, and the median
wall time per training; --best lists the cells (all axis values but the seed) with the
lowest mean among those where every case succeeded.

  summary.py runs/fig7 --by curriculum.function
  summary.py runs/fig9a --best 3"""
import argparse
import collections
import statistics

from common import load, number


def row(name, rs):
    ok = [r["timesteps"] for r in rs if r["success"]]
    wall = statistics.median(r["wall_s"] for r in rs)
    if not ok:
        return f"| {name} | 0/{len(rs)} | – | – | – | – | {wall:.1f} |"
    return (f"| {name} | {len(ok)}/{len(rs)} | {statistics.mean(ok):,.0f} | {statistics.median(ok):,.0f} | "
            f"{min(ok):,} | {max(ok):,} | {wall:.1f} |").replace(",", " ")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results")
    p.add_argument("--by", help="group by this column (default: all rows together)")
    p.add_argument("--best", type=int, default=0, help="also list the N best cells")
    a = p.parse_args()
    rows = load(a.results)
    print(f"| {a.by or 'all'} | successes | mean | median | min | max | wall s / training (median) |")
    print("|---|---|---|---|---|---|---|")
    if a.by:
        groups = collections.defaultdict(list)
        for r in rows:
            groups[r[a.by]].append(r)
        for k in sorted(groups, key=number):
            print(row(k, groups[k]))
    else:
        print(row("all", rows))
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
