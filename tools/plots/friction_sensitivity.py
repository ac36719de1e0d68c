#!/usr/bin/python3
"""Friction sensitivity of a 2-link zone (issue 14): area with fraction >= 0.9 against the
friction regularisation eps, one line per f_rel and law, the frictionless zone as a level.

usage: tools/plots/friction_sensitivity.py DIR --out PNG
DIR holds zone folders named <prefix>_f<F>_e<EPS>_<law>/zone.json and <prefix>_nofric/ (as
made by the commands in docs/zones.md); --prefix picks the controller (default ppo)."""
import argparse
import json
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--prefix", default="ppo")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    pattern = re.compile(rf"^{re.escape(args.prefix)}_f([0-9.]+)_e([0-9.]+)_(tanh|linear)$")
    lines = {}
    for name in sorted(os.listdir(args.dir)):
        m = pattern.match(name)
        path = os.path.join(args.dir, name, "zone.json")
        if not m or not os.path.exists(path):
            continue
        area = json.load(open(path))["area_at_least_0_9"]
        lines.setdefault((m.group(1), m.group(3)), []).append((float(m.group(2)), area))
    if not lines:
        print(f"friction_sensitivity: no {args.prefix}_f*_e*_* zones in {args.dir}", file=sys.stderr)
        return 1
    fig, ax = plt.subplots(figsize=(6, 4))
    for (f, law), pts in sorted(lines.items()):
        pts.sort()
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o" if law == "tanh" else "s",
                linestyle="-" if law == "tanh" else "--", label=f"f_rel = {f}, {law}")
    nofric = os.path.join(args.dir, f"{args.prefix}_nofric", "zone.json")
    if os.path.exists(nofric):
        ax.axhline(json.load(open(nofric))["area_at_least_0_9"], color="k", linewidth=0.8,
                   label="no friction")
    ax.set_xscale("log")
    ax.set_xlabel("friction regularisation eps [rad/s]")
    ax.set_ylabel("zone area, fraction >= 0.9 [rad^2]")
    ax.set_title(f"2-link {args.prefix.upper()} zone (phi1 x phi2) under joint friction")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
