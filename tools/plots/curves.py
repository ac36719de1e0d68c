#!/usr/bin/python3
"""Training curves from progress.csv (paper Fig. 4: discrete vs continuous action space):
rollout mean reward over timesteps, one panel per number of links, one thin line per run and
the median of each group. A group is several directories of runs (seeds.py output or sweep
directories); each run's links come from its summary.json.

  curves.py --group continuous runs/table4/1link runs/table4/2link \
            --group discrete runs/table4/1link_discrete runs/fig4 --out docs/figures/fig4.png"""
import argparse
import collections
import csv
import glob
import json
import os

import numpy as np

from common import plt, save


def runs_in(directory):
    found = sorted(glob.glob(os.path.join(directory, "*", "summary.json")) +
                   glob.glob(os.path.join(directory, "cells", "*", "summary.json")))
    if not found:
        raise SystemExit(f"{directory}: no runs (*/summary.json or cells/*/summary.json)")
    for s in found:
        links = json.load(open(s))["links"]
        with open(os.path.join(os.path.dirname(s), "progress.csv"), newline="") as h:
            rows = list(csv.DictReader(h))
        yield links, (np.array([int(r["timesteps"]) for r in rows]), np.array([float(r["mean_reward"]) for r in rows]))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--group", nargs="+", action="append", metavar="NAME DIR", required=True)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    groups = collections.OrderedDict()
    for g in a.group:
        if len(g) < 2:
            raise SystemExit("--group needs a name and at least one directory")
        per_links = groups.setdefault(g[0], collections.defaultdict(list))
        for d in g[1:]:
            for links, curve in runs_in(d):
                per_links[links].append(curve)
    all_links = sorted({n for g in groups.values() for n in g})
    fig, axes = plt.subplots(1, len(all_links), figsize=(5.2 * len(all_links), 3.6), squeeze=False)
    for ax, links in zip(axes[0], all_links):
        for (name, per_links), colour in zip(groups.items(), ["tab:orange", "tab:blue", "tab:green", "tab:red"]):
            runs = per_links.get(links, [])
            if not runs:
                continue
            grid = np.linspace(0, max(t[-1] for t, _ in runs), 200)
            for t, r in runs:
                ax.plot(t, r, color=colour, alpha=0.25, lw=0.8)
            med = [np.median([np.interp(x, t, r) for t, r in runs if t[-1] >= x] or [np.nan]) for x in grid]
            ax.plot(grid, med, color=colour, lw=2, label=f"{name} (median of {len(runs)})")
        ax.axhline(0.9, color="grey", ls="--", lw=0.8)
        ax.set_xlabel("timesteps")
        ax.set_ylabel("rollout mean reward")
        ax.set_title(f"{links} link{'s' if links > 1 else ''}", fontsize=10)
        ax.legend(fontsize=8)
    save(fig, a.out)


if __name__ == "__main__":
    main()
