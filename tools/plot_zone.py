#!/usr/bin/python3
"""Heatmap of a stability zone written by `nlinkrl zone` (zone.csv + zone.json).

Usage: /usr/bin/python3 tools/plot_zone.py DIR/zone.csv [--json DIR/zone.json]
           [--overlay OTHER/zone.csv] [--overlay-label TEXT] [--out DIR/zone.png] [--title TEXT]

Cell colour = fraction of passed tests (0..1, colour bar); the 0.9 contour of this zone is
drawn in white, the overlay's 0.9 contour (e.g. the unmodified system's) in red.
Uses Debian's matplotlib (run with /usr/bin/python3). The PNG is written by the C++ writer's rules (tools/atomic_output.py).
"""
import argparse
import csv
import json
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
except ImportError as e:  # a machine without tools/setup.sh: one line, not a traceback
    package = {"numpy": "numpy (apt-get install python3-numpy)"}
    print(f"plot_zone.py: error: needs {package.get(e.name, 'matplotlib (apt-get install python3-matplotlib)')}",
          file=sys.stderr)
    sys.exit(2)

from atomic_output import OutputError, write_output  # noqa: E402 (beside this script)

UNITS = {"x": "m", "xdot": "m/s"}
PRETTY = {"x": "x", "xdot": r"\dot{x}"}


def unit(name):
    if name in UNITS:
        return UNITS[name]
    return "rad/s" if name.endswith("dot") else "rad"


def label(name):
    if name in PRETTY:
        sym = PRETTY[name]
    elif name.startswith("phi") and name.endswith("dot"):
        sym = r"\dot{\varphi}_{%s}" % name[3:-3]
    elif name.startswith("phi"):
        sym = r"\varphi_{%s}" % name[3:]
    else:
        sym = name
    return r"$%s$ [%s]" % (sym, unit(name))


def read_zone(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if len(rows) < 2 or len(rows[0]) < 5:
        raise ValueError("%s is not a zone.csv" % path)
    ax, ay = rows[0][0], rows[0][1]
    data = np.array([[float(v) for v in r[:5]] for r in rows[1:] if r])
    xs = np.unique(data[:, 0])
    ys = np.unique(data[:, 1])
    frac = np.full((len(ys), len(xs)), np.nan)
    ix = np.searchsorted(xs, data[:, 0])
    iy = np.searchsorted(ys, data[:, 1])
    frac[iy, ix] = data[:, 4]
    return ax, ay, xs, ys, frac


def edges(c):
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    w = c[1] - c[0]
    return np.concatenate([[c[0] - w / 2], c + w / 2])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("csv")
    p.add_argument("--json")
    p.add_argument("--overlay")
    p.add_argument("--out")
    p.add_argument("--title")
    p.add_argument("--overlay-label", default="0.9 (overlay)")
    a = p.parse_args()
    ax, ay, xs, ys, frac = read_zone(a.csv)
    meta = {}
    if a.json and os.path.exists(a.json):
        with open(a.json) as fh:
            meta = json.load(fh)
    out = a.out or os.path.join(os.path.dirname(a.csv) or ".", "zone.png")

    fig, axes = plt.subplots(figsize=(6.4, 5.2), dpi=120)
    mesh = axes.pcolormesh(edges(xs), edges(ys), frac, vmin=0.0, vmax=1.0, cmap="viridis", shading="flat")
    cb = fig.colorbar(mesh, ax=axes)
    cb.set_label("fraction of passed tests")
    handles = []
    if len(xs) > 1 and len(ys) > 1 and np.nanmax(frac) >= 0.9 and np.nanmin(frac) < 0.9:
        axes.contour(xs, ys, frac, levels=[0.9], colors="white", linewidths=1.2)
        handles.append(plt.Line2D([], [], color="white", lw=1.2, label="0.9 (this zone)"))
    if a.overlay:
        oax, oay, oxs, oys, ofrac = read_zone(a.overlay)
        if (oax, oay) != (ax, ay):
            print("plot_zone: overlay axes %s,%s differ from %s,%s" % (oax, oay, ax, ay), file=sys.stderr)
        elif len(oxs) > 1 and len(oys) > 1 and np.nanmax(ofrac) >= 0.9:
            axes.contour(oxs, oys, ofrac, levels=[0.9], colors="red", linewidths=1.6, linestyles="--")
            handles.append(plt.Line2D([], [], color="red", lw=1.6, ls="--", label=a.overlay_label))
    if handles:
        leg = axes.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.6)
        leg.get_frame().set_facecolor("0.5")
    axes.set_xlabel(label(ax))
    axes.set_ylabel(label(ay))
    title = a.title or meta.get("title") or os.path.basename(os.path.dirname(os.path.abspath(a.csv)))
    sub = ""
    if meta:
        sub = "%dx%d cells x %d tests, area(>=0.9) = %.3g %s" % (
            meta["grid"][0], meta["grid"][1], meta["tests_per_cell"], meta["area_at_least_0_9"],
            meta.get("area_units", ""))
    axes.set_title(title + ("\n" + sub if sub else ""), fontsize=10)
    fig.tight_layout()
    # The C++ writer's rules (tools/atomic_output.py): a temporary beside the target, renamed;
    # a symlink followed; a device written through; any failure one line and exit 2.
    try:
        write_output(out, lambda tmp: fig.savefig(tmp, format="png"))
    except OutputError as e:
        print("plot_zone: error: %s" % e, file=sys.stderr)
        sys.exit(2)
    print("plot_zone: wrote %s" % out)


if __name__ == "__main__":
    main()
