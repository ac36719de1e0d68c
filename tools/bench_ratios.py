#!/usr/bin/python3
"""What the curriculum adds to a step: runs `nlinkrl bench ppo --filter curriculum --json`
several times and prints, per step kind and system, the baseline time and the median over
the runs of each run's ratio (with the range of the ratios). Ratios are taken within a run,
whose repetitions are interleaved, because this machine's speed drifts between runs.

  tools/bench_ratios.py                       # build/nlinkrl, 5 runs
  tools/bench_ratios.py --runs 10 --binary build-zone/nlinkrl --json"""
import argparse
import json
import statistics
import subprocess
import sys

STEP_NAMES = {"env": "bare env step, the same states in every mode",
              "env_run": "bare env step, running freely",
              "rollout": "whole rollout step (actor, critic, sampling, env)"}


def one_run(binary, repetitions):
    """{(step, links, mode): seconds per iteration} and {links: ns per update} of one run."""
    cmd = [binary, "bench", "ppo", "--filter", "curriculum", "--repetitions", str(repetitions), "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"bench_ratios.py: {' '.join(cmd)} failed: {done.stderr.strip()}")
    times, updates = {}, {}
    for line in done.stdout.splitlines():
        j = json.loads(line)
        if j.get("bench") != "curriculum":
            continue
        if j["step"] == "update":
            updates[j["links"]] = j["ns_per_update"]
            continue
        mode = "with" if j["curriculum"] else ("held" if j.get("springs") else "without")
        times[(j["step"], j["links"], mode)] = j["s_per_iteration"]
    return times, updates


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default="build/nlinkrl", help="the nlinkrl to run (default: %(default)s)")
    ap.add_argument("--runs", type=int, default=5, help="runs of the benchmark (default: %(default)s)")
    ap.add_argument("--repetitions", type=int, default=10, help="repetitions per run (default: %(default)s)")
    ap.add_argument("--json", action="store_true", help="one JSON object per line instead of a table")
    a = ap.parse_args()
    if a.runs < 1 or a.repetitions < 1:
        sys.exit("bench_ratios.py: --runs and --repetitions must be >= 1")
    base, ratios, updates = {}, {}, {}
    for r in range(a.runs):
        times, upd = one_run(a.binary, a.repetitions)
        for (step, links, mode), t in times.items():
            b = times.get((step, links, "without"))
            if b is None:
                continue
            if mode == "without":
                base.setdefault((step, links), []).append(t)
            else:
                ratios.setdefault((step, links, mode), []).append(t / b - 1)
        for links, ns in upd.items():
            updates.setdefault(links, []).append(ns)
        print(f"run {r + 1}/{a.runs} done", file=sys.stderr)
    rows = []
    for (step, links, mode), v in sorted(ratios.items()):
        rows.append({"step": step, "links": links, "mode": mode,
                     "baseline_ns": 1e9 * statistics.median(base[(step, links)]),
                     "median_ratio": statistics.median(v), "min_ratio": min(v), "max_ratio": max(v),
                     "runs": len(v)})
    for links, v in sorted(updates.items()):
        rows.append({"step": "update", "links": links, "median_ns": statistics.median(v),
                     "min_ns": min(v), "max_ns": max(v), "runs": len(v)})
    if a.json:
        for row in rows:
            print(json.dumps(row))
        return
    print("| step | links | mode | baseline | added: median of runs (range) |")
    print("|---|---|---|---|---|")
    for row in rows:
        if row["step"] == "update":
            print(f"| the update alone | {row['links']} | | | {row['median_ns']:.1f} ns "
                  f"({row['min_ns']:.1f} … {row['max_ns']:.1f}) |")
        else:
            print(f"| {STEP_NAMES.get(row['step'], row['step'])} | {row['links']} | {row['mode']} | "
                  f"{row['baseline_ns']:.0f} ns | {100 * row['median_ratio']:+.1f} % "
                  f"({100 * row['min_ratio']:+.1f} … {100 * row['max_ratio']:+.1f}) |")


if __name__ == "__main__":
    main()
