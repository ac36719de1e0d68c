#!/usr/bin/python3
"""Best CL scheme vs baseline on the same cases (paper Table 5 / Fig. 10 box plots and
Fig. 11 per-case change). Each --pair is NAME BASELINE CL, each a results.csv or a directory
of runs; cases are matched by seed. Fig. 11's change is the paper's: how much faster each CL
case is than the baseline mean, in % (positive = faster).

  compare.py --pair "1 link" runs/table4/1link runs/cl/1link_cl --pair "2 links" ... \
      --out-box docs/figures/fig10.png --out-change docs/figures/fig11.png"""
import argparse
import statistics

import numpy as np

from common import load, plt, save


def by_seed(path):
    return {r["seed"]: r for r in load(path)}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--pair", nargs=3, action="append", metavar=("NAME", "BASELINE", "CL"), required=True)
    p.add_argument("--out-box", required=True)
    p.add_argument("--out-change", required=True)
    a = p.parse_args()
    fig, axes = plt.subplots(1, len(a.pair), figsize=(3.0 * len(a.pair), 3.4), squeeze=False)
    fig2, axes2 = plt.subplots(1, len(a.pair), figsize=(3.4 * len(a.pair), 3.2), squeeze=False)
    print("| system | baseline successes | baseline mean | CL successes | CL mean | change of mean |")
    print("|---|---|---|---|---|---|")
    for (name, base, cl), ax, ax2 in zip(a.pair, axes[0], axes2[0]):
        b, c = by_seed(base), by_seed(cl)
        tb = [r["timesteps"] for r in b.values() if r["success"]]
        tc = [r["timesteps"] for r in c.values() if r["success"]]
        ax.boxplot([tb, tc], labels=["no CL", "CL"])
        ax.set_title(name, fontsize=10)
        ax.set_ylabel("timesteps to success")
        seeds = sorted(set(b) & set(c), key=int)
        base_mean = statistics.mean(tb) if tb else float("nan")
        change = [100.0 * (base_mean - c[s]["timesteps"]) / base_mean if c[s]["success"] else np.nan for s in seeds]
        ax2.bar(seeds, change, color=["tab:green" if (v == v and v > 0) else "tab:red" for v in change])
        ax2.axhline(0, color="black", lw=0.8)
        ax2.set_xlabel("case (seed)")
        ax2.set_ylabel("faster than baseline mean [%]")
        ax2.set_title(name, fontsize=10)
        mb, mc = (statistics.mean(tb) if tb else float("nan")), (statistics.mean(tc) if tc else float("nan"))
        print(f"| {name} | {len(tb)}/{len(b)} | {mb:.0f} | {len(tc)}/{len(c)} | {mc:.0f} | {100 * (mc - mb) / mb:+.1f} % |")
    save(fig, a.out_box)
    save(fig2, a.out_change)


if __name__ == "__main__":
    main()
