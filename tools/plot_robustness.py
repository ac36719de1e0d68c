#!/usr/bin/python3
"""Figure of a robustness report written by `nlinkrl robustness` (robustness.json).

Usage: /usr/bin/python3 tools/plot_robustness.py DIR/robustness.json [--out DIR/robustness.png] [--title TEXT]

One panel per family of conditions (link length, link mass, joint friction, actuation delay,
observation noise, and any family a later report adds): the share of tests passed against the
family's value, the policy and the reference side by side, the nominal system marked on every
panel. A family marked "categorical" (noise sigma 0, 1e-3, 1e-2) has its values evenly spaced. Uses Debian's matplotlib
(run with /usr/bin/python3). The PNG is written atomically.
"""
import argparse
import json
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("plot_robustness.py: error: needs matplotlib (apt-get install python3-matplotlib)", file=sys.stderr)
    sys.exit(2)

STYLE = {"policy": ("tab:blue", "o"), "reference": ("tab:red", "s")}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("json")
    ap.add_argument("--out")
    ap.add_argument("--title")
    a = ap.parse_args()
    try:
        with open(a.json) as fh:
            rep = json.load(fh)
        subjects = [s["label"] for s in rep["subjects"]]
        files = {s["label"]: os.path.basename(s["file"]) if s["file"].endswith(".pt") else "LQR" for s in rep["subjects"]}
        families = rep["families"]
        rows = rep["conditions"]
        nominal = next(r for r in rows if r["family"] == "nominal")
    except (OSError, ValueError, KeyError, StopIteration) as e:
        print(f"plot_robustness.py: error: {a.json} is not a robustness.json ({e})", file=sys.stderr)
        sys.exit(2)
    fams = [f for f in families if any(r["family"] == f["name"] for r in rows)]
    ncols = min(3, len(fams))  # at most three panels a row
    nrows = (len(fams) + ncols - 1) // ncols
    fig, grid = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.4 * nrows + 0.6), sharey=True, squeeze=False)
    panels = [ax for row in grid for ax in row]
    for ax in panels[len(fams):]:
        ax.set_visible(False)
    axes = [panels]
    for ax, fam in zip(axes[0], fams):
        pts = [(r["value"], r) for r in rows if r["family"] == fam["name"]] + [(fam["nominal_value"], nominal)]
        pts.sort(key=lambda p: p[0])
        values = [p[0] for p in pts]
        categorical = bool(fam.get("categorical", False))
        xs = list(range(len(values))) if categorical else values
        n = len(subjects)
        width = 0.8 * (min(b - a for a, b in zip(xs, xs[1:])) if len(xs) > 1 else 1.0) / n
        for k, s in enumerate(subjects):
            colour, marker = STYLE.get(s, ("tab:gray", "^"))
            offs = (k - (n - 1) / 2) * width
            ys = [p[1][s]["share"] for p in pts]
            bars = ax.bar([x + offs for x in xs], ys, width=width, color=colour, alpha=0.75,
                          label=f"{s}: {files[s]}" if ax is axes[0][0] else None)
            for b, y in zip(bars, ys):  # the value on every bar, so that a 0 shows too
                ax.text(b.get_x() + b.get_width() / 2, y + 0.01, f"{y:.2f}".rstrip("0").rstrip("."),
                        ha="center", va="bottom", fontsize=6)
        ax.axvline(xs[values.index(fam["nominal_value"])] if categorical else fam["nominal_value"],
                   color="k", lw=0.8, ls=":")
        ax.set_xticks(xs)
        ax.set_xticklabels([f"{v:g}" for v in values])
        ax.set_xlabel(fam["label"])
        ax.set_ylim(0, 1.1)
        ax.grid(axis="y", alpha=0.3)
    for row in grid:
        row[0].set_ylabel("share of tests passed")
    p = rep["protocol"]
    fig.suptitle(a.title or f"{rep.get('title', rep['system'])}\n{p['tests']} tests of {p['n_eval']} steps per bar, "
                 f"x_init {p['x_init']:g}, chi_test {p['max_test_error']:g}, seed {p['seed']}", fontsize=9)
    fig.legend(loc="lower center", ncol=len(subjects), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.07 / nrows, 1, 1))
    out = a.out or os.path.join(os.path.dirname(a.json), "robustness.png")
    tmp = "%s.tmp.%d.png" % (out, os.getpid())
    try:
        fig.savefig(tmp, dpi=120)
        os.replace(tmp, out)
    except OSError as e:
        print(f"plot_robustness.py: error: cannot write {out}: {e.strerror}", file=sys.stderr)
        sys.exit(2)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
