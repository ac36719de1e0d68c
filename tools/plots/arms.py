#!/usr/bin/python3
"""Several arms (ways of training) on the same seeds, compared pair-wise by seed. Each --arm is
NAME SOURCE, where SOURCE is a results.csv, a sweep or run directory, optionally followed by
::column=value to keep only the rows of one axis value (e.g. ::curriculum.adaptive=true).

Per arm: successes with their 95 % Wilson interval; the mean timesteps with a failure counted
at the budget it spent (the primary measure: it compares arms that succeed on different
seeds), with its standard error; mean and median over the successes; and, against the
reference arm (the first, or --ref), the mean of the per-seed differences of that measure
with its standard error (the paired difference; negative = faster than the reference) and
how many seeds were faster / slower / equal.

  arms.py --arm none runs/cl_heldout_none::model.links=1 \\
          --arm fixed runs/cl_heldout_1link::curriculum.adaptive=false \\
          --arm adaptive runs/cl_heldout_1link::curriculum.adaptive=true \\
          --arm fast runs/cl_heldout_1link_fast --ref fixed"""
import argparse
import math
import statistics

from common import load
from summary import wilson


def rows_of(source):
    path, _, cond = source.partition("::")
    rows = load(path)
    if cond:
        col, _, value = cond.partition("=")
        if not rows or col not in rows[0]:
            raise SystemExit(f"{source}: no column '{col}'")
        rows = [r for r in rows if r[col] == value]
        if not rows:
            raise SystemExit(f"{source}: no row has {col} = {value}")
    by_seed = {}
    for r in rows:
        if r["seed"] in by_seed:
            raise SystemExit(f"{source}: seed {r['seed']} appears twice (filter by an axis with ::column=value)")
        by_seed[r["seed"]] = r
    return by_seed


def mean_se(xs):
    m = statistics.mean(xs)
    return m, (statistics.stdev(xs) / math.sqrt(len(xs)) if len(xs) > 1 else float("nan"))


def fmt(x):
    return f"{x:,.0f}".replace(",", " ")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--arm", nargs=2, action="append", metavar=("NAME", "SOURCE"), required=True)
    p.add_argument("--ref", help="the arm the others are compared with (default: the first)")
    a = p.parse_args()
    arms = {name: rows_of(src) for name, src in a.arm}
    ref = a.ref or a.arm[0][0]
    if ref not in arms:
        raise SystemExit(f"--ref {ref}: no such arm ({', '.join(arms)})")
    seeds = set.intersection(*(set(r) for r in arms.values()))
    if not seeds:
        raise SystemExit("the arms share no seed")
    for name, rows in arms.items():
        if set(rows) != seeds:
            print(f"note: {name} has {len(rows) - len(seeds)} seeds the others lack; only the shared {len(seeds)} are used")
    seeds = sorted(seeds, key=int)
    print(f"{len(seeds)} seeds ({seeds[0]}–{seeds[-1]}); reference: {ref}\n")
    print("| arm | successes (95 % interval) | mean, failures at budget ± SE | mean of successes | median "
          f"of successes | paired difference vs {ref} ± SE | faster / slower / equal seeds |")
    print("|---|---|---|---|---|---|---|")
    base = [arms[ref][s]["timesteps"] for s in seeds]
    for name, rows in arms.items():
        t = [rows[s]["timesteps"] for s in seeds]
        ok = [rows[s]["timesteps"] for s in seeds if rows[s]["success"]]
        lo, hi = wilson(len(ok), len(seeds))
        m, se = mean_se(t)
        cells = [name, f"{len(ok)}/{len(seeds)} ({100 * lo:.0f}–{100 * hi:.0f} %)", f"{fmt(m)} ± {fmt(se)}",
                 fmt(statistics.mean(ok)) if ok else "–", fmt(statistics.median(ok)) if ok else "–"]
        if name == ref:
            cells += ["–", "–"]
        else:
            d = [x - y for x, y in zip(t, base)]
            dm, dse = mean_se(d)
            b = statistics.mean(base)
            cells += [f"{fmt(dm)} ± {fmt(dse)} ({100 * dm / b:+.1f} ± {100 * dse / b:.1f} %)",
                      f"{sum(x < 0 for x in d)} / {sum(x > 0 for x in d)} / {sum(x == 0 for x in d)}"]
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
