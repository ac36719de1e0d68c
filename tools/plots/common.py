"""Shared by the tools/plots scripts: loading sweep results or run directories, and saving
figures atomically (temporary name, then rename)."""
import csv
import glob
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    """Rows as dicts: a sweep's results.csv (or its directory), or a directory of run
    directories (seed*/summary.json, as tools/experiments/seeds.py makes them)."""
    if os.path.isdir(path) and os.path.exists(os.path.join(path, "results.csv")):
        path = os.path.join(path, "results.csv")
    if os.path.isfile(path):
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        for r in rows:
            r["success"] = r["success"] == "true"
            r["timesteps"] = int(r["timesteps"])
            r["wall_s"] = float(r["wall_s"])
        return rows
    rows = []
    for s in sorted(glob.glob(os.path.join(path, "*", "summary.json"))):
        j = json.load(open(s))
        rows.append({"seed": str(j["seed"]), "success": j["success"], "timesteps": j["timesteps"],
                     "wall_s": j["wall_s"], "run": os.path.dirname(s)})
    if not rows:
        raise SystemExit(f"{path}: neither a results.csv nor a directory of runs with summary.json")
    return rows


def number(text):
    try:
        return float(text)
    except ValueError:
        return text


def save(fig, out):
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    root, ext = os.path.splitext(out)
    tmp = f"{root}.tmp.{os.getpid()}{ext}"
    if not fig.get_constrained_layout():
        fig.tight_layout()
    fig.savefig(tmp, dpi=130, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, out)
    print(f"wrote {out}")
