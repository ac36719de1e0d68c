#!/usr/bin/python3
"""Successes per value of one column (paper Fig. 7: successful trainings per decay function),
and beside them the mean timesteps of the successful trainings.

  bars.py runs/fig7/results.csv --by curriculum.function --title "1 link, [1 n]" --out docs/figures/fig7.png"""
import argparse
import collections
import statistics

from common import load, plt, save


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results")
    p.add_argument("--by", default="curriculum.function")
    p.add_argument("--title", default="")
    p.add_argument("--out", required=True)
    a = p.parse_args()
    rows = load(a.results)
    if a.by not in rows[0]:
        raise SystemExit(f"{a.results}: no column '{a.by}'")
    total, ok, steps = collections.Counter(), collections.Counter(), collections.defaultdict(list)
    for r in rows:
        total[r[a.by]] += 1
        ok[r[a.by]] += r["success"]
        if r["success"]:
            steps[r[a.by]].append(r["timesteps"])
    keys = sorted(total, key=lambda k: -ok[k])
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(2.4 + 2.2 * len(keys), 3.4))
    bars = ax.bar(keys, [ok[k] for k in keys], color="tab:blue")
    for b, k in zip(bars, keys):
        ax.text(b.get_x() + b.get_width() / 2, b.get_height(), f"{ok[k]}/{total[k]}", ha="center", va="bottom", fontsize=8)
    ax.set_ylabel("successful trainings")
    ax.set_xlabel(a.by)
    ax.set_ylim(0, max(total.values()) * 1.12)
    means = [statistics.mean(steps[k]) if steps[k] else 0 for k in keys]
    bars2 = ax2.bar(keys, means, color="tab:orange")
    for b, m in zip(bars2, means):
        ax2.text(b.get_x() + b.get_width() / 2, b.get_height(), f"{m / 1000:.1f}k", ha="center", va="bottom", fontsize=8)
    ax2.set_ylabel("mean timesteps to success")
    ax2.set_xlabel(a.by)
    fig.suptitle(a.title, fontsize=10)
    save(fig, a.out)
    for k in keys:
        print(f"{k}: {ok[k]}/{total[k]}")


if __name__ == "__main__":
    main()
