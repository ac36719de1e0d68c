#!/usr/bin/env python3
"""Run `nlinkrl train` for several seeds (in parallel) and summarise them in the paper's
Table 4 format: successes, mean/median/min/max timesteps at success, wall times and the
re-evaluation passes of the final policies.

  tools/experiments/seeds.py run --links 2 --seeds 0-9 --out runs/table4/2link [-- extra train args]
  tools/experiments/seeds.py table runs/table4/1link runs/table4/2link ...
Needs only the Python standard library."""
import argparse
import concurrent.futures as cf
import json
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def seeds_of(text):
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def run(args, extra):
    os.makedirs(args.out, exist_ok=True)
    binary = args.nlinkrl or os.path.join(ROOT, "build", "nlinkrl")

    def one(seed):
        d = os.path.join(args.out, f"seed{seed}")
        if os.path.exists(os.path.join(d, "summary.json")):
            return seed, "kept"
        cmd = [binary, "train", "--links", str(args.links), "--seed", str(seed), "--out", d, "--quiet"] + extra
        subprocess.run(cmd, check=True)
        return seed, "done"

    with cf.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for seed, what in pool.map(one, seeds_of(args.seeds)):
            s = json.load(open(os.path.join(args.out, f"seed{seed}", "summary.json")))
            print(f"seed {seed}: {what}, success={s['success']} timesteps={s['timesteps']} "
                  f"wall={s['wall_s']:.1f}s reeval={[r['passed'] for r in s['reeval']]}", flush=True)


def table(dirs):
    print("| run | successes | mean | median | min | max | wall s (median) | final policy re-evaluated: sets passed |")
    print("|---|---|---|---|---|---|---|---|")
    for d in dirs:
        runs = []
        for name in sorted(os.listdir(d)):
            p = os.path.join(d, name, "summary.json")
            if os.path.exists(p):
                runs.append(json.load(open(p)))
        ok = [r for r in runs if r["success"]]
        t = [r["timesteps"] for r in ok]
        walls = [r["wall_s"] for r in ok] or [float("nan")]
        sets = sum(1 for r in ok for e in r["reeval"] if e["pass"])
        total = sum(len(r["reeval"]) for r in ok)
        fmt = lambda v: f"{v:,.0f}".replace(",", " ")
        stats = (fmt(statistics.mean(t)), fmt(statistics.median(t)), fmt(min(t)), fmt(max(t))) if t else ("-",) * 4
        print(f"| {os.path.relpath(d)} | {len(ok)}/{len(runs)} | " + " | ".join(stats) +
              f" | {statistics.median(walls):.1f} | {sets}/{total} |")


def main():
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--links", type=int, required=True)
    r.add_argument("--seeds", default="0-9")
    r.add_argument("--out", required=True)
    r.add_argument("--jobs", type=int, default=os.cpu_count())
    r.add_argument("--nlinkrl")
    t = sub.add_parser("table")
    t.add_argument("dirs", nargs="+")
    args = ap.parse_args(argv)
    if args.cmd == "run":
        run(args, extra)
    else:
        table(args.dirs)


if __name__ == "__main__":
    main()
