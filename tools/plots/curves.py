#!/usr/bin/python3
"""Training curves from progress.csv (paper Fig. 4: discrete vs continuous action space):
rollout mean reward over timesteps, one thin line per run and the median per group.

  curves.py --group continuous runs/table4/1link --group discrete runs/table4/1link_discrete \
      --out docs/figures/fig4.png"""
import argparse
import csv
import glob
import os

import numpy as np

from common import plt, save


def curves(directory):
    out = []
    for f in sorted(glob.glob(os.path.join(directory, "*", "progress.csv"))):
        with open(f, newline="") as h:
            rows = list(csv.DictReader(h))
        out.append((np.array([int(r["timesteps"]) for r in rows]), np.array([float(r["mean_reward"]) for r in rows])))
    if not out:
        raise SystemExit(f"{directory}: no */progress.csv")
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--group", nargs=2, action="append", metavar=("NAME", "DIR"), required=True)
    p.add_argument("--title", default="1 link: rollout mean reward")
    p.add_argument("--out", required=True)
    a = p.parse_args()
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    for (name, d), colour in zip(a.group, ["tab:blue", "tab:orange", "tab:green", "tab:red"]):
        runs = curves(d)
        grid = np.linspace(0, max(t[-1] for t, _ in runs), 200)
        for t, r in runs:
            ax.plot(t, r, color=colour, alpha=0.25, lw=0.8)
        # median over the runs still going at each timestep
        med = [np.median([np.interp(g, t, r) for t, r in runs if t[-1] >= g] or [np.nan]) for g in grid]
        ax.plot(grid, med, color=colour, lw=2, label=f"{name} (median of {len(runs)})")
    ax.axhline(0.9, color="grey", ls="--", lw=0.8)
    ax.set_xlabel("timesteps")
    ax.set_ylabel("rollout mean reward")
    ax.set_title(a.title, fontsize=10)
    ax.legend(fontsize=8)
    save(fig, a.out)


if __name__ == "__main__":
    main()
