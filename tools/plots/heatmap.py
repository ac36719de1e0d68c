#!/usr/bin/python3
"""Heatmap of a sweep (paper Figs. 8 and 9): mean timesteps of the cases in each cell over two
axes, each cell annotated with its mean and successes; optionally one panel per value of a
third axis (--facet, e.g. the decay factor for Fig. 8).

  heatmap.py runs/fig9a/results.csv --x curriculum.decay_steps --y curriculum.values.n \
      --title "1 link, [1 n]" --baseline 29824 --out docs/figures/fig9a.png
The mean is over successful cases (the paper's "training time"); cells where not every case
succeeded are marked with their success count."""
import argparse
import collections
import statistics

import numpy as np

from common import load, number, plt, save


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results")
    p.add_argument("--x", default="curriculum.decay_steps")
    p.add_argument("--y", default="curriculum.values.n")
    p.add_argument("--facet", help="one panel per value of this column")
    p.add_argument("--title", default="")
    p.add_argument("--baseline", type=float, help="mean timesteps without CL (colour scale centre)")
    p.add_argument("--out", required=True)
    a = p.parse_args()
    rows = load(a.results)
    for col in [a.x, a.y] + ([a.facet] if a.facet else []):
        if col not in rows[0]:
            raise SystemExit(f"{a.results}: no column '{col}' (have: {', '.join(rows[0])})")
    facets = sorted({r[a.facet] for r in rows}, key=number) if a.facet else [None]
    xs = sorted({r[a.x] for r in rows}, key=number)
    ys = sorted({r[a.y] for r in rows}, key=number)
    cells = collections.defaultdict(list)
    for r in rows:
        cells[(r[a.facet] if a.facet else None, r[a.x], r[a.y])].append(r)
    means = []
    for c in cells.values():
        ok = [r["timesteps"] for r in c if r["success"]]
        if ok:
            means.append(statistics.mean(ok))
    lo, hi = (min(means), max(means)) if means else (0, 1)
    if a.baseline:  # keep the baseline on the scale, so colours read as faster / slower
        lo, hi = min(lo, a.baseline), max(hi, a.baseline)
    fig, axes = plt.subplots(1, len(facets), figsize=(2.0 + 0.75 * len(xs) * len(facets), 1.2 + 0.5 * len(ys)),
                             squeeze=False, layout="constrained")
    for ax, facet in zip(axes[0], facets):
        grid = np.full((len(ys), len(xs)), np.nan)
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                c = cells.get((facet, x, y), [])
                ok = [r["timesteps"] for r in c if r["success"]]
                if ok:
                    grid[i, j] = statistics.mean(ok)
                label = f"{grid[i, j] / 1000:.1f}k" if ok else "-"
                if len(ok) < len(c):
                    label += f"\n{len(ok)}/{len(c)}"
                dark = ok and grid[i, j] > lo + 0.6 * (hi - lo)  # viridis_r: slow cells are dark
                ax.text(j, i, label, ha="center", va="center", fontsize=6.5, color="white" if dark else "black")
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis_r", vmin=lo, vmax=hi)
        ax.set_xticks(range(len(xs)), xs, rotation=45, fontsize=7)
        ax.set_yticks(range(len(ys)), ys, fontsize=7)
        ax.set_xlabel(a.x)
        ax.set_ylabel(a.y)
        if facet is not None:
            ax.set_title(f"{a.facet} = {facet}", fontsize=9)
    cb = fig.colorbar(im, ax=axes[0].tolist(), shrink=0.9)
    cb.set_label("mean timesteps to success")
    if a.baseline:
        cb.ax.axhline(a.baseline, color="red", lw=2)
        cb.ax.text(1.05, a.baseline, " no CL", color="red", va="center", fontsize=7, transform=cb.ax.get_yaxis_transform())
    n_ok = sum(r["success"] for r in rows)
    fig.suptitle(f"{a.title}  ({len(rows)} trainings, {n_ok} successes)", fontsize=10)
    save(fig, a.out)


if __name__ == "__main__":
    main()
